"""One synthetic task domain from its parameters: PDDL text and one CC-HTN spec file.

Every goal ``g`` (``goal_0`` ...) is

    chain[ prefix, clique[ specific..., human-only..., choices..., enabling, blocking ] ]

- ``prefix``: ``prefix`` shared steps ``(do p0) ...`` every goal starts with, in
  cliques of ``clique`` steps each, chained (``clique: 1`` is a chain);
- ``specific``: the goal's own steps ``(do g0s0) ...``, either agent;
- ``human_only``: the goal's steps ``(hdo g0h0) ...`` only the human can do (the
  schema's precondition ``(is-human ?a)``);
- ``choices``: choice nodes ``choice[(do c0a), (do c0b)]`` whose alternatives every
  goal shares (the furniture's two tools);
- ``enabling``: ``chain[(unlock k0), (use u0 k0)]``: an either-agent step whose effect
  is the precondition of a human-only step: a robot step that opens a human step;
- ``blocking``: ``chain[(hdo g0b), (seal b0 g0b)]``: once the human has done the goal's
  human-only ``(hdo g0b)``, either agent may ``seal`` the barrier ``b0``, which closes
  ``(pass q1 b0)``, a step of the next goal. The seal is open only after a step the
  human of the next goal never takes, so it cannot dead-end that goal (the compile's
  dead-end search proves it).

A step only the *robot* can do is never a goal step: the compile refuses a goal the
human cannot finish alone ("the human cannot do the step"). The robot's power here is
the enabling step (it may do it first) and the seal (a wrong-goal step it may take).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

#: distinct steps a domain with ``blocking`` may have (it is then not monotone, so the
#: compile searches every position of every goal: up to 2^(steps + 1) of them)
MAX_BLOCKING_STEPS = 13


@dataclass(frozen=True, slots=True)
class Generated:
    name: str
    params: dict[str, Any]
    domain_pddl: str
    problem_pddl: str
    spec_yaml: str

    def params_json(self) -> str:
        return json.dumps({"name": self.name, **self.params}, indent=2, sort_keys=False) + "\n"


def _q(step: str) -> str:
    return json.dumps(step)  # a YAML double-quoted scalar


def _yaml(node: object, indent: int) -> list[str]:
    """Block YAML of a node: a step string or (kind, [children])."""
    pad = " " * indent
    if isinstance(node, str):
        return [pad + "- " + _q(node)]
    kind, children = node  # type: ignore[misc]
    lines = [pad + f"- {kind}:"]
    for child in children:
        lines.extend(_yaml(child, indent + 4))
    return lines


def build(name: str, p: dict[str, Any]) -> Generated:
    n = p["goals"]
    objs: dict[str, list[str]] = {
        k: [] for k in ("plain", "hstep", "key", "gated", "barrier", "passer")
    }
    init: list[str] = ["(is-human human)"]
    prefix = [f"p{i}" for i in range(p["prefix"])]
    objs["plain"].extend(prefix)
    choices = [(f"c{j}a", f"c{j}b") for j in range(p["choices"])]
    for a, b in choices:
        objs["plain"].extend([a, b])
    goals = []
    for g in range(n):
        own: list[object] = []
        cond: list[str] = [f"(done {s})" for s in prefix]
        for j in range(p["specific"]):
            s = f"g{g}s{j}"
            objs["plain"].append(s)
            own.append(f"(do {s})")
            cond.append(f"(done {s})")
        for j in range(p["human_only"]):
            s = f"g{g}h{j}"
            objs["hstep"].append(s)
            own.append(f"(hdo {s})")
            cond.append(f"(done {s})")
        for a, b in choices:
            own.append(("choice", [f"(do {a})", f"(do {b})"]))
        if p["enabling"]:
            k, u = f"k{g}", f"u{g}"
            objs["key"].append(k)
            objs["gated"].append(u)
            init.append(f"(needs {u} {k})")
            own.append(("chain", [f"(unlock {k})", f"(use {u} {k})"]))
            cond.append(f"(done {u})")
        if p["blocking"]:
            h, b = f"g{g}b", f"b{g}"
            objs["hstep"].append(h)
            objs["barrier"].append(b)
            init.append(f"(seal-after {b} {h})")
            own.append(("chain", [f"(hdo {h})", f"(seal {b} {h})"]))
            cond.extend([f"(done {h})", f"(sealed {b})"])
        if p["blocking"]:  # the barrier of the goal before this one guards a step of it
            prev = (g - 1) % n
            q, b = f"q{g}", f"b{prev}"
            objs["passer"].append(q)
            init.append(f"(guards {q} {b})")
            own.append(f"(pass {q} {b})")
            cond.append(f"(done {q})")
        tree: list[object] = []
        width = max(1, p["clique"])
        for i in range(0, len(prefix), width):
            chunk = [f"(do {s})" for s in prefix[i : i + width]]
            tree.append(chunk[0] if len(chunk) == 1 else ("clique", chunk))
        tree.append(own[0] if len(own) == 1 else ("clique", own))
        goals.append((f"goal_{g}", tree, cond))
    return Generated(
        name, dict(p), _domain_pddl(name, p), _problem_pddl(name, objs, init), _spec(goals, p)
    )


def _spec(goals: list[tuple[str, list[object], list[str]]], p: dict[str, Any]) -> str:
    head = ", ".join(f"{k}={v}" for k, v in p.items())
    lines = [f"# Generated by `cdp generate` ({head}); do not edit.", "goals:"]
    for name, tree, cond in goals:
        lines.append(f"  - name: {name}")
        lines.append(f"    condition: {_q('(and ' + ' '.join(cond) + ')')}")
        lines.append("    htn:")
        lines.append("      chain:")
        for node in tree:
            lines.extend(_yaml(node, 8))
    return "\n".join(lines) + "\n"


def _domain_pddl(name: str, p: dict[str, Any]) -> str:
    head = ", ".join(f"{k}={v}" for k, v in p.items())
    return f"""; Generated by `cdp generate` ({head}); do not edit.
