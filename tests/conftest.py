"""Shared fixtures: the repository's domains, loaded once per session."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# The suite (and CI) is deterministic: hypothesis derives its examples from each test's
# name, with no example database. `tools/fuzz.sh` selects the "fuzz" profile and passes
# many --hypothesis-seed values to explore beyond them.
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("fuzz", derandomize=False, database=None)
settings.load_profile(os.environ.get("CDP_HYPOTHESIS_PROFILE", "ci"))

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
