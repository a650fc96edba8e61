"""Real sessions as data: export a sessions database, report it like ``cdp eval``.

``export`` replays every finished collaborative session's stored turns through the
exact filter (:class:`~cdp_symbolic.inference.tracker.Tracker`, the server's epsilon)
and writes each as one line of ``cdp eval``'s ``episodes.jsonl`` schema
(:meth:`Episode.to_json`), with two more keys, ``participant`` and ``session``; the
episode's ``trial`` is the participant's index, so ``cdp eval``'s paired statistics
(same goal and trial) pair one participant's episodes of one goal under two methods.
The questionnaire answers go to ``answers.jsonl``; each human step's likelihood terms
(``pi``: the goal's normalised next-step probability over the applicable moves, ``n``:
how many moves were applicable) to ``human_steps.jsonl``, from which ``report`` fits
the human noise epsilon by maximum likelihood.

Nothing here needs the web framework; nothing opens the database for writing.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.scenarios.collab import Episode, TurnRecord, _record
from cdp_symbolic.serve.store import APPLICATION_ID, SCHEMA_VERSION

EXPORT_CARD = "export.json"
CHI2_95 = 3.841458820694124  # the 95 % quantile of chi-square with 1 degree of freedom


# -- reading a database -----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Stored:
    """One stored session with its turns and answers."""

    row: dict[str, Any]
    turns: list[dict[str, Any]]
    answers: dict[str, int]
    participant_index: int


def read_db(path: Path | str) -> tuple[dict[str, str], list[Stored]]:
    """The database's meta and every session, read-only (a running server may write)."""
    path = Path(path)
    if not path.is_file():
        raise CdpInputError(
            "expected a sessions database (cdp serve --db), found no file", path=path
        )
    try:
        db = sqlite3.connect(f"file:{path.resolve()}?mode=ro", uri=True)
        try:
            app = db.execute("PRAGMA application_id").fetchone()[0]
            version = db.execute("PRAGMA user_version").fetchone()[0]
            if app != APPLICATION_ID or version != SCHEMA_VERSION:
                raise CdpInputError(
                    f"expected a cdp serve sessions database of schema {SCHEMA_VERSION}, "
                    f"found application id {app:#x}, version {version}",
                    path=path,
                )
            meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
            index = dict(db.execute("SELECT name, idx FROM participants").fetchall())
            cols = [
                "id",
                "participant",
                "kind",
                "domain",
                "method",
                "goal",
                "seed",
                "trial",
                "episode",
                "created",
                "finished",
            ]
            sessions = []
            for r in db.execute(f"SELECT {', '.join(cols)} FROM sessions ORDER BY created, id"):
                row = dict(zip(cols, r, strict=True))
                turns = [
                    {
                        "t": i,
                        "agent": a,
                        "step": s,
                        "text": x,
                        "why": w,
                        "proposal": json.loads(p) if p else None,
                        "ts": ts,
                    }
                    for i, a, s, x, w, p, ts in db.execute(
                        "SELECT idx, agent, step, text, why, proposal, ts FROM turns "
                        "WHERE session_id = ? ORDER BY idx",
                        (row["id"],),
                    )
                ]
                answers = dict(
                    db.execute(
                        "SELECT item, value FROM answers WHERE session_id = ? ORDER BY item",
                        (row["id"],),
                    ).fetchall()
                )
                sessions.append(Stored(row, turns, answers, int(index[row["participant"]])))
        finally:
            db.close()
    except sqlite3.DatabaseError as err:
        raise CdpInputError(f"not a sessions database: {err}", path=path) from err
    return meta, sessions


# -- one episode from stored turns ---------------------------------------------------


