"""Shared pytest fixtures: a repo root and the built-in worlds; the hypothesis profile."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

try:
    from hypothesis import settings
except ImportError:  # pragma: no cover - the dev extra brings it
    settings = None
if settings is not None:
    # The fuzz tests draw the same examples on every run by default, so the suite (and CI) gives the
    # same verdict twice; MEP_HYPOTHESIS_PROFILE=explore draws new ones (a random seed per run), to
    # hunt for new failures: a fresh-clone CI once found one that way and failed on it.
    settings.register_profile("deterministic", derandomize=True)
    settings.register_profile("explore", derandomize=False)
    settings.load_profile(os.environ.get("MEP_HYPOTHESIS_PROFILE", "deterministic"))

REPO = Path(__file__).resolve().parents[1]
BENCHMARK_WORLDS = ["mining", "mining_v2", "baking", "random"]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO
