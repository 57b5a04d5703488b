"""A bag of the real nodes (world_sim, skill_server, goal_executor, recorder as processes): every
topic and service event decodes with rosbags' Jazzy typestore plus the bag's own schemas, and ``mep
bag learn`` reads it."""

from __future__ import annotations

import uuid

import pytest

from ..conftest import domain_id, wait_until
from ..kit.bags import recorder_cmd
from ..kit.procs import node_cmd, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]
rclpy = pytest.importorskip("rclpy")


def test_bag_of_the_nodes_decodes_every_message(children, tmp_path):
    from mep_msgs.msg import RecorderStatus, Reply
    from mep_msgs.srv import Reset, Run
    from mep_msgs_py.qos import LATCHED
    from mep_ros.bag.cli import learn_from_bag
    from mep_ros.client import ServiceCaller, SkillClient
    from mep_ros.core.errors import CommunicationError

    domain = domain_id()
    ns = f"/n{uuid.uuid4().hex[:8]}"
    env = ros_env(domain)
    bag = tmp_path / "bag"
    rec = children(recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path)), "recorder", env)
    nodes = [
        children(node_cmd("world_sim", ns, world="mining", seed=1), "world_sim", env),
        children(node_cmd("skill_server", ns, seed=1), "skill_server", env),
        children(node_cmd("goal_executor", ns), "goal_executor", env),
    ]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("driver", namespace=ns, context=ctx, use_global_arguments=False)
    client = SkillClient(node)
    caller = ServiceCaller(context=ctx, name="driver_caller", namespace=ns)
    try:

        def trained() -> bool:
            try:
                return client.train(300, timeout=120).reply.code == Reply.OK
            except CommunicationError:
                return False

        status: list = []
        caller.node.create_subscription(RecorderStatus, "recorder/status", status.append, LATCHED)
        # Service events are volatile (like rosbag2, a recorder keeps what comes after it
        # subscribed): the train call below is the first of the run, so wait until the recorder has
        # that topic (CI: the train event was missing when the call came before the recorder's
        # discovery had found it). The same for the world's topics: a recorder that found
        # world_sim's participant only after the world had stopped has nothing of it to record (CI,
        # 3 workers, a slow hour: no world/transitions in the bag, every skill_server topic there);
        # one that finds it late still gets the latched history.
        train_topic = f"{ns}/skill_server/train/_service_event"
        want = {train_topic, f"{ns}/world/transitions", f"{ns}/world/state"}
        wait_until(
            lambda: (caller.spin(0.05), status and want <= set(status[-1].topics))[1],
            60,
            "the recorder records the train service events and the world's topics",
            step=0.0,
        )
        wait_until(trained, 90, "skill_server trained (world connected)", step=0.2)
        fb_topic = f"{ns}/skill_server/execute_skill/_action/feedback"
        wait_until(
            lambda: (caller.spin(0.05), status and fb_topic in status[-1].topics)[1],
            30,
            "the recorder records the action feedback",
            step=0.0,
        )
        assert (
            caller.call(Reset, "world/reset", Reset.Request(seed=2), timeout=10).reply.code
            == Reply.OK
        )
        feedback: list = []
        for skill in client.list_skills()[:3]:
            client.execute(skill, budget=10, feedback_cb=feedback.append, timeout=60)
        assert caller.wait_for(Run, "goal_executor/run", 30)
        caller.call(Run, "goal_executor/run", Run.Request(budget=20), timeout=120)
    finally:
        client.close()
        caller.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    for p in nodes:
        assert p.stop() == 0, p.text()[-2000:]
    assert rec.stop() == 0, rec.text()[-2000:]

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    count: dict[str, int] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for c in r.connections:
            ts.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        for c, _t, raw in r.messages():
            name = (
                c.msgtype if c.msgtype in ts.fielddefs else c.msgtype.replace("/srv/", "/srv/msg/")
            )
            msg = ts.deserialize_cdr(raw, name)
            assert type(msg).__name__.endswith(c.msgtype.rsplit("/", 1)[-1]), (c.topic, type(msg))
            count[c.topic] = count.get(c.topic, 0) + 1
        types = {c.topic: c.msgtype for c in r.connections}
    for rel in (
        "world/transitions",
        "world/state",
        "world/description",
        "skill_server/events",
        "skill_server/library",
        "world/act/_service_event",
        "skill_server/train/_service_event",
        "skill_server/execute_skill/_action/feedback",
        "skill_server/execute_skill/_action/status",
        "goal_executor/run/_service_event",
        "goal_executor/result",
    ):
        assert count.get(f"{ns}/{rel}", 0) >= 1, (
            rel,
            sorted(t.removeprefix(ns) for t in count),
            status[-1].topics if status else None,
            rec.text()[-3000:],
        )
    assert all(t.startswith(("mep_msgs/", "action_msgs/")) for t in types.values()), types
    assert count[f"{ns}/skill_server/execute_skill/_action/feedback"] == len(feedback)
    r = learn_from_bag(str(bag), str(tmp_path / "lib.json"))
    # learned: the world's record as the recorder copied it from world/history (every topic copy
    # confirmed by it)
    assert r["world"] == "mining" and 0 < r["transitions"] == count[f"{ns}/world/record"]
    # a copy the record does not have is one of the last steps, made after the recorder's last
    # history call
    assert set(r["refused_by_reason"]) <= {"not in the world's record"}, r
    assert r["confirmed_copies"] + r["refused"] == count[f"{ns}/world/transitions"]
