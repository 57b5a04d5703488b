"""Fuzzing a running skill server (real processes): published transitions of any fields are learned
or rejected and counted, and the server keeps answering, saving and loading."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, given, settings

from ..kit.strategies import MINING
from ..kit.strategies import transition_fields as transitions


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmRSS:"))


def drawn(strategy: Any, n: int) -> list[Any]:
    """``n`` examples of ``strategy`` as hypothesis generates them (varied, edge cases included)."""
    out: list[Any] = []

    @settings(
        max_examples=n,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def collect(x: Any) -> None:
        out.append(x)

    collect()
    return out


@pytest.mark.ros
@pytest.mark.timeout(300)
@pytest.mark.long
def test_fuzz_published_transitions_at_a_running_server(procs):
    """Hypothesis-drawn well-typed Transitions published at a running skill server: none is learned
    (each counted), it keeps answering, its RSS stays within 1.2x, and afterwards a save/load round
    trip works and, after training, the skills still reach the Mining goal."""
    from mep_msgs.msg import Reply, Transition
    from mep_msgs.srv import LoadLibrary, SaveLibrary
    from mep_msgs_py import names as ros_names
    from mep_msgs_py.qos import LOSSLESS

    from ..conftest import wait_until
    from ..kit.calls import execute, skill_list, wait_server
    from .test_bad_input import publisher

    lib = procs.tmp / "lib.json"
    procs.start("world_sim", world="mining", seed=7)
    server = procs.start(
        "skill_server",
        seed=7,
        library_path=str(lib),
        allowed_dirs=str(procs.tmp),
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = procs.caller()
    wait_server(c)
    rss0 = rss_mb(server.pid)
    _, pub = publisher(procs, Transition, ros_names.WORLD_TRANSITIONS, LOSSLESS)
    # one message per (session, seq): a repeated key is a duplicate, dropped without a count
    batch = list({(t["session"], t["seq"]): t for t in drawn(transitions, 600)}.values())
    n0 = skill_list(c)
    for i, fields in enumerate(batch):
        pub.publish(Transition(**fields))
        if (
            i % 100 == 99
        ):  # in bursts no deeper than the skill server's hint reader (HINTS, 250): each is read
            assert skill_list(c).world == MINING.name  # still answering while it takes them
            wait_until(
                lambda i=i: skill_list(c).rejected - n0.rejected >= i + 1,
                60,
                what=f"{i + 1} counted",
            )
    wait_until(
        lambda: skill_list(c).rejected - n0.rejected >= len(batch),
        60,
        what="every published transition counted as rejected",
    )
    m = skill_list(c)
    # none is learned: only the world's own record (world/history) teaches; every one is counted
    assert (
        m.rejected - n0.rejected == len(batch)
        and m.observations == n0.observations
        and server.poll() is None
    )
    assert rss_mb(server.pid) < 1.2 * rss0 + 5, (rss0, rss_mb(server.pid))
    assert c.call(SaveLibrary, ros_names.SKILL_SERVER_SAVE, timeout=30).reply.code == Reply.OK
    assert c.call(LoadLibrary, ros_names.SKILL_SERVER_LOAD, timeout=30).reply.code == Reply.OK
    for skill in ("wood_to_1", "stone_to_1"):
        r = execute(c, skill, timeout=60)
        assert r.reply.code in (Reply.OK, Reply.FAILED), r.reply
    # and the skills still reach the Mining goal after the usual training
    from mep_msgs.srv import Reset, Train

    assert (
        c.call(
            Train, ros_names.SKILL_SERVER_TRAIN, Train.Request(steps=5000), timeout=300
        ).reply.code
        == Reply.OK
    )
    reached = 0
    for _ in range(3):
        c.call(Reset, ros_names.WORLD_RESET, timeout=10)
        reached += execute(c, "necklace_to_1", timeout=60).success
    assert reached >= 2, reached
    assert "Traceback" not in procs.log("skill_server")
    print(
        f"published {len(batch)}: learned {m.observations - n0.observations}, rejected "
        f"{m.rejected - n0.rejected}; "
        f"RSS {rss0:.0f} -> {rss_mb(server.pid):.0f} MB"
    )