def replay_episode(
    task: Any, bank: Any, s: Stored, epsilon: float = 0.0, human: str = "human"
) -> tuple[Episode | None, list[dict[str, Any]]]:
    """The stored session as an :class:`Episode` (None: no goal to measure against) and
    its human steps' likelihood terms."""
    from cdp_symbolic.inference.tracker import Tracker
    from cdp_symbolic.policies.moves import open_moves

    tr = Tracker(task, bank, human=human, epsilon=epsilon)
    raw, steps, robot_bits = [], [], []
    for t in s.turns:
        agent, step = t["agent"], t["step"]
        if agent == human and step is not None:
            moves = open_moves(task, bank.vocab, tr.state, tr.done, human)
            steps.append((tr.state, tr.done, tr.human_done, step, moves))
        if step is not None:
            tr.apply(agent, step)
            if agent != human:
                bit = bank.vocab.index.get(step)
                robot_bits.append((t["t"], bit))
        p = t["proposal"] or {}
        terms = p.get("terms") if agent != human else None
        considered = tuple((c[0], c[1]) for c in p.get("considered", ()))
        raw.append((t["t"], agent, step, tr.belief.copy(), terms, considered))
    goal = s.row["goal"]
    if goal is None:  # an unassigned goal: the one the episode completed, if just one
        complete = [g.name for g in bank.goals if g.is_complete(tr.done)]
        goal = complete[0] if len(complete) == 1 else None
    if goal is None:
        return None, []
    gi = bank.index(goal)
    g = bank.goals[gi]
    terms_out = []
    for state, done, mine, step, moves in steps:
        probs = [g.pi(m.bit, done, mine) if m.bit is not None else 0.0 for m in moves]
        z = sum(probs)
        k = [m.step for m in moves].index(step)
        terms_out.append(
            {
                "session": s.row["id"],
                "participant": s.row["participant"],
                "goal": goal,
                "step": step,
                "pi": probs[k] / z if z > 0 else 0.0,
                "n": len(moves),
            }
        )
        del state
    turns = tuple(_record(t, a, st, bank, b, gi, terms, c) for t, a, st, b, terms, c in raw)
    off = tuple(t for t, bit in robot_bits if bit is None or not (g.mask >> bit) & 1)
    ep = Episode(
        g.name,
        s.row["method"],
        s.participant_index,
        g.realized_length(tr.done),
        turns,
        (),
        off,
        human,
    )
    return ep, terms_out


def export_files(domain: Any, meta: dict[str, str], sessions: list[Stored]) -> dict[str, str]:
    """The export folder's files (see the module docstring)."""
    from cdp_symbolic.artifacts import dumps, jsonl

    epsilon = float(meta.get("epsilon", 0.0))
    episodes, answers, steps, summary, skipped = [], [], [], [], []
    for s in sessions:
        r = s.row
        summary.append(
            {
                "session": r["id"],
                "participant": r["participant"],
                "participant_index": s.participant_index,
                "kind": r["kind"],
                "method": r["method"],
                "goal": r["goal"],
                "seed": r["seed"],
                "episode": r["episode"],
                "turns": len(s.turns),
                "finished": r["finished"] is not None,
                "seconds": round(
                    (s.turns[-1]["ts"] if s.turns else r["created"]) - r["created"], 3
                ),
            }
        )
        if s.answers:
            answers.append(
                {
                    "session": r["id"],
                    "participant": r["participant"],
                    "method": r["method"],
                    "goal": r["goal"],
                    "answers": s.answers,
                }
            )
        if r["finished"] is None or r["kind"] != "collab":
            continue
        ep, terms = replay_episode(domain.task, domain.bank, s, epsilon)
        if ep is None:
            skipped.append(r["id"])
            continue
        episodes.append({**ep.to_json(), "participant": r["participant"], "session": r["id"]})
        steps += terms
    card = {
        "source": "cdp serve sessions database",
        "domain": meta.get("domain"),
        "domain_name": domain.name,
        "epsilon": epsilon,
        "sessions": len(sessions),
        "episodes": len(episodes),
        "skipped_without_goal": skipped,
        "trial": "the participant's index (in order of arrival)",
        "files": ["episodes.jsonl", "answers.jsonl", "human_steps.jsonl", "sessions.json"],
    }
    return {
        EXPORT_CARD: dumps(card),
        "episodes.jsonl": jsonl(episodes),
        "answers.jsonl": jsonl(answers),
        "human_steps.jsonl": jsonl(steps),
        "sessions.json": dumps(summary),
    }


# -- reading an export back ----------------------------------------------------------


def episode_from_json(d: dict[str, Any]) -> Episode:
    """An :class:`Episode` from one line of ``episodes.jsonl`` (cdp eval's schema)."""
    turns = tuple(
        TurnRecord(
            t["t"],
            t["agent"],
            t["step"],
            tuple((g, p) for g, p in t["top3"]),
            t["rank"],
            dict(t.get("terms", {})),
            tuple((s, v) for s, v in t.get("considered", ())),
            t.get("ahead"),
            t.get("tied", 1),
        )
        for t in d["turns"]
    )
    return Episode(
        d["goal"],
        d["method"],
        d["trial"],
        d["goal_steps"],
        turns,
        (),
        tuple(d.get("robot_off_goal", ())),
        d.get("human", "human"),
    )


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        raise CdpInputError("expected a file of cdp sessions export", path=path)
    out = []
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if line.strip():
            try:
                out.append(json.loads(line))
            except ValueError as err:
                raise CdpInputError(
                    f"expected one JSON object per line: {err}", path=path, line=i
                ) from err
    return out


