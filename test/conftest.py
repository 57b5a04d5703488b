"""Shared test tooling: ``wait_until`` (the one polling helper), ``domain_id`` (the one DDS domain
allocator), the built-in worlds, the hypothesis profile, and the fixtures over test/kit's harnesses
(``procs``, ``children``, ``ros``, ``cell``, ``running``, ``dask_cluster``). The rest of the kit
(paths, small worlds, calls to the nodes, process harnesses) is in test/kit/."""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import pytest

from .kit.paths import REPO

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

__all__ = ["BENCHMARK_WORLDS", "REPO", "domain_id", "wait_until"]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
BENCHMARK_WORLDS = ["mining", "mining_v2", "baking", "random"]

#: The ROS_DOMAIN_IDs of the processes a test starts. scripts/test's per-run domain (the default of
#: in-process nodes and of ``mep run``) is in 10..99, so a test's own processes never meet those of
#: another run's in-process nodes; two runs at once start at different points of this range (by
#: pid), so they rarely share a domain either. Parallel workers (pytest-xdist, ``-n``) each take
#: their own slice of it, and each its own in-process domain.
TEST_DOMAINS = range(150, 220)
_WORKER = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
_WORKERS = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
_SLICE = TEST_DOMAINS[
    _WORKER * len(TEST_DOMAINS) // _WORKERS : (_WORKER + 1) * len(TEST_DOMAINS) // _WORKERS
]
_domains = itertools.count(os.getpid() % len(_SLICE))
if _WORKER and "ROS_DOMAIN_ID" in os.environ:
    # Worker N's in-process nodes (rclpy reads ROS_DOMAIN_ID at init) sit N/_WORKERS of the way
    # round 10..99 from scripts/test's domain, so two workers' nodes never meet.
    _base = int(os.environ["ROS_DOMAIN_ID"])
    os.environ["ROS_DOMAIN_ID"] = str(10 + (_base - 10 + _WORKER * (90 // _WORKERS)) % 90)


def domain_id() -> int:
    """A ROS_DOMAIN_ID of :data:`TEST_DOMAINS` (this worker's slice) for one test: each call the
    next one, so consecutive tests differ."""
    return _SLICE[next(_domains) % len(_SLICE)]


def wait_until(
    cond: Callable[[], Any],
    timeout: float,
    what: str = "condition",
    *,
    step: float = 0.05,
    procs: Iterable[Any] = (),
    spin: Callable[[float], Any] | None = None,
) -> Any:
    """Poll ``cond()`` every ``step`` s until it is truthy and return that value; fail the test
    (AssertionError naming ``what``) after ``timeout`` s, or at once when a process of ``procs``
    (``subprocess.Popen``) has exited. ``spin(step)`` (e.g. a ``ServiceCaller``'s ``spin``) runs
    between two polls instead of a sleep, for conditions that need the test's own node to process
    callbacks."""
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
        if spin is None:
            time.sleep(step)
        else:
            spin(step)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def mining_1000(tmp_path_factory) -> Path:
    """A Mining library trained 1,000 steps with seed 3 (test/kit/skill_system.py), built once per
    test process: the behaviour-tree tests run their skills from it."""
    from .kit.skill_system import train_mining_library

    return train_mining_library(tmp_path_factory.mktemp("mining_1000") / "mining.json")


@pytest.fixture
def procs(tmp_path: Path):
    """Node processes of this test (test/kit/procs.py ``Procs``), each stopped by its PID at the
    end."""
    pytest.importorskip("rclpy")
    from .kit.procs import Procs

    p = Procs(tmp_path)
    try:
        yield p
    finally:
        p.close()


@pytest.fixture
def children(tmp_path: Path):
    """``children(cmd, name, env)`` starts a command (test/kit/procs.py ``Proc``, its log in the
    test's folder); every one is stopped by its PID at the end."""
    from .kit.procs import Proc

    started: list[Proc] = []

    def start(cmd: list[str], name: str, env: dict[str, str]) -> Proc:
        p = Proc(cmd, env, tmp_path / f"{name}.{len(started)}.log")
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop(5)


@pytest.fixture
def ros():
    """In-process nodes of this test (test/kit/ros.py ``RosHarness``), destroyed at the end."""
    pytest.importorskip("rclpy")
    from .kit.ros import RosHarness

    h = RosHarness()
    try:
        yield h
    finally:
        h.close()


@pytest.fixture
def cell(tmp_path: Path):
    """The demo robot and the bridge of this test, not started yet (test/kit/robot.py ``Cell``)."""
    pytest.importorskip("rclpy")
    pytest.importorskip("test_msgs")
    pytest.importorskip("sensor_msgs")
    from .kit.robot import Cell

    c = Cell(tmp_path)
    try:
        yield c
    finally:
        c.close()


@pytest.fixture
def running(cell):
    """The demo robot and the bridge, up and reading every feature."""
    cell.start_robot()
    cell.start_bridge()
    cell.ready()
    return cell


@pytest.fixture()
def dask_cluster(tmp_path: Path):
    """A started two-worker Dask cluster on loopback (test/kit/dask.py), always stopped (its
    processes by PID)."""
    pytest.importorskip("distributed")
    from .kit.dask import DaskCluster

    cluster = DaskCluster(tmp_path / "dask", workers=2)
    cluster.tmp.mkdir()
    try:
        yield cluster.start()
    finally:
        cluster.stop()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Benchmarks (``bench``) run only when the marker expression names them (``-m bench``): ``-m
    slow`` or ``-m "slow or not slow"`` leave them out too; files with more slow tests run first."""
    if "bench" not in (config.getoption("markexpr") or ""):
        keep = [i for i in items if i.get_closest_marker("bench") is None]
        if len(keep) < len(items):
            config.hook.pytest_deselected(
                items=[i for i in items if i.get_closest_marker("bench") is not None]
            )
            items[:] = keep
    # Files with the most slow tests first (stable otherwise): scripts/test runs the files on
    # parallel workers (``--dist loadfile``, in the order collected), so the long ones start first
    # and the short ones fill in; a long file handed out last would end the run alone on one worker.
    slow: dict[str, int] = {}
    for i in items:
        slow[i.nodeid.split("::")[0]] = slow.get(i.nodeid.split("::")[0], 0) + bool(
            i.get_closest_marker("slow")
        )
    items.sort(key=lambda i: -slow[i.nodeid.split("::")[0]])
