"""Reading datasets written by :mod:`cdp_symbolic.learning.dataset` (JSONL or Parquet).

Every problem with a file is a :class:`CdpInputError` with ``path:line``. Parquet
needs pyarrow, which is optional: without it, a clear error. A dataset is an input:
the card and each split are checked against the folder's marker (sha256) before
use, and the records read must be as many as the card counts.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.learning.sequences import SequenceSet

CARD = "dataset.json"
FORMAT_ID = "cdp-goal-dataset/1"
_POST_KEY = ', "posteriors": [['
_REBUILD = "rebuild it with `cdp dataset`"


def read_card(data_dir: Path | str) -> dict:
    """The dataset card ``DIR/dataset.json``, checked for the fields readers need."""
    from cdp_symbolic.artifacts import require_verified

    path = Path(data_dir) / CARD
    if not path.exists():
        raise CdpInputError("no dataset card here; run `cdp dataset` first", path=path)
    require_verified(data_dir, [CARD], _REBUILD)
    try:
        card = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise CdpInputError("no dataset card here; run `cdp dataset` first", path=path) from err
    except (OSError, json.JSONDecodeError) as err:
        raise CdpInputError(f"unreadable dataset card: {err}", path=path) from err
    if not isinstance(card, dict) or card.get("format") != FORMAT_ID:
        raise CdpInputError(f"not a {FORMAT_ID} dataset card", path=path)
    for key in ("domain_hash", "goals", "vocab", "files", "counts"):
        if key not in card:
            raise CdpInputError(f"dataset card lacks {key!r}", path=path)
    counts = card["counts"]
    if not (
        isinstance(card["files"], dict)
        and isinstance(counts, dict)
        and all(
            type(counts.get(k)) is int and counts[k] >= 0
            for k in ("train", "val", "train_prefixes", "val_prefixes")
        )
    ):
        raise CdpInputError("dataset card: files or counts of the wrong type", path=path)
    return card


def check_domain(found: str, expected: str, path: Path | str, what: str) -> None:
    """Refuse a dataset or model made for another domain (different input files)."""
    if found != expected:
        raise CdpInputError(
            f"{what} was made for another domain (domain hash {found[:12]}..., "
            f"this domain has {expected[:12]}...); rebuild it for this domain",
            path=path,
        )


def read_split(
    data_dir: Path | str,
    split: str,
    *,
    posteriors: bool = True,
    rows: np.ndarray | None = None,
    dtype: type = np.float32,
) -> SequenceSet:
    """The ``split`` ("train" or "val") as a SequenceSet; ``rows``: only these records."""
    card = read_card(data_dir)
    name = card["files"].get(split)
    if name is None:
        raise CdpInputError(f"the dataset has no {split!r} split", path=Path(data_dir) / CARD)
    path = Path(data_dir) / name
    if not path.exists():
        raise CdpInputError(f"missing {split} file", path=path)
    from cdp_symbolic.artifacts import require_verified

    require_verified(data_dir, [name], _REBUILD)
    goals, vocab = tuple(card["goals"]), tuple(card["vocab"])
    keep = None if rows is None else set(np.asarray(rows).tolist())
    reader = _parquet_records if path.suffix == ".parquet" else _jsonl_records
    goal_index = {g: i for i, g in enumerate(goals)}
    step_index = {s: i for i, s in enumerate(vocab)}
    tokens: list[list[int]] = []
    goal_ids: list[int] = []
    posts: list[np.ndarray] = []
    for line, goal, steps, post in reader(path, posteriors, keep):
        try:
            goal_ids.append(goal_index[goal])
            tokens.append([step_index[s] for s in steps])
        except KeyError as err:
            raise CdpInputError(
                f"{err.args[0]!r} is not in the card's goals or vocab", path=path, line=line
            ) from err
        if posteriors:
            p = np.asarray(post, dtype=dtype)
            if p.ndim == 1 and len(steps) and p.size == len(steps) * len(goals):
                p = p.reshape(len(steps), len(goals))
            if p.shape != (len(steps), len(goals)):
                raise CdpInputError(
                    f"posteriors have shape {p.shape}, expected ({len(steps)}, {len(goals)})",
                    path=path,
                    line=line,
                )
            posts.append(p)
    lens = np.fromiter((len(t) for t in tokens), np.int64, len(tokens))
    _check_counts(card, split, path, len(tokens), int(lens.sum()), keep)
    offsets = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
    flat = np.fromiter((s for t in tokens for s in t), np.int32, int(offsets[-1]))
    post_arr = (
        (np.concatenate(posts) if posts else np.empty((0, len(goals)), dtype))
        if posteriors
        else None
    )
    return SequenceSet(goals, vocab, flat, offsets, np.array(goal_ids, dtype=np.int32), post_arr)


def _check_counts(
    card: dict, split: str, path: Path, n: int, prefixes: int, keep: set[int] | None
) -> None:
    """The records read are the ones the card counts (all of them, or every row asked)."""
    want, want_prefixes = card["counts"][split], card["counts"][f"{split}_prefixes"]
    if keep is not None:
        want = len({k for k in keep if 0 <= k < want})
    if n != want or (keep is None and prefixes != want_prefixes):
        raise CdpInputError(
            f"holds {n} records ({prefixes} prefixes) where the dataset card counts "
            f"{want} ({want_prefixes} prefixes): cut short or edited; {_REBUILD}",
            path=path,
        )


def _jsonl_records(
    path: Path, posteriors: bool, keep: set[int] | None
) -> Iterator[tuple[int, str, list, object]]:
    """(line, goal, steps, flat posteriors) per record, the numbers parsed in blocks."""
    block: list[tuple[int, str, list, str]] = []
    with open(path, encoding="utf-8") as fh:
        for k, text in enumerate(fh):
            if keep is not None and k not in keep:
                continue
            block.append(_split_record(text, k + 1, path, posteriors))
            if len(block) == 4096:
                yield from _parse_block(block, path, posteriors)
                block = []
    yield from _parse_block(block, path, posteriors)


def _split_record(text: str, line: int, path: Path, posteriors: bool) -> tuple:
    try:
        cut = text.find(_POST_KEY)
        if cut > 0:  # our own layout: the head as JSON, the numbers later, in bulk
            head = json.loads(text[:cut] + "}")
            end = text.rfind("]]")
            body = text[cut + len(_POST_KEY) : end] if posteriors and end > cut else None
        else:
            head = json.loads(text)
            body = head.get("posteriors") if posteriors else None
        goal, steps = head["goal"], head["steps"]
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError) as err:
        raise CdpInputError(f"bad record: {err}", path=path, line=line) from err
    if not isinstance(steps, list) or (posteriors and body is None):
        raise CdpInputError("bad record: expected goal, steps and posteriors", path=path, line=line)
    return line, goal, steps, body


def _parse_block(
    block: list[tuple], path: Path, posteriors: bool
) -> Iterator[tuple[int, str, list, object]]:
    if not posteriors or not block:
        yield from block
        return
    texts = [b for *_, b in block if isinstance(b, str)]
    flat = _parse_numbers(",".join(t.replace("], [", ",") for t in texts)) if texts else None
    pos = 0
    for line, goal, steps, body in block:
        if isinstance(body, str):
            n = body.count(",") + 1 if body else 0
            if flat is None or pos + n > len(flat):
                raise CdpInputError("bad record: malformed posteriors", path=path, line=line)
            yield line, goal, steps, flat[pos : pos + n]
            pos += n
        else:
            yield line, goal, steps, body


def _parse_numbers(text: str) -> np.ndarray:
    """Comma-separated decimals -> floats; the many "0" tokens are found with numpy and
    only the others go through ``float``."""
    raw = text.encode("ascii", errors="replace")
    arr = np.frombuffer(raw, dtype=np.uint8)
    commas = np.flatnonzero(arr == ord(","))
    starts = np.concatenate([[0], commas + 1])
    ends = np.concatenate([commas, [len(arr)]])
    zero = (ends - starts == 1) & (arr[np.minimum(starts, len(arr) - 1)] == ord("0"))
    out = np.zeros(len(starts))
    idx = np.flatnonzero(~zero)
    try:
        out[idx] = [
            float(raw[s:e]) for s, e in zip(starts[idx].tolist(), ends[idx].tolist(), strict=True)
        ]
    except ValueError as err:
        raise CdpInputError(f"bad number in posteriors: {err}") from err
    return out


def _parquet_records(
    path: Path, posteriors: bool, keep: set[int] | None
) -> Iterator[tuple[int, str, list, object]]:
    pq = require_pyarrow()
    import pyarrow as pa

    k = 0
    try:
        for batch in pq.ParquetFile(path).iter_batches(batch_size=4096):
            cols = batch.to_pydict()
            for i, goal in enumerate(cols["goal"]):
                if keep is None or k in keep:
                    post = cols["posteriors"][i] if posteriors else None
                    yield k + 1, goal, cols["steps"][i], post
                k += 1
    except (pa.ArrowException, OSError, KeyError) as err:
        raise CdpInputError(f"unreadable Parquet file: {err}", path=path) from err


def require_pyarrow():
    """pyarrow.parquet, or a clear input error when pyarrow is not installed."""
    try:
        import pyarrow.parquet as pq
    except ImportError as err:
        raise CdpInputError(
            "--format parquet needs pyarrow (pip install pyarrow); use --format jsonl",
            param="format",
        ) from err
    return pq


class ParquetWriter:
    """Streams records to a Parquet file: goal, steps, posteriors (float64, full precision)."""

    def __init__(self, path: Path, vocab: tuple[str, ...]) -> None:
        import pyarrow as pa

        pq = require_pyarrow()
        self.pa, self.vocab = pa, vocab
        self.schema = pa.schema(
            [
                ("goal", pa.string()),
                ("steps", pa.list_(pa.string())),
                ("posteriors", pa.list_(pa.list_(pa.float64()))),
            ]
        )
        self.writer = pq.ParquetWriter(path, self.schema)

    def write(self, goal: str, seqs: np.ndarray, lens: np.ndarray, post: np.ndarray) -> None:
        steps = [
            [self.vocab[b] for b in row[:n]]
            for row, n in zip(seqs.tolist(), lens.tolist(), strict=True)
        ]
        rows = [p[:n].tolist() for p, n in zip(post, lens.tolist(), strict=True)]
        table = self.pa.table(
            {"goal": [goal] * len(steps), "steps": steps, "posteriors": rows}, schema=self.schema
        )
        self.writer.write_table(table)

    def close(self) -> None:
        self.writer.close()


def concat_parquet(paths: list[Path], dest: Path) -> None:
    pq = require_pyarrow()
    writer = None
    try:
        for p in paths:
            f = pq.ParquetFile(p)
            if writer is None:
                writer = pq.ParquetWriter(dest, f.schema_arrow)
            for i in range(f.num_row_groups):
                writer.write_table(f.read_row_group(i))
    finally:
        if writer is not None:
            writer.close()


def subsample_rows(
    card: dict, split: str, limit: int | None, seed: int, option: str
) -> np.ndarray | None:
    """Sorted row indices of at most ``limit`` sequences of ``split``, drawn by ``seed``
    (None: every row). ``option`` names the CLI flag in the error for ``limit < 1``."""
    if limit is None:
        return None
    if limit < 1:
        raise CdpInputError(f"expected {option} >= 1, found {limit}", path=option)
    n = int(card["counts"][split])
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n, size=min(n, limit), replace=False))
