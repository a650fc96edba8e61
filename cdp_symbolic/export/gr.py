"""The Ramirez-Geffner / Pereira goal-recognition benchmark format from solo episodes.

One problem per (goal, episode, observed %): a ``.tar.bz2`` holding

- ``domain.pddl``: the domain file as it is;
- ``template.pddl``: the problem file with its ``:goal`` replaced by
  ``(:goal (and`` / ``<HYPOTHESIS>`` / ``))``;
- ``hyps.dat``: one line per goal, its condition atoms comma-separated (a negative
  literal as ``(not (atom))``);
- ``real_hyp.dat``: the line of the episode's goal;
- ``obs.dat``: the observed ground actions, one a line, agent argument included.

An episode is an exactly uniform linearization of the goal's policy bank
(:func:`cdp_symbolic.policies.sampling.sample_sequence`), every step done by the
solo agent. At p % observed, ``ceil(p/100 * n)`` of the n actions are kept, chosen
uniformly at random without replacement and kept in plan order. A ``-noisy`` twin
adds K extra observations: each at a uniform position 0..n of the plan, a uniform
choice among the agent's ground actions applicable in the state the plan reached there
(the plan itself is not changed by it). Archives are byte-deterministic (sorted
members, mtime 0, uid/gid 0); everything is drawn from ``--seed``.
"""

from __future__ import annotations

import io
import math
import tarfile
from typing import Any

import numpy as np

from cdp_symbolic.errors import CdpInputError

MAX_PROBLEMS = 20_000
"""Archives one export may write (goals x per-goal x percentages x (1 + noisy?)); they are
held in memory until the folder is written (a kitchen archive is about 4.6 kB)."""

MAX_MEMBER = 16 << 20
"""Bytes one archive member may unpack to when an archive is read back."""

HYPOTHESIS = "<HYPOTHESIS>"


def hyp_line(condition: tuple[tuple[bool, str], ...]) -> str:
    """A goal's condition as a hyps.dat line: ``(a x),(not (b y))``."""
    return ",".join(atom if pos else f"(not {atom})" for pos, atom in condition)


def _goal_span(text: str, path: str) -> tuple[int, int]:
    """Start and end offsets of the top-level ``(:goal ...)`` form (comments skipped)."""
    i, n, depth, start = 0, len(text), 0, -1
    while i < n:
        c = text[i]
        if c == ";":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c == "(":
            word, nxt = text[i + 1 : i + 6].lower(), text[i + 6 : i + 7]
            if depth == 1 and start < 0 and word == ":goal" and not (nxt.isalnum() or nxt in "-_"):
                start = i
            depth += 1
        elif c == ")":
            depth -= 1
            if start >= 0 and depth == 1:
                return start, i + 1
        i += 1
    raise CdpInputError("expected a (:goal ...) form in the problem file, found none", path=path)


def template(problem_text: str, path: str = "problem.pddl") -> str:
    """The problem file with its goal replaced by the ``<HYPOTHESIS>`` placeholder."""
    a, b = _goal_span(problem_text, path)
    return problem_text[:a] + f"(:goal (and\n{HYPOTHESIS}\n))" + problem_text[b:]


def observe(n: int, pct: int, rng: np.random.Generator) -> list[int]:
    """``ceil(pct% of n)`` indices of 0..n-1, uniform without replacement, in order."""
    k = math.ceil(pct * n / 100)
    return sorted(int(i) for i in rng.choice(n, size=k, replace=False))


def tar_bz2(files: dict[str, str]) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:bz2", format=tarfile.USTAR_FORMAT) as tar:
        for name in sorted(files):
            data = files[name].encode("utf-8")
            info = tarfile.TarInfo(name)
            info.size, info.mtime, info.mode = len(data), 0, 0o644
            info.uid = info.gid = 0
            info.uname = info.gname = ""
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue()


def read_tar(data: bytes, path: str = "archive") -> dict[str, str]:
    """An archive's regular files as texts; a broken archive or a member past
    :data:`MAX_MEMBER` bytes is refused (:class:`CdpInputError`)."""
    out: dict[str, str] = {}
    try:
        with tarfile.open(fileobj=io.BytesIO(data), mode="r:bz2") as tar:
            for m in tar.getmembers():
                if not m.isfile():
                    continue
                if m.size > MAX_MEMBER:
                    raise CdpInputError(
                        f"expected members of at most {MAX_MEMBER:,} bytes, found "
                        f"{m.name} of {m.size:,}",
                        path=path,
                    )
                f = tar.extractfile(m)
                out[m.name] = (f.read(MAX_MEMBER + 1) if f else b"").decode("utf-8")
    except (tarfile.TarError, EOFError, OSError, UnicodeDecodeError) as err:
        raise CdpInputError(
            f"expected a .tar.bz2 archive of texts, found: {err}", path=path
        ) from err
    return out