# -- the human noise epsilon ---------------------------------------------------------


def loglik(eps: float, pi: np.ndarray, n: np.ndarray) -> float:
    """sum log((1 - eps) pi_i + eps / n_i): the simulated human's model (SPEC §3)."""
    with np.errstate(divide="ignore"):
        return float(np.log((1.0 - eps) * pi + eps / n).sum())


def fit_epsilon(pi: Sequence[float], n: Sequence[int]) -> dict[str, Any]:
    """Maximum-likelihood epsilon in [0, 1] with a 95 % profile-likelihood interval.

    The log-likelihood is concave in epsilon (a sum of logs of linear functions), so
    its derivative is decreasing: the maximum is found by bisection on the derivative,
    each end of the interval by bisection on ``2 (L(eps_hat) - L(eps)) = 3.84``.
    """
    p, k = np.asarray(pi, float), np.asarray(n, float)
    if len(p) == 0:
        return {"epsilon": None, "ci95": None, "steps": 0, "note": "no human steps"}

    def grad(e: float) -> float:
        den = (1.0 - e) * p + e / k
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.where(den > 0, (1.0 / k - p) / den, np.inf).sum())

    if grad(0.0) <= 0:
        hat = 0.0
    elif grad(1.0) >= 0:
        hat = 1.0
    else:
        lo, hi = 0.0, 1.0
        for _ in range(200):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if grad(mid) > 0 else (lo, mid)
        hat = (lo + hi) / 2
    top = loglik(hat, p, k)

    def edge(a: float, b: float) -> float:  # a inside the interval, b maybe outside
        if 2 * (top - loglik(b, p, k)) <= CHI2_95:
            return b
        for _ in range(200):
            mid = (a + b) / 2
            a, b = (mid, b) if 2 * (top - loglik(mid, p, k)) <= CHI2_95 else (a, mid)
        return (a + b) / 2

    lo, hi = edge(hat, 0.0), edge(hat, 1.0)
    return {
        "epsilon": round(hat, 6),
        "ci95": [round(lo, 6), round(hi, 6)],
        "steps": int(len(p)),
        "off_policy_steps": int((p == 0).sum()),
        "loglik": round(top, 6) if math.isfinite(top) else None,
        "method": "maximum likelihood of (1 - eps) pi_g(s | D) + eps / |applicable|; "
        "95 % profile-likelihood interval (chi-square, 1 df)",
    }


def report_files(folder: Path) -> dict[str, str | bytes]:
    """``results.json`` / ``.md`` / ``.png`` from an export, as cdp eval writes them."""
    from cdp_symbolic.artifacts import dumps
    from cdp_symbolic.commands.evaluate import MAIN, PANELS
    from cdp_symbolic.evaluation.report import bar_chart, markdown, results

    card_path = folder / EXPORT_CARD
    if not card_path.is_file():
        raise CdpInputError(
            f"expected a folder written by cdp sessions export (no {EXPORT_CARD})", path=folder
        )
    card = json.loads(card_path.read_text(encoding="utf-8"))
    if card.get("kind") == "hideseek":
        return hideseek_report_files(folder, card)
    lines = read_jsonl(folder / "episodes.jsonl")
    episodes = [episode_from_json(d) for d in lines]
    methods = list(dict.fromkeys(e.method for e in episodes))
    order = {m: i for i, m in enumerate(MAIN + ("passive", "oracle"))}
    methods.sort(key=lambda m: order.get(m, len(order)))
    participants = sorted({d["participant"] for d in lines})
    config = {
        "domain": card.get("domain_name"),
        "methods": methods,
        "source": "live sessions (cdp serve)",
        "participants": len(participants),
        "trials": "one per participant (trial = participant index)",
        "seed": 0,
        "epsilon": card.get("epsilon", 0.0),
        "belief": "exact Bayes filter",
        "paired_by": "participant and goal",
    }
    res = results(episodes, methods, config)
    steps = read_jsonl(folder / "human_steps.jsonl")
    res["human_noise"] = fit_epsilon([s["pi"] for s in steps], [s["n"] for s in steps])
    answers = read_jsonl(folder / "answers.jsonl")
    res["questionnaire"] = questionnaire_summary(answers, methods)
    md = markdown(res) + _noise_md(res["human_noise"]) + _questionnaire_md(res["questionnaire"])
    files: dict[str, str | bytes] = {"results.json": dumps(res), "results.md": md}
    if methods:
        files["results.png"] = bar_chart(res, methods, PANELS, f"{config['domain']}: live sessions")
    return files


