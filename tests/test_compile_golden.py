"""The kitchen's artifacts are pinned: speed work must not change a byte of them.

``tests/data/golden/kitchen_manifest.json`` is the manifest (without its timings)
that the toolkit wrote before the compile was parallelised and the grounding moved
to the outlines (commit 6671928), but for ``input_hash``, which has since stopped
depending on how the domain's path is spelled and covers a corrected comment in
``domain.pddl``; ``TABLE_SHA256`` is that run's ``cdp_table.json``.
A change that is meant to alter them updates both, and says why.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from cdp_symbolic.compiler.compile import Options, compile_domain

GOLDEN = Path(__file__).parent / "data" / "golden" / "kitchen_manifest.json"
TABLE_SHA256 = "a400d363b7ab65e692d531869817dc9d433d9bdb6ae6beebd3d2927ededd9e31"


def test_kitchen_artifacts_equal_the_golden_ones(root, tmp_path, monkeypatch) -> None:
    # the input hash no longer depends on how the path is spelled (relative here)
    monkeypatch.chdir(root)
    rep = compile_domain(Path("domains/kitchen"), tmp_path / "k", opts=Options())
    assert rep.written
    again = compile_domain(root / "domains" / "kitchen", tmp_path / "k", opts=Options())
    assert not again.written  # the same inputs spelled as an absolute path: unchanged
    got = json.loads((tmp_path / "k" / "manifest.json").read_text(encoding="utf-8"))
    timings = got.pop("timings")
    assert set(timings) >= {"executable", "cdp table (wait)"}
    assert got == json.loads(GOLDEN.read_text(encoding="utf-8"))
    table = (tmp_path / "k" / "cdp_table.json").read_bytes()
    assert hashlib.sha256(table).hexdigest() == TABLE_SHA256
