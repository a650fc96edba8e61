"""``cdp diagnose DOMAIN_DIR [--json] [--out DIR] [--goals a,b,...]``: how ambiguous the goals are.

Exact worst-case distinctiveness per pair (with a witness prefix), the expected
identification time of each goal by a passive observer, and the steps that give each
goal away (SPEC §11; definitions in ``docs/diagnose.md``). Past ``--max-states`` the
command falls back to Monte Carlo (``--samples``, ``--seed``) unless ``--exact-only``;
``--robot METHOD`` adds E[T_id] measured in simulation with that robot.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from cdp_symbolic.commands.output import console, print_json, progress_bar, table

#: Above this many (estimated) done-sets the pass draws a progress bar on stderr.
PROGRESS_FROM = 200_000


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.inference.distinct import MAX_STATES
    from cdp_symbolic.inference.distinct_mc import SAMPLES

    p.add_argument("domain_dir")
    p.add_argument("--specs")
    p.add_argument("--goals", help="comma-separated goal names: the observer's candidates "
                                   "(default: every goal)")
    p.add_argument("--top", type=int, default=5, help="ambiguous pairs to list (default: 5)")
    p.add_argument("--max-states", type=int, default=MAX_STATES,
                   help=f"past this many (D, L) states, fall back to Monte Carlo (default: "
                        f"{MAX_STATES:,})")
    p.add_argument("--exact-only", action="store_true",
                   help="refuse (exit 2) past --max-states instead of falling back")
    p.add_argument("--samples", type=int, default=SAMPLES,
                   help=f"Monte Carlo: linearizations per goal (default: {SAMPLES:,})")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the Monte Carlo samples and of the --robot episodes")
    p.add_argument("--robot", help="also measure E[T_id] in simulation with this robot "
                                   "method (a `cdp eval` method name)")
    p.add_argument("--trials", type=int, default=3,
                   help="--robot: episodes per goal (default: 3)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", help="write diagnose.json, diagnose.md and two PNGs here")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.inference.distinct import (
        StateLimitError,
        distinctiveness,
        estimate_states,
    )

    robot = _check_robot(args.robot)
    if args.max_states < 1:
        raise CdpInputError(f"expected a positive number, found {args.max_states}",
                            path="--max-states")
    if args.top < 0:
        raise CdpInputError(f"expected a count >= 0, found {args.top}", path="--top")
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    bank = dom.bank
    goals = _parse_goals(args.goals, bank.names)
    t0 = time.perf_counter()
    try:
        if estimate_states(bank, goals) >= PROGRESS_FROM:
            with progress_bar() as bar:
                res = distinctiveness(bank, goals, args.max_states, bar)
        else:
            res = distinctiveness(bank, goals, args.max_states)
        data = to_json(res, args.top)
    except StateLimitError:
        if args.exact_only:
            raise
        data = _monte_carlo(bank, goals, args)
    seconds = time.perf_counter() - t0
    if robot is not None:
        data["with_robot"] = with_robot(dom, goals, data, robot, args.trials, args.seed)
    if args.out is not None:
        from cdp_symbolic.artifacts import dumps, write_dir_atomic

        write_dir_atomic(Path(args.out), {
            "diagnose.json": dumps(data),
            "diagnose.md": markdown(data, dom.name),
            "wcd_heatmap.png": wcd_heatmap(data, dom.name),
            "id_ratio.png": ratio_chart(data, dom.name),
        })
    if args.json:
        print_json(data)
        return 0
    _print_report(data, dom.name, seconds, args.out)
    return 0


def _check_robot(name: str | None) -> str | None:
    """The registry name of ``--robot`` (an old alias gives a notice on stderr)."""
    if name is None:
        return None
    import sys

    from cdp_symbolic.baselines.registry import METHODS, resolve
    from cdp_symbolic.errors import CdpInputError, suggest

    name, notice = resolve(name)
    if notice:
        sys.stderr.write(notice + "\n")
    if name not in METHODS:
        raise CdpInputError(f"unknown method {name!r}", path="--robot",
                            hint=suggest(name, list(METHODS)))
    return name


def _monte_carlo(bank: Any, goals: list[int], args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from cdp_symbolic.inference.distinct_mc import sampled_distinctiveness

    rng = np.random.default_rng(np.random.SeedSequence([args.seed]))
    res = sampled_distinctiveness(bank, rng, goals, args.samples)
    data = mc_json(res, args.top)
    data["seed"] = args.seed
    data["state_limit"] = args.max_states
    return data


def with_robot(dom: Any, goals: list[int], data: dict[str, Any], method: str, trials: int,
               seed: int) -> dict[str, Any]:
    """E[T_id] in simulated episodes with ``method``, beside the passive value.

    T_id of an episode: the human steps until the exact belief, replayed through
    ``Tracker``, is positive for the true goal alone among the candidates (``--goals``),
    or the human's step count at the end if that never happens.
    """
    import numpy as np

    from cdp_symbolic.evaluation.runner import plan_jobs, run_here
    from cdp_symbolic.inference.tracker import Tracker

    bank = dom.bank
    cand = np.array(goals, dtype=int)
    episodes = run_here(dom.task, bank, plan_jobs([method], len(bank), trials, goals), seed)
    per_goal: dict[str, dict[str, Any]] = {}
    for g in goals:
        name = bank.names[g]
        times, humans = [], []
        for ep in (e for e in episodes if e.goal == name):
            tr = Tracker(dom.task, bank)
            t_id, h = (0 if len(cand) == 1 else None), 0
            for turn in ep.turns:
                if turn.step is None:
                    continue
                tr.apply(turn.agent, turn.step)
                if turn.agent != tr.human:
                    continue
                h += 1
                alive = tr.belief[cand] > 0
                if t_id is None and alive.sum() == 1 and tr.belief[g] > 0:
                    t_id = h
            times.append(h if t_id is None else t_id)
            humans.append(h)
        arr = np.array(times, dtype=float)
        se = float(arr.std(ddof=1)) / np.sqrt(len(arr)) if len(arr) > 1 else 0.0
        passive = data["expected_id_steps"][name]
        per_goal[name] = {"passive": passive, "simulated": round(float(arr.mean()), 6),
                          "se": round(se, 6),
                          "difference": round(float(arr.mean()) - passive, 6),
                          "t_id": times, "human_steps": humans}
    return {"method": method, "trials": trials, "seed": seed,
            "passive_method": data["method"], "goals": per_goal}


def _parse_goals(text: str | None, names: tuple[str, ...]) -> list[int]:
    from cdp_symbolic.errors import CdpInputError, suggest

    if text is None:
        return list(range(len(names)))
    picked = [g.strip() for g in text.split(",") if g.strip()]
    if not picked:
        raise CdpInputError("no goal given", path="--goals")
    for g in picked:
        if g not in names:
            raise CdpInputError(f"unknown goal {g!r}", path="--goals", hint=suggest(g, names))
    if len(set(picked)) != len(picked):
        raise CdpInputError("a goal is named twice", path="--goals")
    return [names.index(g) for g in picked]


def to_json(res: Any, top: int) -> dict[str, Any]:
    """The ``--json`` object: floats rounded from the exact values, which sit under "exact"."""
    names = list(res.goals)
    ident = res.identification

    def r(x: Any) -> float:
        return round(float(x), 6)

    def pair(a: int, b: int) -> str:
        return f"{names[a]}|{names[b]}"

    return {
        "method": "exact",
        "goals": names,
        "wcd": [list(row) for row in res.wcd],
        "wcd_max": res.wcd_max,
        "witness": {pair(a, b): list(w) for (a, b), w in sorted(res.witness.items())},
        "expected_id_steps": {g.name: r(g.expected_id_steps) for g in ident},
        "p_identified_before_end": {g.name: r(g.p_identified_before_end) for g in ident},
        "revealing_steps": {g.name: {s: r(p) for s, p in g.revealing.items()} for g in ident},
        "length": {g.name: r(g.expected_length) for g in ident},
        "id_ratio": {g.name: r(g.ratio) for g in ident},
        "most_ambiguous": [{"goals": [names[a], names[b]], "wcd": res.wcd[a][b],
                            "witness": list(res.witness[(a, b)])}
                           for a, b in res.most_ambiguous(top)],
        "never_identified_early": [g.name for g in ident if g.p_identified_before_end == 0],
        "exact": {
            "expected_id_steps": {g.name: str(g.expected_id_steps) for g in ident},
            "p_identified_before_end": {g.name: str(g.p_identified_before_end) for g in ident},
        },
        "states": res.states,
        "state_bound": res.state_bound,
    }


def mc_json(res: Any, top: int) -> dict[str, Any]:
    """The ``--json`` object of the Monte Carlo fallback: the same keys (point estimates),
    "method": "monte-carlo", "samples", the 95 % intervals under "ci"; the wcd entries
    are lower bounds."""
    names = list(res.goals)
    ident = res.identification

    def r(x: Any) -> float:
        return round(float(x), 6)

    def ci(iv: Any) -> list[float]:
        return [r(iv.low), r(iv.high)]

    return {
        "method": "monte-carlo",
        "samples": res.samples,
        "goals": names,
        "wcd": [list(row) for row in res.wcd],
        "wcd_max": res.wcd_max,
        "wcd_is_lower_bound": True,
        "witness": {f"{names[a]}|{names[b]}": list(w) for (a, b), w in sorted(res.witness.items())},
        "expected_id_steps": {g.name: r(g.expected_id_steps.mean) for g in ident},
        "p_identified_before_end": {g.name: r(g.p_identified_before_end.mean) for g in ident},
        "revealing_steps": {g.name: {s: r(p.mean) for s, p in g.revealing.items()}
                            for g in ident},
        "length": {g.name: r(g.expected_length) for g in ident},
        "id_ratio": {g.name: r(g.ratio) for g in ident},
        "most_ambiguous": [{"goals": [names[a], names[b]], "wcd": res.wcd[a][b],
                            "witness": list(res.witness[(a, b)])}
                           for a, b in res.most_ambiguous(top)],
        "never_identified_early": [g.name for g in ident
                                   if g.p_identified_before_end.mean == 0],
        "ci": {
            "level": 0.95,
            "expected_id_steps": {g.name: ci(g.expected_id_steps) for g in ident},
            "p_identified_before_end": {g.name: ci(g.p_identified_before_end) for g in ident},
            "revealing_steps": {g.name: {s: ci(p) for s, p in g.revealing.items()}
                                for g in ident},
        },
    }


def _short(steps: list[str], limit: int = 6) -> str:
    if len(steps) <= limit:
        return " ".join(steps) or "(none: they differ at the first step)"
    return " ".join(steps[:3]) + f" ... ({len(steps) - 5} more) ... " + " ".join(steps[-2:])


def _rows(data: dict[str, Any]) -> list[list[Any]]:
    ci = data.get("ci")
    rows = []
    for g in data["goals"]:
        rev = data["revealing_steps"][g]
        shown = ", ".join(f"{s} {p:.2f}" for s, p in list(rev.items())[:3])
        e, p = f"{data['expected_id_steps'][g]:.2f}", f"{data['p_identified_before_end'][g]:.3f}"
        if ci is not None:
            (e_lo, e_hi), (p_lo, p_hi) = ci["expected_id_steps"][g], \
                ci["p_identified_before_end"][g]
            e, p = f"{e} [{e_lo:.2f}, {e_hi:.2f}]", f"{p} [{p_lo:.3f}, {p_hi:.3f}]"
        rows.append([g, f"{data['length'][g]:g}", e, f"{data['id_ratio'][g]:.2f}", p,
                     (shown + (" ..." if len(rev) > 3 else "")) or "-"])
    return rows


_COLUMNS = ["goal", "|g|", "E[T_id]", "E[T_id]/|g|", "P(T_id<|g|)",
            "revealing steps (first-seen mass)"]
_ROBOT_COLUMNS = ["goal", "passive E[T_id]", "with robot (mean ± se)", "difference",
                  "episodes"]


def _header(data: dict[str, Any], name: str, seconds: float | None = None) -> list[str]:
    took = "" if seconds is None else f" in {seconds:.2f} s"
    n = len(data["goals"])
    if data["method"] == "exact":
        return [f"{name}: {n} goals; wcd_max = {data['wcd_max']}; exact pass over "
                f"{data['states']:,} (D, L) states{took}"]
    return [f"{name}: {n} goals; MONTE CARLO ({data['samples']:,} samples per goal, 95 % CI, "
            f"seed {data['seed']}){took}",
            f"the exact pass passed --max-states {data['state_limit']:,} (D, L) states; "
            "every value below is an estimate",
            f"wcd_max >= {data['wcd_max']}: wcd here is the longest common prefix among the "
            "sampled sequences, a lower bound on the exact wcd"]


def _robot_title(w: dict[str, Any]) -> str:
    return (f"with robot {w['method']} ({w['trials']} episodes per goal, seed {w['seed']}; "
            "T_id = human steps until only the true goal has b > 0; passive = "
            f"{w['passive_method']})")


def _robot_rows(w: dict[str, Any]) -> list[list[Any]]:
    return [[g, f"{r['passive']:.2f}", f"{r['simulated']:.2f} ± {r['se']:.2f}",
             f"{r['difference']:+.2f}", len(r["t_id"])] for g, r in w["goals"].items()]


def _print_report(data: dict[str, Any], name: str, seconds: float, out: str | None) -> None:
    c = console()
    for line in _header(data, name, seconds):
        c.print(line)
    lower = " (lower bounds from the samples)" if data["method"] != "exact" else ""
    c.print(table(f"most ambiguous pairs (wcd = longest common prefix){lower}",
                  ["goals", "wcd", "witness prefix"],
                  [[" / ".join(p["goals"]), p["wcd"], _short(p["witness"])]
                   for p in data["most_ambiguous"]]))
    never = data["never_identified_early"]
    seen = " in the samples" if data["method"] != "exact" else ""
    c.print(f"never identified before completion{seen}: " + (", ".join(never) if never
                                                              else "none"))
    how = "exact" if data["method"] == "exact" else \
        f"Monte Carlo, {data['samples']:,} samples per goal, 95 % CI"
    c.print(table(f"passive identification (human alone, uniform linearization; {how})",
                  _COLUMNS, _rows(data)))
    ets = data["expected_id_steps"].values()
    c.print(f"E[T_id] ranges from {min(ets):.2f} to {max(ets):.2f} steps")
    if "with_robot" in data:
        c.print(table(_robot_title(data["with_robot"]), _ROBOT_COLUMNS,
                      _robot_rows(data["with_robot"])))
    if out is not None:
        c.print(f"wrote {out}/diagnose.json, diagnose.md, wcd_heatmap.png, id_ratio.png")


def markdown(data: dict[str, Any], name: str) -> str:
    """diagnose.md: the report as Markdown tables."""
    lines = [f"# Distinctiveness of {name}", "", *(line + "." for line in _header(data, name)),
             "", "## Most ambiguous pairs", "", "| goals | wcd | witness prefix |",
             "|---|---|---|"]
    for p in data["most_ambiguous"]:
        lines.append(f"| {' / '.join(p['goals'])} | {p['wcd']} | {' '.join(p['witness'])} |")
    never = data["never_identified_early"]
    lines += ["", "Never identified before completion: " + (", ".join(never) or "none") + ".",
              "", "## Passive identification", "",
              "| " + " | ".join(_COLUMNS) + " |", "|" + "---|" * len(_COLUMNS)]
    lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in _rows(data)]
    if "with_robot" in data:
        w = data["with_robot"]
        lines += ["", "## " + _robot_title(w), "",
                  "| " + " | ".join(_ROBOT_COLUMNS) + " |", "|" + "---|" * len(_ROBOT_COLUMNS)]
        lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in _robot_rows(w)]
    return "\n".join(lines) + "\n"


def _cluster_order(data: dict[str, Any]) -> list[int]:
    """Goals ordered by average-linkage clustering on 1 - wcd / min(|g1|, |g2|)."""
    n = len(data["goals"])
    if n < 3:
        return list(range(n))
    from scipy.cluster.hierarchy import leaves_list, linkage
    from scipy.spatial.distance import squareform

    wcd = data["wcd"]
    dist = [[0.0 if i == j else 1.0 - wcd[i][j] / max(1, min(wcd[i][i], wcd[j][j]))
             for j in range(n)] for i in range(n)]
    return [int(i) for i in leaves_list(linkage(squareform(dist), "average",
                                                optimal_ordering=True))]


def _png(fig: Any) -> bytes:
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def wcd_heatmap(data: dict[str, Any], name: str) -> bytes:
    """The wcd matrix with goals clustered: PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = _cluster_order(data)
    labels = [data["goals"][i] for i in order]
    mat = [[data["wcd"][i][j] for j in order] for i in order]
    n = len(order)
    size = max(4.0, 0.28 * n + 2.5)
    fig, ax = plt.subplots(figsize=(size + 1, size))
    # the diagonal (|g|) would swamp the colour scale: grey it out
    import numpy as np

    masked = np.ma.masked_array(np.array(mat, dtype=float), mask=np.eye(n, dtype=bool))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    im = ax.imshow(masked, cmap=cmap, vmin=0)
    ax.set_xticks(range(n))
    ax.set_yticks(range(n))
    ax.set_xticklabels(labels, rotation=70, ha="right", fontsize=7)
    ax.set_yticklabels(labels, fontsize=7)
    if n <= 12:
        for i in range(n):
            for j in range(n):
                ax.text(j, i, str(mat[i][j]), ha="center", va="center", fontsize=7, color="w")
    fig.colorbar(im, ax=ax, label="wcd (longest common prefix; grey diagonal = the goal)")
    ax.set_title(f"{name}: worst-case distinctiveness", fontsize=10)
    return _png(fig)


def ratio_chart(data: dict[str, Any], name: str) -> bytes:
    """E[T_id] / |g| per goal, with P(T_id < |g|) as a marker: PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    goals = data["goals"]
    n = len(goals)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.3 * n + 2), 3.6))
    ax.bar(range(n), [data["id_ratio"][g] for g in goals], color="C0", label="E[T_id] / |g|")
    ax.plot(range(n), [data["p_identified_before_end"][g] for g in goals], "C1o", ms=4,
            label="P(T_id < |g|)")
    ax.set_xticks(range(n))
    ax.set_xticklabels(goals, rotation=70, ha="right", fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False)
    ax.set_title(f"{name}: passive identification time", fontsize=10, loc="right")
    return _png(fig)
