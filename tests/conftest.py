"""Shared fixtures: the repository's domains, loaded once per session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def kitchen():
    from cdp_symbolic.compiler.pipeline import load

    return load(ROOT / "domains" / "kitchen")


@pytest.fixture(scope="session")
def furniture():
    from cdp_symbolic.compiler.pipeline import load

    return load(ROOT / "domains" / "furniture")
