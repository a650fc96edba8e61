"""Loading from a fresh compile: no unified-planning, the same domain; anything else is
not trusted (one notice, then the full parse).

One real compile of the kitchen (into a copy of the repository's layout under a
temporary folder) serves every test; each variant copies it and changes one thing.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.compiler import loaded
from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.pddl.progress import PROGRESS_LOGGER

REPO = Path(__file__).resolve().parent.parent
FIELDS = (
    "name atoms actions init goal_pos goal_neg objects agents static_mask signatures"
    " type_parents".split()
)


@pytest.fixture(scope="module")
def compiled(tmp_path_factory) -> Path:
    """``R/domains/kitchen``, ``R/htn_specs/kitchen`` and ``cdp-compile``'s
    ``R/build/kitchen`` (Fast Downward off, few samples: the checks still run)."""
    from cdp_symbolic.compiler.compile import Options, compile_domain

    root = tmp_path_factory.mktemp("repo")
    shutil.copytree(REPO / "domains" / "kitchen", root / "domains" / "kitchen")
    shutil.copytree(REPO / "htn_specs" / "kitchen", root / "htn_specs" / "kitchen")
    rep = compile_domain(
        root / "domains" / "kitchen", opts=Options(fd=False, samples=20, cdp_limit=1)
    )
    assert rep.written and rep.out == root / "build" / "kitchen"
    return root


def _copy(compiled: Path, tmp_path: Path) -> Path:
    root = tmp_path / "r"
    shutil.copytree(compiled, root, symlinks=True)
    return root


def _notices(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == PROGRESS_LOGGER]


def _load_logged(caplog, domain: Path, **kw):
    caplog.clear()
    with caplog.at_level(logging.INFO, logger=PROGRESS_LOGGER):
        dom = load(domain, **kw)
    return dom, [n for n in _notices(caplog) if "parsing with unified-planning" in n]


def _run_python(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, env=env
    )


# -- the fast path ---------------------------------------------------------------------


def test_format_is_the_compiles() -> None:
    from cdp_symbolic.compiler.compile import FORMAT

    assert loaded.FORMAT == FORMAT


def test_the_recorded_hash_is_the_compiles(compiled: Path) -> None:
    from cdp_symbolic.compiler.compile import Options, _input_hash

    manifest = json.loads((compiled / "build" / "kitchen" / "manifest.json").read_text())
    domain = compiled / "domains" / "kitchen"
    assert manifest["input_hash"] == _input_hash(domain, None, Options(**manifest["options"]))
    specs = sorted((compiled / "htn_specs" / "kitchen").glob("*.yaml"))
    files = loaded.input_files(domain / "domain.pddl", domain / "problem.pddl", specs)
    assert loaded.verify_input_hash(manifest, files) is None
    assert loaded.check_build(domain, files, None).fresh


def test_a_fresh_compile_loads_without_unified_planning(compiled: Path, caplog) -> None:
    dom, notes = _load_logged(caplog, compiled / "domains" / "kitchen")
    assert notes == [] and dom.model._problem is None
    assert "compiled?" in dom.timer.timings and "parse (unified-planning)" not in dom.timer.timings


BELIEF_IN_A_FRESH_PROCESS = """
import sys
from cdp_symbolic.compiler.pipeline import load
dom = load('domains/kitchen', build=BUILD)
from cdp_symbolic.cli import _run
history = 'human:(gather oats), robot:(gather yogurt)'
argv = ['belief', 'domains/kitchen', '--json', '--history', history]
rc = _run(argv + (['--build', BUILD] if BUILD else []), None)
up = sorted(m for m in sys.modules if m.split('.')[0] == 'unified_planning')
print(rc, len(dom.bank), up[:1], file=sys.stderr)
"""


@pytest.mark.parametrize("build", [None, "nowhere"])
def test_no_unified_planning_module_is_imported(compiled: Path, build: str | None) -> None:
    """In a fresh process: ``load`` (a session's start) and ``cdp belief`` (the CLI);
    the same code without a compile does import it (this test can fail)."""
    out = _run_python(f"BUILD = {build!r}" + BELIEF_IN_A_FRESH_PROCESS, compiled)
    assert out.returncode == 0, out.stderr
    expect = "0 30 []" if build is None else "0 30 ['unified_planning']"
    assert out.stderr.strip().splitlines()[-1] == expect
    assert json.loads(out.stdout)["history"][1] == "robot:(gather yogurt)"


def _assert_same_domain(fast, full, same_files: bool = True) -> None:
    for f in FIELDS:
        assert getattr(fast.task, f) == getattr(full.task, f), f
    assert fast.goals.goals == full.goals.goals
    if same_files:
        assert fast.goals == full.goals and fast.specs_path == full.specs_path
        assert fast.input_files() == full.input_files()
    a, b = fast.bank, full.bank
    assert a.names == b.names and a.vocab.steps == b.vocab.steps
    rng = np.random.default_rng(7)
    for ga, gb in zip(a.goals, b.goals, strict=True):
        assert ga.num_policies == gb.num_policies and ga.mean_length == gb.mean_length
        done = 0
        while True:  # pi_g along a random linearization: every step's distribution
            da, db = ga.distribution(done), gb.distribution(done)
            assert da == db
            if not da:
                break
            bit = int(rng.choice(sorted(da)))
            assert ga.pi_exact(bit, done) == gb.pi_exact(bit, done)
            done |= 1 << bit


def test_the_fast_load_equals_the_full_load(compiled: Path, tmp_path: Path, caplog) -> None:
    domain = compiled / "domains" / "kitchen"
    fast, none = _load_logged(caplog, domain)
    full, notes = _load_logged(caplog, domain, build=tmp_path / "nowhere")
    assert none == [] and fast.model._problem is None
    assert (
        len(notes) == 1
        and "has no manifest.json (not compiled; cdp-compile makes loads fast)" in notes[0]
    )
    assert full.model._problem is not None  # unified-planning read the files
    _assert_same_domain(fast, full)
    # and both equal the repository's own kitchen, as every test loads it
    repo = load(REPO / "domains" / "kitchen", build=tmp_path / "nowhere")
    _assert_same_domain(fast, repo, same_files=False)


def test_the_cli_prints_the_same_either_way(compiled: Path, tmp_path: Path, capsys) -> None:
    from cdp_symbolic.cli import _run

    argv = ["belief", str(compiled / "domains" / "kitchen"), "--history", "human:(gather oats)"]
    outs = []
    for extra in ([], ["--build", str(tmp_path / "nowhere")]):
        for fmt in ([], ["--json"]):
            assert _run([*argv, *extra, *fmt], None) == 0
            outs.append(capsys.readouterr().out)
    assert outs[0] == outs[2] and outs[1] == outs[3] and outs[0] != outs[1]


def test_a_build_elsewhere_is_used_when_named(compiled: Path, tmp_path: Path, caplog) -> None:
    root = _copy(compiled, tmp_path)
    elsewhere = tmp_path / "artifacts" / "k"
    elsewhere.parent.mkdir()
    (root / "build" / "kitchen").rename(elsewhere)
    dom, notes = _load_logged(caplog, root / "domains" / "kitchen", build=elsewhere)
    assert notes == [] and dom.model._problem is None
    dom, notes = _load_logged(caplog, root / "domains" / "kitchen")
    assert dom.model._problem is not None and len(notes) == 1 and "not compiled" in notes[0]


def test_parse_up_false_never_checks_or_notices(tmp_path: Path, caplog) -> None:
    dom, notes = _load_logged(
        caplog, REPO / "domains" / "furniture", parse_up=False, build=tmp_path
    )
    assert notes == [] and dom.model._problem is None and "compiled?" not in dom.timer.timings


# -- never trusted -----------------------------------------------------------------------


def _edit_json(key: str, value) -> Callable[[Path], None]:
    def edit(root: Path) -> None:
        path = root / "build" / "kitchen" / "manifest.json"
        data = json.loads(path.read_text())
        data[key] = value(data.get(key)) if callable(value) else value
        path.write_text(json.dumps(data))

    return edit


def _append(rel: str, text: str) -> Callable[[Path], None]:
    def edit(root: Path) -> None:
        with open(root / rel, "a", encoding="utf-8") as f:
            f.write(text)

    return edit


def _write(rel: str, data: bytes) -> Callable[[Path], None]:
    return lambda root: (root / rel).write_bytes(data)


def _cut_manifest(root: Path) -> None:
    path = root / "build" / "kitchen" / "manifest.json"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _fifo(rel: str) -> Callable[[Path], None]:
    def edit(root: Path) -> None:
        (root / rel).unlink()
        os.mkfifo(root / rel)

    return edit


def _rm(rel: str) -> Callable[[Path], None]:
    def edit(root: Path) -> None:
        p = root / rel
        shutil.rmtree(p) if p.is_dir() else p.unlink()

    return edit


MANIFEST = "build/kitchen/manifest.json"
UNTRUSTED: dict[str, tuple[Callable[[Path], None], str]] = {
    "no build": (
        _rm("build/kitchen"),
        "has no manifest.json (not compiled; cdp-compile makes loads fast)",
    ),
    "no manifest": (
        _rm(MANIFEST),
        "has no manifest.json (not compiled; cdp-compile makes loads fast)",
    ),
    "an edited spec": (_append("htn_specs/kitchen/oatmeal.yaml", "\n# edited\n"), "is stale"),
    "an edited domain": (_append("domains/kitchen/domain.pddl", "\n; edited\n"), "is stale"),
    "an edited problem": (_append("domains/kitchen/problem.pddl", " "), "is stale"),
    "a removed spec file": (_rm("htn_specs/kitchen/stew.yaml"), "is stale"),
    "an edited input hash": (_edit_json("input_hash", "0" * 64), "is stale"),
    "edited options": (_edit_json("options", lambda o: {**o, "samples": 999}), "is stale"),
    "options of the wrong type": (_edit_json("options", "x"), "without its options"),
    "a hash of the wrong type": (_edit_json("input_hash", 7), "without its options"),
    "another toolkit version": (_edit_json("toolkit_version", "0.0.0"), "toolkit '0.0.0'"),
    "another format": (_edit_json("format", 99), "manifest format 99"),
    "a hide-and-seek manifest": (_edit_json("kind", "hide-and-seek"), "holds a hide-and-seek"),
    "a manifest cut short": (_cut_manifest, "not valid JSON"),
    "an empty manifest": (_write(MANIFEST, b""), "not valid JSON"),
    "a manifest not in UTF-8": (_write(MANIFEST, b"\xff{}"), "not valid JSON"),
    "a manifest that is a list": (_write(MANIFEST, b"[]"), "not an object"),
    "a manifest that is a FIFO": (_fifo(MANIFEST), "not a regular file"),
    "no output marker": (_rm("build/kitchen/.cdp-output.json"), "not a compile's"),
    "a marker that is a FIFO": (_fifo("build/kitchen/.cdp-output.json"), "not a compile's"),
    "a marker of another tool": (
        _write("build/kitchen/.cdp-output.json", b'{"tool": "x", "files": ["manifest.json"]}'),
        "not a compile's",
    ),
    "a marker without the manifest": (
        _write("build/kitchen/.cdp-output.json", b'{"tool": "cdp_symbolic", "files": []}'),
        "not a compile's",
    ),
}


def _status(root: Path, specs: Path | None = None) -> loaded.BuildStatus:
    from cdp_symbolic.htn.loader import spec_files

    domain = root / "domains" / "kitchen"
    files = loaded.input_files(
        domain / "domain.pddl",
        domain / "problem.pddl",
        spec_files(specs or root / "htn_specs" / "kitchen"),
    )
    return loaded.check_build(domain, files, None)


@pytest.mark.parametrize("case", sorted(UNTRUSTED))
def test_an_untrusted_build_is_refused_with_its_reason(
    compiled: Path, tmp_path: Path, case: str
) -> None:
    edit, needle = UNTRUSTED[case]
    root = _copy(compiled, tmp_path)
    assert _status(root).fresh  # the copy alone changes nothing
    edit(root)
    status = _status(root)
    assert not status.fresh and needle in status.reason, status.reason
    assert status.notice() == f"{root / 'build' / 'kitchen'} {status.reason}: " + (
        "parsing with unified-planning"
    )


@pytest.mark.parametrize("case", ["an edited spec", "a manifest cut short", "no output marker"])
def test_load_falls_back_to_unified_planning_with_one_notice(
    compiled: Path, tmp_path: Path, caplog, case: str
) -> None:
    edit, needle = UNTRUSTED[case]
    root = _copy(compiled, tmp_path)
    edit(root)
    dom, notes = _load_logged(caplog, root / "domains" / "kitchen")
    assert len(notes) == 1 and needle in notes[0], notes
    assert dom.model._problem is not None  # unified-planning read the files
    assert "parse (unified-planning)" in dom.timer.timings


def test_a_huge_manifest_is_not_read(compiled: Path, monkeypatch) -> None:
    monkeypatch.setattr(loaded, "MAX_MANIFEST_BYTES", 1000)
    status = _status(compiled)
    assert not status.fresh and "over 1,000 bytes" in status.reason


def test_other_specs_than_compiled_are_stale(compiled: Path) -> None:
    status = _status(compiled, compiled / "htn_specs" / "kitchen" / "oatmeal.yaml")
    assert not status.fresh and "is stale" in status.reason
    # the same files by another path are the same inputs
    assert _status(compiled, REPO / "htn_specs" / "kitchen").fresh


def test_the_notice_shows_a_relative_build(compiled: Path, monkeypatch, tmp_path: Path) -> None:
    root = _copy(compiled, tmp_path)
    _append("htn_specs/kitchen/pasta.yaml", "\n")(root)
    monkeypatch.chdir(root)
    specs = sorted((root / "htn_specs" / "kitchen").glob("*.yaml"))
    domain = root / "domains" / "kitchen"
    files = loaded.input_files(domain / "domain.pddl", domain / "problem.pddl", specs)
    status = loaded.check_build(Path("domains/kitchen"), files, None)
    assert not status.fresh
    assert status.notice().startswith("build/kitchen is stale (")
