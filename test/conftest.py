"""Shared pytest fixtures: a repo root and the built-in worlds."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARK_WORLDS = ["mining", "mining_v2", "baking", "random"]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO
