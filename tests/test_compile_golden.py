"""The kitchen's artifacts are pinned: speed work must not change them.

``tests/data/golden/kitchen_manifest.json`` is the manifest (without its timings) and
``tests/data/golden/kitchen_table.json`` a summary of ``cdp_table.json``. What is exact
is compared exactly (strings, counts, booleans, which done-sets the table holds: a
sha256 of their names); every float within a stated tolerance, never by hash:

- the manifest's floats within ``MANIFEST_TOL`` = 1e-6 absolute (some of them are
  rounded to 6 decimals, which a last-bit change can flip);
- the table's M values (at most C(30,2) = 435; one ulp there is 6e-14) and theta within
  ``TABLE_TOL`` = 1e-9; the sum of all M within ``TABLE_TOL`` per state.

A real change (a new rule for pi, a new check in the manifest) moves some of them; a
change meant to do so regenerates both files with the one-line command

    python tests/test_compile_golden.py --regen

and its commit says why. The same bytes on every CPU are checked elsewhere
(``tests/test_determinism.py``, ``tools/check_determinism.py``): this test pins values.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

if __name__ == "__main__":  # --regen from a checkout: this checkout's package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cdp_symbolic.compiler.compile import Options, compile_domain

GOLDEN = Path(__file__).parent / "data" / "golden"
MANIFEST = GOLDEN / "kitchen_manifest.json"
TABLE = GOLDEN / "kitchen_table.json"
MANIFEST_TOL = 1e-6
TABLE_TOL = 1e-9
SAMPLES = 1000  # M values pinned one by one, evenly spaced over the sorted states


def table_summary(text: str) -> dict[str, Any]:
    """What the golden file keeps of ``cdp_table.json``: exact parts and sampled floats."""
    table = json.loads(text)
    states = table["states"]
    names = json.dumps([s[0] for s in states], ensure_ascii=False).encode()
    vals = [float(s[1]) for s in states]
    step = max(1, len(vals) // SAMPLES)
    return {
        "divergence": table["divergence"],
        "exact": table["exact"],
        "states": len(states),
        "states_sha256": hashlib.sha256(names).hexdigest(),
        "theta": table["theta"],
        "M_sum": math.fsum(vals),
        "M_sample": [[i, vals[i]] for i in range(0, len(vals), step)],
    }


def assert_close(got: Any, want: Any, tol: float, where: str = "") -> None:
    """Equal structure and exact non-floats; floats within ``tol`` (absolute)."""
    if isinstance(want, float) or isinstance(got, float):
        assert isinstance(got, int | float) and isinstance(want, int | float), where
        assert abs(got - want) <= tol, f"{where}: {got!r} vs golden {want!r} (tol {tol})"
    elif isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), f"{where}: keys differ"
        for k in want:
            assert_close(got[k], want[k], tol, f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}: lengths differ"
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_close(g, w, tol, f"{where}[{i}]")
    else:
        assert got == want, f"{where}: {got!r} vs golden {want!r}"


def _compile(root: Path, out: Path) -> tuple[dict[str, Any], str]:
    rep = compile_domain(Path("domains/kitchen"), out, opts=Options())
    assert rep.written
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    return manifest, (out / "cdp_table.json").read_text(encoding="utf-8")


def test_kitchen_artifacts_equal_the_golden_ones(root, tmp_path, monkeypatch) -> None:
    # the input hash no longer depends on how the path is spelled (relative here)
    monkeypatch.chdir(root)
    got, table = _compile(root, tmp_path / "k")
    again = compile_domain(root / "domains" / "kitchen", tmp_path / "k", opts=Options())
    assert not again.written  # the same inputs spelled as an absolute path: unchanged
    timings = got.pop("timings")
    assert set(timings) >= {"executable", "cdp table (wait)"}
    assert_close(got, json.loads(MANIFEST.read_text(encoding="utf-8")), MANIFEST_TOL, "manifest")
    want = json.loads(TABLE.read_text(encoding="utf-8"))
    summary = table_summary(table)
    sum_tol = TABLE_TOL * max(1, want["states"])
    assert_close(summary.pop("M_sum"), want.pop("M_sum"), sum_tol, "table.M_sum")
    assert_close(summary, want, TABLE_TOL, "table")


def test_the_tolerant_comparison_catches_what_it_must() -> None:
    golden = {"n": 3, "x": 299.2970658508904, "names": ["a", "b"], "ok": True}
    assert_close({**golden, "x": 299.29706585089036}, golden, TABLE_TOL)  # last bit only
    for bad in (
        {**golden, "x": 299.2970668508904},  # 1e-6 off
        {**golden, "n": 4},
        {**golden, "names": ["a", "c"]},
        {**golden, "ok": False},
        {k: v for k, v in golden.items() if k != "ok"},
    ):
        try:
            assert_close(bad, golden, TABLE_TOL)
        except AssertionError:
            continue
        raise AssertionError(f"not caught: {bad}")


def _summary_text(summary: dict[str, Any]) -> str:
    """The summary as JSON with one sampled (index, M) pair a line."""
    head = {k: v for k, v in summary.items() if k != "M_sample"}
    pairs = ",\n    ".join(json.dumps(p) for p in summary["M_sample"])
    return json.dumps(head, indent=2)[:-2] + f',\n  "M_sample": [\n    {pairs}\n  ]\n}}\n'


def regen() -> None:
    """Rewrite both golden files from a fresh kitchen compile of this checkout."""
    import os

    root = Path(__file__).resolve().parents[1]
    os.chdir(root)
    with tempfile.TemporaryDirectory() as tmp:
        manifest, table = _compile(root, Path(tmp) / "k")
    manifest.pop("timings")
    MANIFEST.write_text(json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")
    TABLE.write_text(_summary_text(table_summary(table)))
    print(f"wrote {MANIFEST.relative_to(root)} and {TABLE.relative_to(root)}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--regen"]:
        raise SystemExit("usage: python tests/test_compile_golden.py --regen")
    regen()
