"""``cdp sweep``: run a study's cells, resume from a per-cell cache, build one table.

    study file -> load domains -> cells (canonical order) -> estimate and limit
        -> cached cells | cells to run on a backend -> rows in cell order -> files

A cell's rows depend only on the cell, the study's seed, trials and goals, the
toolkit and the domain's input files: its episode seeds come from the runner's
``SeedSequence([seed, goal, trial])``, never from the backend. So ``runs.csv`` has the
same bytes on joblib or Ray and at any worker count. A finished cell is stored at once
in ``.<out-name>.sweep-cache/<key>.json`` next to the out folder, keyed by a hash of
all of that; a rerun after an interruption (Ctrl-C, a kill) reads it back instead.
An entry carries the sha256 of its rows; one that does not match, or whose rows are
not the table's columns with scalar values, is reported in one line and recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from cdp_symbolic.errors import CdpError, CdpInputError
from cdp_symbolic.evaluation.sweep_cell import CellJob, columns, describe, run_cell
from cdp_symbolic.evaluation.sweep_study import Cell, Study

__all__ = [
    "MAX_EPISODES",
    "CellJob",
    "SweepPlan",
    "columns",
    "describe",
    "plan_sweep",
    "run_cell",
    "run_sweep",
]

MAX_EPISODES = 250_000  # past this a study is refused unless --max-episodes says otherwise
CACHE_MARKER = ".cdp-sweep-cache"
_KEY_LEN = 64


@dataclass(frozen=True, slots=True)
class SweepPlan:
    """A study bound to its loaded domains, its cells, their keys and the cache."""

    study: Study
    domains: dict[str, Any]  # name -> compiler.pipeline.Domain
    goals: dict[str, tuple[int, ...]]
    jobs: list[CellJob]
    keys: list[str]
    cache_dir: Path
    cached: frozenset[str] = frozenset()
    notes: tuple[str, ...] = ()  # damaged cache entries, recomputed

    def episodes(self, job: CellJob) -> int:
        return len(job.goals) * job.trials

    @property
    def total_episodes(self) -> int:
        return sum(self.episodes(j) for j in self.jobs)

    @property
    def todo(self) -> list[CellJob]:
        return [j for j, k in zip(self.jobs, self.keys, strict=True) if k not in self.cached]


# sources that cannot change a row: the command line, output writing, tables and plots
_PRESENTATION = (
    "cli.py",
    "artifacts.py",
    "commands/",
    "evaluation/report.py",
    "evaluation/sweep_output.py",
)


def toolkit_version() -> str:
    """``__version__`` plus a digest of the package's source (all but presentation), so
    that a code change never serves rows computed by older code from the cache."""
    import cdp_symbolic

    root = Path(cdp_symbolic.__file__).parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        rel = f.relative_to(root).as_posix()
        if not rel.startswith(_PRESENTATION):
            h.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return f"{cdp_symbolic.__version__}+{h.hexdigest()[:16]}"


def cache_dir_for(out: Path) -> Path:
    out = Path(out).absolute()
    return out.parent / f".{out.name}.sweep-cache"


def output_policy_for(plan: SweepPlan) -> Any:
    """The caller's output policy, with the study's inputs protected as well: the study
    file, every domain folder and every specs folder."""
    from cdp_symbolic.artifacts import current_policy

    policy = current_policy()
    inputs = [
        plan.study.path,
        *(p for d in plan.domains.values() for p in (d.domain_dir, d.specs_path)),
    ]
    return replace(policy, protected=(*policy.protected, *inputs))


def plan_sweep(study: Study, out: Path, max_episodes: int = MAX_EPISODES) -> SweepPlan:
    """Load the study's domains, list its cells and find the ones already cached."""
    from cdp_symbolic.artifacts import check_output, input_hash
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import suggest

    domains: dict[str, Any] = {}
    goals: dict[str, tuple[int, ...]] = {}
    for ref in study.domains:
        try:
            dom = load(ref.path, ref.specs)
        except CdpInputError as err:  # keep its location, say which study entry led there
            raise replace(err, trail=(f"study domain at {ref.where}", *err.trail)) from err
        if dom.name in domains:
            raise CdpInputError(f"two domains are named {dom.name!r}", path=ref.where)
        names = dom.bank.names
        if ref.goals is None:
            goals[dom.name] = tuple(range(len(names)))
        else:
            for name, where in ref.goals:
                if name not in names:
                    raise CdpInputError(
                        f"domain {dom.name} has no goal {name!r}",
                        path=where,
                        hint=suggest(name, list(names)),
                    )
            goals[dom.name] = tuple(dom.bank.index(n) for n, _ in ref.goals)
        domains[dom.name] = dom
    cells = study.cells(list(domains))
    jobs = [CellJob(i, c, goals[c.domain], study.trials, study.seed) for i, c in enumerate(cells)]
    total = sum(len(j.goals) * j.trials for j in jobs)
    if total > max_episodes:
        raise CdpInputError(
            f"the study has {len(jobs)} cells and {total} episodes, more than "
            f"the limit of {max_episodes}",
            path=study.path,
            hint="shrink the grid, or raise --max-episodes",
        )
    version = toolkit_version()
    hashes = {n: input_hash(d.input_files(), {}) for n, d in domains.items()}
    keys = []
    for j in jobs:
        ident = {
            "cell": j.cell.factors(),
            "goals": [domains[j.cell.domain].bank.names[g] for g in j.goals],
            "trials": j.trials,
            "seed": j.seed,
            "toolkit": version,
            "domain_input": hashes[j.cell.domain],
        }
        keys.append(hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest())
    cache = cache_dir_for(out)
    found = {k: _read_cached(cache, k) for k in keys}
    plan = SweepPlan(
        study,
        domains,
        goals,
        jobs,
        keys,
        cache,
        frozenset(k for k, (rows, _) in found.items() if rows is not None),
        tuple(f"warning: {note}; the cell runs again" for _, note in found.values() if note),
    )
    check_output(out, output_policy_for(plan))  # before any cell runs or the cache is made
    return plan


