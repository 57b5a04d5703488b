"""world_sim in process (real rclpy over DDS): its typed services, and a bad world or parameter
refused."""

from __future__ import annotations

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import (
    Act,
    Describe,
    Observe,
    Reset,
)
from mep_msgs_py import names
from mep_msgs_py.values import values_to_bits
from mep_ros.core.errors import ConfigError, MepError
from mep_ros.nodes.world_sim import WorldSim

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_world_sim_services(ros):
    ros.start(WorldSim, world="mining", seed=3)
    c = ros.caller()
    d = c.call(Describe, names.WORLD_DESCRIBE, timeout=15).description
    assert d.name == "mining" and "necklace" in d.features and len(d.actions) == 22
    n = len(d.features)
    t1 = c.call(Act, names.WORLD_ACT, Act.Request(action="get_wood")).transition
    t2 = c.call(Act, names.WORLD_ACT, Act.Request(action="make_stick")).transition
    assert t2.seq == t1.seq + 1 and t1.action == "get_wood" and t1.session == t2.session
    assert values_to_bits(t1.after, n) & 1 and list(t2.before) == list(t1.after)
    s = c.call(Observe, names.WORLD_OBSERVE).state
    assert list(s.values) == list(t2.after) and s.seq == t2.seq
    r = c.call(Reset, names.WORLD_RESET).state
    assert r.episode == 1 and r.step == 0 and not any(r.values) and r.true_features == []
    bad = c.call(Act, names.WORLD_ACT, Act.Request(action="fly"))
    assert bad.reply.code == Reply.UNKNOWN_ACTION and "fly" in bad.reply.message


def test_world_sim_bad_world_and_bad_parameter_are_refused(ros):
    with pytest.raises(MepError, match="no_such_world"):
        ros.start(WorldSim, world="no_such_world")
    with pytest.raises(
        ConfigError,
        match=r"^world_sim\.noise: got 2\.0; allowed: a number in \[-1\.0, 1\.0\] "
        r"\(default -1\.0\)$",
    ):
        ros.start(WorldSim, world="mining", noise=2.0)
