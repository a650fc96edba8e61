# The collaborative study of issue 15, item 7: every reading of the paper's open choices
# (SPEC §10), crossed with every method in the registry, on kitchen and furniture.
#
#   cdp sweep studies/collaborative-full.yaml --out build/collaborative-full --workers 2
#
# About 23 CPU-hours (92 % of it full robot width on the kitchen), so not run for the
# committed page: studies/collaborative.yaml is the subset docs/collaborative-study.md
# reports.
#
# 2 domains x 11 methods x 2 x 3 x 2 x 3 x 3 = 2,376 cells; 3 trials per goal
# (kitchen 30 goals, furniture 3): 117,612 episodes. See the sweep's --dry-run for the
# cell list; a sweep that is interrupted resumes where it stopped.
# Not in the grid: the learned belief (a trained predictor is not an EvalOptions field
# yet), lambda1/lambda2 and the human expansion model (each method keeps its own).
description: >-
  Issue 15, item 7: ours (cdp) against every baseline, old and original, under every
  reading of Eq. 11, every scale of G(F), both tie rules, the three robot width rules
  and exact vs epsilon-noisy humans (0.05, 0.1).
seed: 0
trials: 3
domains:
  - ../domains/kitchen
  - ../domains/furniture
grid:
  method: all
  informativeness: [similarity, change]
  g_scale: [probability, per-step, goals]
  ties: [order, random]
  width: [belief, ngram, full]
  epsilon: [0, 0.05, 0.1]
