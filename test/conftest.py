"""Shared test tooling: ``wait_until`` (the one polling helper), ``domain_id`` (the one DDS domain allocator), the
repo root, the built-in worlds and the hypothesis profile."""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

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

#: The ROS_DOMAIN_IDs of the processes a test starts. scripts/test's per-run domain (the default of in-process
#: nodes and of ``mep run``) is in 10..99, so a test's own processes never meet those of another run's in-process
#: nodes; two runs at once start at different points of this range (by pid), so they rarely share a domain either.
TEST_DOMAINS = range(150, 190)
_domains = itertools.count(os.getpid() % len(TEST_DOMAINS))


def domain_id() -> int:
    """A ROS_DOMAIN_ID of :data:`TEST_DOMAINS` for one test: each call the next one, so consecutive tests differ."""
    return TEST_DOMAINS[next(_domains) % len(TEST_DOMAINS)]


def wait_until(cond: Callable[[], Any], timeout: float, what: str = "condition", *, step: float = 0.05,
               procs: Iterable[Any] = ()) -> Any:
    """Poll ``cond()`` every ``step`` s until it is truthy and return that value; fail the test (AssertionError
    naming ``what``) after ``timeout`` s, or at once when a process of ``procs`` (``subprocess.Popen``) has exited."""
    end = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        for p in procs:
            if p.poll() is not None:
                raise AssertionError(f"{what}: process {p.args[:3]} exited with {p.returncode}")
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(step)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Benchmarks (``bench``) run only when the marker expression names them (``-m bench``): ``-m slow`` or
    ``-m "slow or not slow"`` leave them out too."""
    if "bench" in (config.getoption("markexpr") or ""):
        return
    keep = [i for i in items if i.get_closest_marker("bench") is None]
    if len(keep) < len(items):
        config.hook.pytest_deselected(items=[i for i in items if i.get_closest_marker("bench") is not None])
        items[:] = keep