@dataclass(frozen=True)
class _Outcome:
    """What ``experiment.results`` reads of a record: the method, caught, steps."""

    method: str
    caught: bool
    steps: int

    @property
    def result(self) -> _Outcome:
        return self


HIDESEEK_METRICS = ("time_to_catch",)  # lower is better (paired.verdict's default)


def hideseek_report_files(folder: Path, card: dict[str, Any]) -> dict[str, str | bytes]:
    """A hide-and-seek export's report: ``cdp eval``'s hide-and-seek ``results.json`` /
    ``.md`` / ``.png`` (time to catch per method, ``experiment.results``), the paired
    comparison with the first method on the episodes that share participant and
    episode draw (one map per database; clustered by participant), the questionnaire."""
    from cdp_symbolic.artifacts import dumps
    from cdp_symbolic.evaluation.paired import paired
    from cdp_symbolic.scenarios.hide_seek import experiment as ex
    from cdp_symbolic.scenarios.hide_seek.episode import MAX_STEPS

    lines = read_jsonl(folder / "episodes.jsonl")
    for k, d in enumerate(lines, start=1):
        missing = {"method", "caught", "steps", "sightings", "participant", "episode"} - set(d)
        if missing:
            raise CdpInputError(
                f"episode {k}: expected a hide-and-seek record, missing {sorted(missing)}",
                path=folder / "episodes.jsonl",
            )
    order = {m: i for i, m in enumerate(ex.METHODS)}
    methods = sorted(dict.fromkeys(d["method"] for d in lines), key=lambda m: order.get(m, 99))
    participants = sorted({d["participant"] for d in lines})
    max_steps = int(card.get("max_steps", MAX_STEPS))
    config = {
        "domain": card.get("domain_name") or Path(str(card.get("domain"))).name,
        "methods": methods,
        "source": "live sessions (cdp serve)",
        "participants": len(participants),
        "episodes": len(lines),
        "seed": 0,
        "max_steps": max_steps,
        "paired_by": "participant and episode draw (the map is the database's)",
    }
    recs = [_Outcome(d["method"], bool(d["caught"]), int(d["steps"])) for d in lines]
    res = ex.results(recs, methods, config)  # type: ignore[arg-type]
    per = {
        m: [
            {
                "goal": d["participant"],
                "trial": d["episode"],
                "time_to_catch": d["steps"],
            }
            for d in lines
            if d["method"] == m
        ]
        for m in methods
    }
    res["paired"] = paired(per, methods, HIDESEEK_METRICS, 0)
    answers = read_jsonl(folder / "answers.jsonl")
    res["questionnaire"] = questionnaire_summary(answers, methods)
    md = _hideseek_md(res) + _questionnaire_md(res["questionnaire"])
    files: dict[str, str | bytes] = {"results.json": dumps(res), "results.md": md}
    if methods:
        files["results.png"] = ex.bar_chart(res)
    return files