; Every step is done at most once ((done ?s)); hdo and use are the human's alone
; (is-human); unlock opens use; seal (after a human-only step) closes pass.
(define (domain {name})
  (:requirements :strips :typing :negative-preconditions)
  (:types
    agent thing - object
    step key barrier - thing
    plain hstep gated passer - step)

  (:predicates
    (done ?s - step)
    (is-human ?a - agent)
    (unlocked ?k - key)
    (needs ?u - gated ?k - key)
    (sealed ?b - barrier)
    (seal-after ?b - barrier ?h - hstep)
    (guards ?q - passer ?b - barrier))

  ; a step either agent can do
  (:action do
    :parameters (?s - plain ?a - agent)
    :precondition (and (not (done ?s)))
    :effect (and (done ?s)))

  ; a step only the human can do
  (:action hdo
    :parameters (?s - hstep ?a - agent)
    :precondition (and (is-human ?a) (not (done ?s)))
    :effect (and (done ?s)))

  ; either agent opens a key; the human's use of it needs it open
  (:action unlock
    :parameters (?k - key ?a - agent)
    :precondition (and (not (unlocked ?k)))
    :effect (and (unlocked ?k)))

  (:action use
    :parameters (?u - gated ?k - key ?a - agent)
    :precondition (and (is-human ?a) (needs ?u ?k) (unlocked ?k) (not (done ?u)))
    :effect (and (done ?u)))

  ; either agent seals a barrier once the human did the step it follows
  (:action seal
    :parameters (?b - barrier ?h - hstep ?a - agent)
    :precondition (and (seal-after ?b ?h) (done ?h) (not (sealed ?b)))
    :effect (and (sealed ?b)))

  ; either agent passes a barrier while it is open
  (:action pass
    :parameters (?q - passer ?b - barrier ?a - agent)
    :precondition (and (guards ?q ?b) (not (sealed ?b)) (not (done ?q)))
    :effect (and (done ?q)))
)
"""


def _problem_pddl(name: str, objs: dict[str, list[str]], init: list[str]) -> str:
    decl = ["    human robot - agent"]
    for kind, names in objs.items():
        if names:
            decl.append(f"    {' '.join(names)} - {kind}")
    return (
        "; Generated by `cdp generate`; the :goal is a placeholder (goals: htn_specs).\n"
        f"(define (problem {name}-problem)\n"
        f"  (:domain {name})\n"
        f"  (:objects\n" + "\n".join(decl) + ")\n"
        "  (:init\n    " + "\n    ".join(init) + ")\n"
        "  (:goal (and (is-human human)))\n)\n"
    )