def _is_cache_file(p: Path) -> bool:
    return (
        p.suffix == ".json"
        and len(p.stem) == _KEY_LEN
        and all(c in "0123456789abcdef" for c in p.stem)
    )


def _open_cache(cache: Path) -> None:
    """Create the cache folder, or check that an existing one is ours."""
    if cache.exists():
        if not (cache / CACHE_MARKER).is_file():
            raise CdpInputError(
                f"{cache} exists but was not made by cdp sweep; refusing to write into it",
                param="out",
            )
        for p in cache.glob(".tmp-*"):  # left by a killed run
            p.unlink(missing_ok=True)
        return
    try:
        cache.mkdir(parents=True)
        (cache / CACHE_MARKER).write_text(
            "cdp sweep: finished cells of an unfinished or resumable sweep; safe to delete\n",
            encoding="utf-8",
        )
    except OSError as err:
        raise CdpInputError(
            f"cannot create the sweep cache: {err.strerror or err}", path=cache
        ) from err


def _rows_digest(rows: Any) -> str:
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()


def _read_cached(cache: Path, key: str) -> tuple[list[dict[str, Any]] | None, str | None]:
    """The cell's cached rows, or None and why they cannot be used (None: absent)."""
    p = cache / f"{key}.json"
    if not (cache / CACHE_MARKER).is_file() or not p.is_file():
        return None, None
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        return None, f"{p}: unreadable sweep-cache entry ({err})"
    if not isinstance(data, dict) or data.get("key") != key:
        return None, f"{p}: not the sweep-cache entry of its cell"
    rows = data.get("rows")
    if data.get("sha256") != _rows_digest(rows):
        return None, f"{p}: its rows differ from what cdp sweep wrote (sha256 mismatch)"
    problem = _bad_rows(rows)
    if problem is not None:
        return None, f"{p}: {problem}"
    return rows, None


def _bad_rows(rows: Any) -> str | None:
    """What is wrong with cached rows (None: a list of rows with the table's columns,
    scalar values, numbers or None in the metric columns)."""
    from cdp_symbolic.evaluation.metrics import METRICS

    cols = columns()
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        return "rows of the wrong type (expected a list of objects)"
    for r in rows:
        if set(cols) - set(r):
            return "rows written for other columns (older code)"
        for c in cols:
            v = r[c]
            if not (v is None or isinstance(v, str | int | float)):
                return f"column {c!r} holds a {type(v).__name__}, expected a scalar"
            if c in METRICS and (isinstance(v, bool | str)):
                return f"column {c!r} holds a {type(v).__name__}, expected a number"
    return None


def _write_cached(cache: Path, key: str, cell: Cell, rows: list[dict[str, Any]]) -> None:
    """Store a finished cell (a temporary, then a rename); a full disk or a file size
    limit is one input error naming the entry, and leaves no temporary."""
    tmp = cache / f".tmp-{os.getpid()}-{key}"
    entry = {"key": key, "cell": cell.factors(), "rows": rows, "sha256": _rows_digest(rows)}
    try:
        with open(tmp, "w", encoding="utf-8") as fh:  # honours the umask, unlike mkstemp
            json.dump(entry, fh)
        os.replace(tmp, cache / f"{key}.json")
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise CdpInputError(
            f"cannot store the finished cell {describe(cell)} in the sweep cache: "
            f"{err.strerror or err}",
            path=cache / f"{key}.json",
        ) from err
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass(frozen=True, slots=True)
class SweepResult:
    rows: list[dict[str, Any]]
    computed: int  # cells run now
    reused: int  # cells read from the cache
    files: dict[str, str | bytes]
    notes: tuple[str, ...] = ()


def run_sweep(
    plan: SweepPlan,
    backend: str = "joblib",
    workers: int = 1,
    address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run every cell not in the cache, store each as it arrives, build the outputs."""
    from cdp_symbolic.evaluation.sweep_backends import run_cells
    from cdp_symbolic.evaluation.sweep_output import build_files

    _open_cache(plan.cache_dir)
    todo = plan.todo
    payloads = {
        n: (d.task, d.bank)
        for n, d in plan.domains.items()
        if any(j.cell.domain == n for j in todo)
    }
    done = 0
    for job, rows in run_cells(backend, todo, payloads, workers, address):
        _write_cached(plan.cache_dir, plan.keys[job.index], job.cell, rows)
        done += 1
        if progress is not None:
            progress(done, len(todo))
    rows_out: list[dict[str, Any]] = []
    for job, key in zip(plan.jobs, plan.keys, strict=True):
        rows, _ = _read_cached(plan.cache_dir, key)
        if rows is None:
            raise CdpError(
                f"cell {job.index + 1} {describe(job.cell)} vanished from the cache "
                f"{plan.cache_dir} during the sweep"
            )
        rows_out.extend(rows)
    keep = {f"{k}.json" for k in plan.keys}
    for p in plan.cache_dir.iterdir():  # entries of older studies or older code
        if _is_cache_file(p) and p.name not in keep:
            p.unlink(missing_ok=True)
    files, notes = build_files(plan, rows_out)
    return SweepResult(rows_out, len(todo), len(plan.jobs) - len(todo), files, notes)
