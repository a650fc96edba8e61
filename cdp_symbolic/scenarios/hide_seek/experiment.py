"""Hide-and-seek experiments (Sec. 5.3): the same episode draws for every seeker method.

``draw_episodes`` takes the hider's strategy and both start poses of every episode from
the seed first; episode ``k`` of any method then runs on its own Generator
``default_rng([seed, k])``, so results do not depend on the method list, the episode
count beyond ``k``, or the number of workers. Jobs run in a fixed order (methods, then
episodes) and come back in that order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.scenarios.hide_seek.belief import top
from cdp_symbolic.scenarios.hide_seek.episode import (
    MAX_STEPS,
    EpisodeResult,
    catch_time_stats,
    draw_starts,
)
from cdp_symbolic.scenarios.hide_seek.game import Scenario
from cdp_symbolic.scenarios.hide_seek.grid import GridMap
from cdp_symbolic.scenarios.hide_seek.seekers import SEEKERS
from cdp_symbolic.scenarios.hide_seek.world import Pose
from cdp_symbolic.timing import Progress

#: The paper's three seekers, ours first.
METHODS = ("cdp", "random-explore", "min-distance")


@dataclass(frozen=True, slots=True)
class Draw:
    """What episode ``episode`` is about: the hider's strategy and the start poses."""

    episode: int
    strategy: int
    starts: tuple[Pose, Pose]  # (hider, seeker)


@dataclass(frozen=True, slots=True)
class Record:
    """One played episode of one method."""

    method: str
    draw: Draw
    result: EpisodeResult


