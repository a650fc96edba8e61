"""Scenarios: collaborative turn-taking cooking and competitive hide-and-seek.

``collab`` is the episode loop of the cooking pipeline (PDDL + CC-HTN recipes, policy
banks, the RHP planner, the baselines). ``hide_seek`` is a second, self-contained
pipeline: grid maps, views, hider strategies, CDP maps, seekers and its own experiment
and report. It reuses the shared ground floor rather than the cooking stages:
``grounding``, the divergences, CDP sets and the Bayes filter (``inference``),
``evaluation.metrics``, ``artifacts``, ``timing`` and ``errors``.

``registry.SCENARIOS`` holds one entry per scenario (``cooking``, ``hide-and-seek``):
how to recognise its domain folder, and its compile, evaluate and play commands.
"""