def episode_actions(dom: Any, goal: int, rng: np.random.Generator, agent: str) -> list[int]:
    """One uniform linearization of ``goal`` as the agent's ground action indices."""
    from cdp_symbolic.policies.sampling import sample_sequence

    bank = dom.bank.goals[goal]
    out = []
    for bit in sample_sequence(bank, rng):
        a = dom.task.step_action(agent, bank.vocab.steps[bit])
        if a is None:
            raise CdpInputError(
                f"goal {bank.name!r}: step {bank.vocab.steps[bit]} has no ground action "
                f"for agent {agent!r}",
                path="--agent",
            )
        out.append(a)
    return out


def noise(
    dom: Any, plan: list[int], k: int, rng: np.random.Generator, agent: str
) -> list[tuple[int, int]]:
    """``k`` (position, action) pairs: applicable actions of ``agent`` at uniform plan positions."""
    task = dom.task
    states = [task.init]
    for a in plan:
        states.append(task.actions[a].apply(states[-1]))
    out = []
    for _ in range(k):
        pos = int(rng.integers(0, len(plan) + 1))
        cands = [a for a in task.applicable(states[pos]) if task.actions[a].agent == agent]
        if cands:
            out.append((pos, cands[int(rng.integers(0, len(cands)))]))
    return out


def export_gr(
    dom: Any,
    observed: tuple[int, ...] = (10, 30, 50, 70, 100),
    noisy: int = 0,
    per_goal: int = 1,
    seed: int = 0,
    agent: str = "human",
) -> dict[str, str | bytes]:
    """The output folder's files: ``<domain>/<pct>/*.tar.bz2`` (and ``<domain>-noisy/``)
    plus ``export.json`` naming the domain and each hyps line's goal."""
    from pathlib import Path

    from cdp_symbolic.artifacts import dumps

    task, bank = dom.task, dom.bank
    if agent not in task.agents:
        from cdp_symbolic.errors import suggest

        raise CdpInputError(
            f"unknown agent {agent!r}", path="--agent", hint=suggest(agent, list(task.agents))
        )
    n_problems = len(bank) * per_goal * len(observed) * (2 if noisy else 1)
    if n_problems > MAX_PROBLEMS:
        raise CdpInputError(
            f"expected at most {MAX_PROBLEMS:,} problems, found {n_problems:,} "
            "(goals x --per-goal x percentages x noisy twins)",
            path="--per-goal",
        )
    lines = [hyp_line(g.condition) for g in dom.goals.goals]
    for g, line in zip(dom.goals.goals, lines, strict=True):
        if not line:
            raise CdpInputError(
                f"goal {g.name!r} has no condition: no hyps.dat line", path=str(dom.specs_path)
            )
        if lines.count(line) > 1:
            other = dom.goals.goals[lines.index(line)].name
            raise CdpInputError(
                f"goals {other!r} and {g.name!r} have the same condition: "
                "hyps.dat cannot tell them apart",
                path=str(dom.specs_path),
            )
    domain_text = Path(dom.model.domain_path).read_text(encoding="utf-8")
    template_text = template(
        Path(dom.model.problem_path).read_text(encoding="utf-8"), str(dom.model.problem_path)
    )
    hyps = "".join(line + "\n" for line in lines)
    name = dom.name
    files: dict[str, str | bytes] = {}
    problems = []
    for g in range(len(bank)):
        for e in range(per_goal):
            rng = np.random.default_rng(np.random.SeedSequence([seed, g, e]))
            plan = episode_actions(dom, g, rng, agent)
            extra = noise(dom, plan, noisy, rng, agent) if noisy else []
            for pct in observed:
                kept = observe(len(plan), pct, rng)
                variants = [("", [(i, plan[i]) for i in kept])]
                if noisy:
                    # a noise action at plan position p is seen just before plan[p]
                    merged = [(2 * i + 1, a) for i, a in variants[0][1]] + [
                        (2 * p, a) for p, a in extra
                    ]
                    variants.append(("-noisy", sorted(merged, key=lambda x: x[0])))
                for suffix, obs in variants:
                    stem = f"{name}_hyp-{g}_e{e}_{pct}"
                    path = f"{name}{suffix}/{pct}/{stem}.tar.bz2"
                    files[path] = tar_bz2(
                        {
                            "domain.pddl": domain_text,
                            "template.pddl": template_text,
                            "hyps.dat": hyps,
                            "real_hyp.dat": lines[g] + "\n",
                            "obs.dat": "".join(task.actions[a].name + "\n" for _, a in obs),
                        }
                    )
                    problems.append(
                        {
                            "archive": path,
                            "goal": bank.names[g],
                            "episode": e,
                            "observed": pct,
                            "noisy": bool(suffix),
                            "plan_length": len(plan),
                            "observations": len(obs),
                        }
                    )
    files["export.json"] = dumps(
        {
            "format": "gr",
            "domain": name,
            "domain_dir": str(Path(dom.domain_dir).resolve()),
            "specs": str(Path(dom.specs_path).resolve()),
            "agent": agent,
            "seed": seed,
            "per_goal": per_goal,
            "observed": list(observed),
            "noisy": noisy,
            "hypotheses": {line: g.name for line, g in zip(lines, dom.goals.goals, strict=True)},
            "problems": problems,
        }
    )
    return files
