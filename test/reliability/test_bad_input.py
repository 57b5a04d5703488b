"""Bad input with real processes: malformed messages on every subscribed topic are logged
(rate-limited) and dropped, every node keeps running and serving; services refuse what they
cannot serve with success=False and a helpful message, never a trace."""

from __future__ import annotations

import json
import threading
import time

import pytest

from mep_msgs_py import names
from mep_msgs_py.messages import Reply, SkillList, TrainReport
from mep_ros.core.errors import CommunicationError

from .conftest import wait_server, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]

GOOD_T = {"type": "Transition", "version": 1, "seq": 1, "world": "mining", "action": "get_wood", "action_index": 0,
          "before": 0, "after": 1, "session": "fuzz"}


def malformed() -> list[str]:
    bad = ["", "not json", "{", "[]", "null", "1e999", '"x"', "\x00\xff", "{" * 5000, "x" * 1_000_000,
           json.dumps({"type": "Transition"}), json.dumps({"type": "Nope", "version": 1}),
           json.dumps(dict(GOOD_T, version=99)), json.dumps({"type": "State", "version": 1, "state": 1})]
    for i, (k, v) in enumerate([("seq", "one"), ("before", -1), ("after", 2 ** 300), ("action_index", 999), ("action", "fly"),
                 ("action_index", -1), ("before", 1.5), ("seq", 2 ** 70), ("after", None), ("world", 3)]):
        d = dict(GOOD_T, seq=10 + i)
        d[k] = v
        bad.append(json.dumps(d))
    return bad


def test_malformed_messages_dropped_nodes_keep_serving(procs):
    from std_msgs.msg import String

    from mep_msgs_py.qos import EVENTS, LATCHED, LOSSLESS
    procs.start("world_sim", world="mining", seed=1)
    procs.start("skill_server", seed=1)
    procs.start("recorder", bag_path=str(procs.tmp / "bag"))
    procs.start("goal_executor", goal="necklace=1", skill_timeout=10.0)
    c = procs.caller()
    wait_server(c)
    node = procs.node("fuzzer")
    pubs = {t: node.create_publisher(String, t, q) for t, q in (
        (names.WORLD_TRANSITIONS, LOSSLESS), (names.WORLD_STATE, LATCHED), (names.SKILL_SERVER_FEEDBACK, EVENTS),
        ("recorder/status", LATCHED), (names.SKILL_SERVER_EVENTS, EVENTS), ("goal_executor/result", EVENTS))}
    time.sleep(2.0)  # discovery of the new publishers
    cases = malformed()
    sent = 0
    for rnd in range(3):
        for text in cases:
            for t, p in pubs.items():
                p.publish(String(data=text))
                sent += 1
    ok, m = c.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=5)
    assert ok
    time.sleep(2.0)
    for name, p in procs.procs.items():
        assert p.poll() is None, (name, procs.log(name)[-3000:])
    # still serving, and still learning from good transitions of others
    for i in range(5):
        assert c.call(names.world_act("get_wood"), timeout=5).success
    ok, m = c.call_json(names.skill_execute("wood_to_1"), timeout=30)
    assert not isinstance(m, Reply) or m.data.get("code") != "internal", m
    ok, m = c.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=5)
    assert ok and m.world == "mining"
    log = procs.log("skill_server")
    dropped = log.count("dropped")
    assert 1 <= dropped <= 6, log[-3000:]  # logged, but rate-limited (one line per 5 s)
    assert "Traceback" not in log
    print(f"malformed messages published: {sent} ({len(cases)} kinds x {len(pubs)} topics x 3); "
          f"skill_server log lines about them: {dropped}")


def test_service_refusals_are_clear(procs):
    lib_unset = procs.start("skill_server", seed=2, train_steps=100000, world_timeout=0.0)
    c, c2 = procs.caller(), procs.caller()
    assert c.wait_for(names.SKILL_SERVER_TRAIN, 30)
    # no world yet
    for svc in (names.SKILL_SERVER_TRAIN, names.SKILL_SERVER_LOAD):
        ok, m = c.call_json(svc, timeout=5)
        assert not ok and isinstance(m, Reply) and ("no world" in m.message or "library_path" in m.message), m
    ok, m = c.call_json(names.SKILL_SERVER_SAVE, timeout=5)
    assert not ok and "library_path is not set" in m.message
    procs.start("world_sim", world="mining", seed=2)
    procs.start("goal_executor", goal="necklace=2")
    wait_server(c)
    # an unknown skill has no service: a clear error within the discovery timeout, no hang
    t0 = time.monotonic()
    with pytest.raises(CommunicationError, match="unicorn_to_1/execute is not available"):
        c.call(names.skill_execute("unicorn_to_1"), timeout=3.0)
    assert time.monotonic() - t0 < 5
    # malformed goal
    assert c.wait_for(names.GOAL_EXECUTOR_RUN, 30)
    ok, m = c.call_json(names.GOAL_EXECUTOR_RUN, timeout=30)
    assert not ok and "necklace=2" in m.message and "bad part" in m.message, m
    # busy, and reset during a running request
    out: dict = {}
    th = threading.Thread(target=lambda: out.update(r=c.call_json(names.SKILL_SERVER_TRAIN, TrainReport, timeout=60)))
    th.start()
    wait_until(lambda: c2.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=5)[1].busy, 10, what="busy")
    for svc in (names.skill_execute("wood_to_1"), names.skill_propose("wood_to_1"), names.SKILL_SERVER_TRAIN,
                names.SKILL_SERVER_LOAD):
        ok, m = c2.call_json(svc, timeout=5)
        assert not ok and m.data["code"] in ("busy", "config") and ("busy: train is running" in m.message
                                                                      or "library_path" in m.message), (svc, m)
    assert c2.call(names.WORLD_RESET, timeout=5).success  # the world may be reset under a running request
    c2.call_json(names.SKILL_SERVER_CANCEL, timeout=5)
    th.join(15)
    ok, r = out["r"]
    assert isinstance(r, TrainReport) and r.cancelled, r
    assert lib_unset.poll() is None


def test_orchestrator_drops_malformed_feedback(tmp_path):
    from std_msgs.msg import String

    from mep_ros.orchestrator import Options, Orchestrator
    o = Orchestrator(Options(out=str(tmp_path / "o"), quiet=True))
    for text in malformed()[:12]:
        o._on_feedback(String(data=text))
        o._on_recorder(String(data=text))
    assert o.recorder_topics == [] if hasattr(o, "recorder_topics") else True