def _hideseek_md(res: dict[str, Any]) -> str:
    from cdp_symbolic.scenarios.hide_seek import experiment as ex

    cfg = res["config"]
    lines = ex.catch_table(res, f"{cfg['domain']}: time to catch (live sessions)")
    lines += [
        "",
        f"Steps until capture, capped at {cfg['max_steps']} (uncaught episodes count "
        f"{cfg['max_steps']}); {cfg['participants']} participant(s) as the hider.",
    ]
    pr = res.get("paired") or {}
    if pr.get("methods"):
        lines += [
            "",
            f"Paired against {pr['baseline']} (same participant and episode draw): mean "
            "difference (method − baseline) [95 % percentile cluster bootstrap CI, "
            "participants resampled], Holm-adjusted p of the sign-flip test on the "
            f"participant means, verdict (α = {pr['alpha']}).",
            "",
            "| method | pairs | participants | time to catch |",
            "|---|---:|---:|---:|",
        ]
        for m, r in pr["methods"].items():
            cells = [
                f"{r[c]['mean']:+.2f} [{r[c]['ci'][0]:+.2f}, {r[c]['ci'][1]:+.2f}] "
                f"p_holm={r[c]['p_holm']:.3g} {r[c]['verdict']}"
                for c in HIDESEEK_METRICS
            ]
            k = r[HIDESEEK_METRICS[0]]["n_clusters"]
            lines.append(f"| {m} | {r['episodes']} | {k} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def questionnaire_summary(answers: list[dict[str, Any]], methods: list[str]) -> dict[str, Any]:
    from cdp_symbolic.stats import mean_sd

    out: dict[str, Any] = {}
    for m in methods:
        rows = [a["answers"] for a in answers if a["method"] == m]
        items = sorted({k for r in rows for k in r})
        out[m] = {
            k: {
                **{x: round(y, 6) for x, y in mean_sd([r[k] for r in rows if k in r]).items()},
                "n": sum(1 for r in rows if k in r),
            }
            for k in items
        }
    return out


def _noise_md(fit: dict[str, Any]) -> str:
    if fit.get("epsilon") is None:
        return "\nHuman noise ε: no human steps to fit.\n"
    lo, hi = fit["ci95"]
    return (
        f"\nHuman noise ε (maximum likelihood over {fit['steps']} real human steps, "
        f"{fit['off_policy_steps']} outside the goal's policy): {fit['epsilon']:.4f} "
        f"[95 % profile CI {lo:.4f}, {hi:.4f}]; pass it as `--epsilon`.\n"
    )


def _questionnaire_md(q: dict[str, Any]) -> str:
    items = sorted({k for m in q.values() for k in m})
    if not items:
        return ""
    lines = [
        "",
        "Questionnaire (mean ± sd, n):",
        "",
        "| method | " + " | ".join(items) + " |",
        "|---|" + "---:|" * len(items),
    ]
    for m, r in q.items():
        cells = [
            f"{r[k]['mean']:.2f} ± {r[k]['sd']:.2f} ({r[k]['n']})" if k in r else "" for k in items
        ]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def export_hideseek_files(
    scenario: Any, meta: dict[str, str], sessions: list[Stored]
) -> dict[str, str]:
    """A hide-and-seek database's export: every finished session rebuilt exactly
    (``HideSeekSession.resume``) and written as ``cdp eval``'s hide-and-seek record
    (``experiment.record_json``) plus ``participant`` and ``session``."""
    from cdp_symbolic.artifacts import dumps, jsonl
    from cdp_symbolic.scenarios.hide_seek.episode import MAX_STEPS
    from cdp_symbolic.scenarios.hide_seek.experiment import record_json
    from cdp_symbolic.session import HideSeekSession

    lines, summary, answers = [], [], []
    for s in sessions:
        r = s.row
        summary.append(
            {
                "session": r["id"],
                "participant": r["participant"],
                "participant_index": s.participant_index,
                "kind": r["kind"],
                "method": r["method"],
                "seed": r["seed"],
                "episode": r["episode"],
                "turns": len(s.turns),
                "finished": r["finished"] is not None,
            }
        )
        if s.answers:
            answers.append(
                {
                    "session": r["id"],
                    "participant": r["participant"],
                    "method": r["method"],
                    "goal": None,
                    "answers": s.answers,
                }
            )
        if r["finished"] is None or r["kind"] != "hideseek":
            continue
        game = HideSeekSession.resume(
            scenario,
            r["method"],
            None,
            r["seed"],
            r["goal"],
            [(t["agent"], t["step"]) for t in s.turns],
            trial=r["trial"],
        )
        lines.append(
            {
                **record_json(scenario, game.record()),
                "participant": r["participant"],
                "session": r["id"],
            }
        )
    card = {
        "source": "cdp serve sessions database",
        "kind": "hideseek",
        "domain": meta.get("domain"),
        "domain_name": scenario.world.grid.name,
        "max_steps": MAX_STEPS,
        "sessions": len(sessions),
        "episodes": len(lines),
        "files": ["episodes.jsonl", "answers.jsonl", "sessions.json"],
    }
    return {
        EXPORT_CARD: dumps(card),
        "episodes.jsonl": jsonl(lines),
        "answers.jsonl": jsonl(answers),
        "sessions.json": dumps(summary),
    }
