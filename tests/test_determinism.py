"""Same bytes on every CPU (issue 20): the planner's and the CDP table's dot products
add their terms in a fixed order, so OpenBLAS's kernel choice changes no decision and
no artifact byte."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from cdp_symbolic.reductions import dot, row_dots

ROOT = Path(__file__).resolve().parents[1]


def _left_to_right(a: np.ndarray, b: np.ndarray) -> float:
    acc = 0.0
    for x, y in zip(a.tolist(), b.tolist(), strict=True):
        acc = acc + x * y
    return acc


def test_dot_adds_left_to_right_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    for n in (1, 2, 7, 8, 9, 30, 129, 1000):
        a, b = rng.random(n) * 300, rng.random(n)
        assert dot(a, b) == _left_to_right(a, b)  # exact equality: the order is ours
        m = rng.random((5, n))
        assert row_dots(m, b).tolist() == [_left_to_right(r, b) for r in m]
    assert dot(np.zeros(0), np.zeros(0)) == 0.0
    assert row_dots(np.zeros((3, 0)), np.zeros(0)).tolist() == [0.0, 0.0, 0.0]


# BLAS calls on a decision or artifact path; the one allowed use multiplies integers
BLAS = re.compile(r"\s@\s|@=|np\.(dot|matmul|einsum|tensordot|inner|vdot)\b|linalg\.|\.dot\(")
ALLOWED = {("inference/divergence.py", "return (s @ s.T == 0).astype(float)")}
DECISION_PATHS = ("inference", "planning", "policies", "compiler", "baselines", "scenarios")


def test_no_blas_on_decision_or_artifact_paths() -> None:
    pkg = ROOT / "cdp_symbolic"
    found = []
    for folder in DECISION_PATHS:
        for path in sorted((pkg / folder).rglob("*.py")):
            for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                code = line.split("#", 1)[0]
                rel = str(path.relative_to(pkg))
                if BLAS.search(code) and (rel, line.strip()) not in ALLOWED:
                    found.append(f"{rel}:{k}: {line.strip()}")
    assert not found, "use cdp_symbolic.reductions.dot:\n" + "\n".join(found)


def test_openblas_kernels_give_the_same_bytes() -> None:
    # the two episodes whose robot steps changed under Prescott before the fix
    done = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "check_determinism.py")]
        + ["--compile", "domains/furniture", "--goals", "Avocado Stew,Plain Oatmeal"]
        + ["--methods", "cdp,vanilla-cdp", "--configs", "default,openblas-prescott"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode in (0, 1), done.stderr
    report = json.loads(done.stdout)
    assert report["configs"] == ["default", "openblas-prescott"]
    assert report["episodes"] == 4
    assert report["equal"], report["differs_from_default"]
