"""Fixtures for tests across simulated hosts: root checks, a ``hosts`` factory, and a
leftover-namespace check."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from ...kit.paths import REPO
from .netns import Hosts, nft_reason, our_namespaces, prefix, remove_orphans, root_reason

PEER = str(Path(__file__).with_name("peer.py"))


def require(reason: str | None) -> None:
    """Skip with ``reason``; with ``MEP_REQUIRE_ROOT_TESTS=1`` (CI, as root) fail instead."""
    if reason is None:
        return
    if os.environ.get("MEP_REQUIRE_ROOT_TESTS") == "1":
        pytest.fail(f"MEP_REQUIRE_ROOT_TESTS=1 but this test cannot run: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session", autouse=True)
def no_leftover_namespaces():
    """After the session: ``ip netns list`` holds none of the namespaces this test process
    created. Before it: those of earlier test processes that were killed are deleted."""
    if root_reason() is None:
        remove_orphans()
    yield
    if root_reason() is None:
        left = our_namespaces() + [str(p) for p in Path("/dev/shm").glob(prefix() + "*")]
        assert not left, f"network namespaces or host /dev/shm directories left behind: {left}"


def ros_env(
    domain: int, discovery: str = "SUBNET", peers: str | None = None, **extra: str
) -> dict[str, str]:
    """The environment of a ROS process on a simulated host."""
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("ROS_STATIC_PEERS", "FASTRTPS_DEFAULT_PROFILES_FILE")
    }
    env.update(
        PYTHONPATH=str(REPO),
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE=discovery,
        PYTHONUNBUFFERED="1",
        **extra,
    )
    if peers:
        env["ROS_STATIC_PEERS"] = peers
    return env


def peer_argv(*args: str) -> list[str]:
    return [sys.executable, PEER, *args]


def last_json(path: Path) -> dict:
    """The last JSON line a peer printed."""
    lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.startswith("{")]
    assert lines, f"{path.name} printed no result:\n{path.read_text(errors='replace')[-3000:]}"
    return json.loads(lines[-1])


@pytest.fixture()
def hosts():
    """``hosts(names)`` builds simulated hosts; all are torn down after the test, whatever
    happened."""
    require(root_reason())
    made: list[Hosts] = []

    def make(names=("A", "B", "C")) -> Hosts:
        h = Hosts(names)
        made.append(h)
        return h.__enter__()

    try:
        yield make
    finally:
        for h in made:
            h.close()


@pytest.fixture()
def need_nft():
    require(nft_reason())