def draw_episodes(scenario: Scenario, episodes: int, seed: int) -> list[Draw]:
    """The first ``episodes`` draws of the seed (a prefix of any longer run's)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(episodes):
        strategy = int(rng.integers(len(scenario.policies)))
        out.append(Draw(k, strategy, draw_starts(scenario.world, rng)))
    return out


def play(
    scenario: Scenario, method: str, draw: Draw, seed: int, max_steps: int = MAX_STEPS
) -> Record:
    """Episode ``draw.episode`` with a fresh seeker of ``method``: a simulated-hider
    :class:`~cdp_symbolic.session.hide_seek.HideSeekSession` played to the end (the loop
    a person's session runs)."""
    from cdp_symbolic.session.hide_seek import HideSeekSession

    s = HideSeekSession(
        scenario, method, None, seed, None, True, draw.episode, max_steps=max_steps, draw=draw
    )
    while not s.finished:
        if s.turn == "hider":
            s.human_turn()
        else:
            s.robot_turn()
    return s.record()


def _chunk(
    scenario: Scenario, jobs: Sequence[tuple[str, Draw]], seed: int, max_steps: int
) -> list[Record]:
    return [play(scenario, m, d, seed, max_steps) for m, d in jobs]


def run_experiment(
    scenario: Scenario,
    methods: Sequence[str],
    draws: Sequence[Draw],
    seed: int,
    workers: int = 1,
    progress: Progress | None = None,
    max_steps: int = MAX_STEPS,
) -> list[Record]:
    """Every method on every draw; joblib processes when ``workers > 1``."""
    for m in methods:
        if m not in SEEKERS:
            raise CdpInputError(
                f"unknown seeker {m!r}", param="methods", hint="choose from " + ", ".join(SEEKERS)
            )
    jobs = [(m, d) for m in methods for d in draws]
    total, out = len(jobs), []
    if workers <= 1:
        for k, (m, d) in enumerate(jobs):
            out.append(play(scenario, m, d, seed, max_steps))
            if progress:
                progress("episodes", k + 1, total)
        return out
    from joblib import Parallel, delayed

    size = max(1, -(-total // (4 * workers)))  # ~4 chunks per worker, for the progress bar
    chunks = [jobs[i : i + size] for i in range(0, total, size)]
    parallel = Parallel(n_jobs=workers, return_as="generator")
    for part in parallel(delayed(_chunk)(scenario, c, seed, max_steps) for c in chunks):
        out.extend(part)
        if progress:
            progress("episodes", len(out), total)
    return out


def results(
    records: Sequence[Record], methods: Sequence[str], config: dict[str, Any]
) -> dict[str, Any]:
    """``{"methods": {m: {"time_to_catch": {"mean", "se"}, "caught", "episodes"}}, "config"}``."""
    out: dict[str, Any] = {"methods": {}, "config": config}
    for m in methods:
        stats = catch_time_stats([r.result for r in records if r.method == m])
        out["methods"][m] = {
            "time_to_catch": {"mean": round(stats.mean, 6), "se": round(stats.se, 6)},
            "caught": stats.caught,
            "episodes": stats.n,
        }
    return out


def _pose(grid: GridMap, pose: Pose) -> list[str]:
    return [grid.cell_name(pose.cell), pose.heading.name]


def record_json(scenario: Scenario, rec: Record) -> dict[str, Any]:
    """One ``episodes.jsonl`` line: the draw, the outcome and the whole trace."""
    grid, names, res = scenario.world.grid, scenario.names, rec.result
    frames = []
    for t, f in enumerate(res.trace, start=1):
        frame: dict[str, Any] = {
            "t": t,
            "hider": _pose(grid, f.hider),
            "seeker": _pose(grid, f.seeker),
            "hider_action": f.hider_action,
            "seeker_action": f.seeker_action,
            "seen": f.seen,
        }
        if f.belief is not None:
            b = np.asarray(f.belief)
            frame["top3"] = [[names[i], round(float(b[i]), 4)] for i in top(b, 3)]
        frames.append(frame)
    return {
        "method": rec.method,
        "episode": rec.draw.episode,
        "strategy": res.strategy,
        "start": {"hider": _pose(grid, res.start[0]), "seeker": _pose(grid, res.start[1])},
        "caught": res.caught,
        "steps": res.steps,
        "sightings": res.sightings,
        "trace": frames,
    }


def catch_table(res: dict[str, Any], title: str) -> list[str]:
    """The time-to-catch table's lines (mean ± standard error per method), under
    ``title``: ``cdp eval``'s results.md and the live-session report share it."""
    lines = [
        f"## {title}",
        "",
        "| method | episodes | caught | time to catch (mean ± se) |",
        "|---|---:|---:|---:|",
    ]
    for m, r in res["methods"].items():
        t = r["time_to_catch"]
        lines.append(f"| {m} | {r['episodes']} | {r['caught']} | {t['mean']:.2f} ± {t['se']:.2f} |")
    return lines


def markdown(res: dict[str, Any]) -> str:
    """The results table (mean ± standard error of the time to catch)."""
    cfg = res["config"]
    lines = catch_table(res, f"{cfg['domain']}: time to catch")
    lines += [
        "",
        f"Steps until capture, capped at {cfg['max_steps']} (uncaught episodes count "
        f"{cfg['max_steps']}); seed {cfg['seed']}; the same {cfg['episodes']} "
        "(strategy, start) draws for every method.",
    ]
    return "\n".join(lines) + "\n"


def bar_chart(res: dict[str, Any]) -> bytes:
    """Mean time to catch per method with standard-error bars (the paper's Fig.): PNG bytes."""
    import io

    from matplotlib.figure import Figure

    methods = list(res["methods"])
    means = [res["methods"][m]["time_to_catch"]["mean"] for m in methods]
    ses = [res["methods"][m]["time_to_catch"]["se"] for m in methods]
    fig = Figure(figsize=(1.3 * len(methods) + 1.8, 3.4))
    ax = fig.subplots()
    ax.bar(
        range(len(methods)),
        means,
        yerr=ses,
        capsize=4,
        color=[f"C{i}" for i in range(len(methods))],
    )
    ax.set_xticks(range(len(methods)))
    ax.set_xticklabels(methods, fontsize=8)
    ax.set_ylabel("time to catch (steps)")
    ax.set_ylim(0, res["config"]["max_steps"] * 1.05)
    ax.set_title(
        f"{res['config']['domain']}: mean ± se over {res['config']['episodes']} episodes",
        fontsize=9,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    return buf.getvalue()
