"""The recorder (a real process) records typed mep topics, service events, action topics and robot
topics; rosbags, the mcap reader and ``mep bag`` read every message back with its field values."""

from __future__ import annotations

import json
import subprocess
import uuid

import pytest

from ..conftest import domain_id, wait_until
from ..kit.bags import recorder_cmd, world_session
from ..kit.procs import MEP, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]
rclpy = pytest.importorskip("rclpy")

N_TRANSITIONS = 40


class Peer:
    """The test's own ROS node: typed publishers, an introspected service and an action server with
    a client."""

    def __init__(self, domain: int, ns: str, robot: str) -> None:
        from rclpy.action import ActionClient, ActionServer
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.service_introspection import ServiceIntrospectionState
        from std_msgs.msg import Float32, Int32, String

        from mep_msgs.action import ExecuteSkill
        from mep_msgs.msg import (
            Feedback,
            GoalResult,
            LibrarySnapshot,
            RecorderStatus,
            SkillEvent,
            State,
            Transition,
            WorldDescription,
        )
        from mep_msgs.srv import Act
        from mep_msgs_py.qos import EVENTS, LATCHED, LOSSLESS, SERVICE_EVENTS

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bag_test_peer", context=self.ctx, use_global_arguments=False)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        n = self.node
        self.pubs = {
            "world/description": n.create_publisher(
                WorldDescription, f"{ns}/world/description", LATCHED
            ),
            "world/state": n.create_publisher(State, f"{ns}/world/state", LATCHED),
            "world/transitions": n.create_publisher(
                Transition, f"{ns}/world/transitions", LOSSLESS
            ),
            "skill_server/events": n.create_publisher(
                SkillEvent, f"{ns}/skill_server/events", EVENTS
            ),
            "skill_server/library": n.create_publisher(
                LibrarySnapshot, f"{ns}/skill_server/library", LATCHED
            ),
            "skill_server/feedback": n.create_publisher(
                Feedback, f"{ns}/skill_server/feedback", EVENTS
            ),
            "goal_executor/result": n.create_publisher(
                GoalResult, f"{ns}/goal_executor/result", EVENTS
            ),
            f"{robot}/battery": n.create_publisher(Float32, f"{robot}/battery", 10),
            f"{robot}/odom_count": n.create_publisher(Int32, f"{robot}/odom_count", 10),
            f"{robot}/ignored": n.create_publisher(String, f"{robot}/ignored", 10),
        }
        self.status: list[RecorderStatus] = []
        n.create_subscription(RecorderStatus, f"{ns}/recorder/status", self.status.append, LATCHED)

        def act(req: Act.Request, res: Act.Response) -> Act.Response:
            res.reply.code = 0
            res.reply.message = f"did {req.action}"
            res.transition.action = req.action
            res.transition.seq = 1000 + len(req.action)
            return res

        self.srv = n.create_service(Act, f"{ns}/world/act", act)
        self.srv.configure_introspection(
            n.get_clock(), SERVICE_EVENTS, ServiceIntrospectionState.CONTENTS
        )
        self.act_client = n.create_client(Act, f"{ns}/world/act")

        def execute(goal_handle):
            for k in range(1, 4):
                goal_handle.publish_feedback(
                    ExecuteSkill.Feedback(
                        steps_done=k,
                        budget=goal_handle.request.budget,
                        action=f"a{k}",
                        element=f"a{k}",
                        arm=["a1", "a2", "a3"],
                        state=[k % 2 == 1, True],
                    )
                )
            goal_handle.succeed()
            res = ExecuteSkill.Result()
            res.result.skill = goal_handle.request.skill
            res.result.success = True
            res.result.steps = 3
            return res

        self.action_server = ActionServer(
            n, ExecuteSkill, f"{ns}/skill_server/execute_skill", execute
        )
        self.action_client = ActionClient(n, ExecuteSkill, f"{ns}/skill_server/execute_skill")

    def spin_until(self, cond, timeout: float, what: str):
        def step():
            self.ex.spin_once(timeout_sec=0.05)
            return cond()

        return wait_until(step, timeout, what, step=0.0)

    def close(self) -> None:
        self.action_client.destroy()
        self.action_server.destroy()
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def test_recorder_typed_bag_decodes_everywhere(children, tmp_path):
    from std_msgs.msg import Float32, Int32, String

    from mep_msgs.action import ExecuteSkill
    from mep_msgs.msg import Feedback, GoalResult, Reply
    from mep_msgs.srv import Act
    from mep_msgs_py.values import feature_values
    from mep_ros.bag.recover import scan
    from mep_ros.ros.skill.messages import event_msg, snapshot_msg
    from mep_ros.ros.world.messages import state_msg

    domain = domain_id()
    tag = uuid.uuid4().hex[:8]
    ns, robot = f"/b{tag}", f"/rb{tag}"
    bag = tmp_path / "bag"
    iface, desc, transitions = world_session(N_TRANSITIONS)
    peer = Peer(domain, ns, robot)
    try:
        rec = children(
            recorder_cmd(
                ns,
                bag_path=str(bag),
                allowed_dirs=str(tmp_path),
                extra_topics=f"{robot}/battery",
                topic_regex=f"{robot}/odom.*",
            ),
            "recorder",
            ros_env(domain),
        )
        want = {
            f"{ns}/{t}"
            for t in (
                "world/description",
                "world/state",
                "world/transitions",
                "skill_server/events",
                "skill_server/library",
                "skill_server/feedback",
                "goal_executor/result",
                "world/act/_service_event",
                "skill_server/execute_skill/_action/feedback",
                "skill_server/execute_skill/_action/status",
            )
        }
        want |= {f"{robot}/battery", f"{robot}/odom_count"}
        peer.spin_until(
            lambda: peer.status and want <= set(peer.status[-1].topics),
            60,
            f"recorder/status listing {sorted(want)}\n{rec.text()}",
        )
        assert f"{robot}/ignored" not in peer.status[-1].topics
        assert peer.status[-1].bag == str(bag)
        # every volatile topic is matched to the recorder before anything is sent
        peer.spin_until(
            lambda: all(peer.node.count_subscribers(t) >= 1 for t in want),
            30,
            "recorder subscriptions",
        )

        p = peer.pubs
        p["world/description"].publish(desc)
        p["world/state"].publish(state_msg(iface, 5, "s1", 0, 0, 0))
        for t in transitions:
            p["world/transitions"].publish(t)
        events = [
            event_msg(
                {"event": "arm_created", "skill": "stone_to_1", "arm": ["get_stone"], "n": 1},
                iface.features,
            ),
            event_msg(
                {
                    "event": "skill_executed",
                    "skill": "stone_to_1",
                    "arm": ["get_stone"],
                    "success": True,
                    "start_state": 0,
                },
                iface.features,
            ),
            event_msg(
                {
                    "event": "arm_selected",
                    "skill": "stone_to_1",
                    "arm": ["get_stone"],
                    "probability": 0.5,
                },
                iface.features,
            ),
        ]
        for e in events:
            p["skill_server/events"].publish(e)
        snap = {
            "world": iface.name,
            "totals": {"skills": 1, "arms": 2, "retired": 0, "steps": 77},
            "skills": [
                {
                    "skill": "stone_to_1",
                    "feature": iface.features[0],
                    "value": 1,
                    "attempts": 4,
                    "successes": 3,
                    "retired": 0,
                    "arms": [
                        {"arm": ["get_stone"], "n_s": 3, "n_t": 4, "length": 1, "initial": True},
                        {"arm": ["get_wood", "get_stone"], "n_s": 0, "n_t": 0, "length": 2},
                    ],
                }
            ],
        }
        p["skill_server/library"].publish(snapshot_msg(snap, 12))
        for k in range(2):
            p["skill_server/feedback"].publish(
                Feedback(source="skill_server", kind="train", done=k + 1, total=2)
            )
        goal = feature_values({iface.features[0]: 1})
        results = [
            GoalResult(
                reply=Reply(code=0, message="ok"),
                goal=goal,
                success=True,
                steps=7,
                budget=50,
                attempts=2,
                skills=["stone_to_1", "wood_to_1"],
                run=1,
            ),
            GoalResult(
                reply=Reply(code=Reply.FAILED, message="budget spent"),
                goal=goal,
                success=False,
                steps=50,
                budget=50,
                attempts=5,
                skills=["stone_to_1"],
                run=2,
            ),
        ]
        for r in results:
            p["goal_executor/result"].publish(r)
        for k in range(2):
            p[f"{robot}/battery"].publish(Float32(data=12.5 - k))
            p[f"{robot}/odom_count"].publish(Int32(data=100 + k))
            p[f"{robot}/ignored"].publish(String(data="not recorded"))
        for a in ("get_stone", "get_wood", "craft"):
            fut = peer.act_client.call_async(Act.Request(action=a))
            peer.spin_until(fut.done, 20, f"world/act {a}")
        assert peer.action_client.wait_for_server(timeout_sec=10)
        gfut = peer.action_client.send_goal_async(
            ExecuteSkill.Goal(skill="stone_to_1", budget=9, mode=1)
        )
        peer.spin_until(gfut.done, 20, "goal accepted")
        handle = gfut.result()
        rfut = handle.get_result_async()
        peer.spin_until(rfut.done, 20, "action result")
        assert rfut.result().result.result.success

        expect = {
            f"{ns}/world/description": 1,
            f"{ns}/world/state": 1,
            f"{ns}/world/transitions": N_TRANSITIONS,
            f"{ns}/skill_server/events": 3,
            f"{ns}/skill_server/library": 1,
            f"{ns}/skill_server/feedback": 2,
            f"{ns}/goal_executor/result": 2,
            f"{ns}/world/act/_service_event": 6,
            f"{ns}/skill_server/execute_skill/_action/feedback": 3,
            f"{ns}/skill_server/execute_skill/_action/status": 1,
            f"{robot}/battery": 2,
            f"{robot}/odom_count": 2,
        }

        def recorded_all() -> bool:
            peer.ex.spin_once(timeout_sec=0.05)
            got = scan(bag)
            return all(got.get(t, 0) >= n for t, n in expect.items())

        wait_until(recorded_all, 60, f"every message in the bag (have {scan(bag)})", step=0.0)
    finally:
        peer.close()
    assert rec.stop() == 0, rec.text()
    assert (bag / "metadata.yaml").is_file() and not list(bag.glob("*.active"))

    # ---------------------------------------------------------------- rosbags: Jazzy store + the
    # bag's schemas
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    got: dict[str, list] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = {c.topic: c for c in r.connections}
        assert set(conns) == set(expect), sorted(conns)
        for c in r.connections:
            assert c.msgdef.format.name == "MSG" and c.msgdef.data, c.topic
            ts.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        for c, _t, raw in r.messages():
            # rosbags files pkg/srv/X under pkg/srv/msg/X (its normalize_msgtype); every other name
            # is as recorded
            name = (
                c.msgtype if c.msgtype in ts.fielddefs else c.msgtype.replace("/srv/", "/srv/msg/")
            )
            got.setdefault(c.topic, []).append(ts.deserialize_cdr(raw, name))
        types = {t: c.msgtype for t, c in conns.items()}
    for t, n in expect.items():
        assert len(got[t]) >= n if t.endswith("/status") else len(got[t]) == n, (t, len(got[t]))
    assert types[f"{ns}/world/act/_service_event"] == "mep_msgs/srv/Act_Event"
    assert (
        types[f"{ns}/skill_server/execute_skill/_action/feedback"]
        == "mep_msgs/action/ExecuteSkill_FeedbackMessage"
    )
    assert (
        types[f"{ns}/skill_server/execute_skill/_action/status"]
        == "action_msgs/msg/GoalStatusArray"
    )
    assert types[f"{robot}/battery"] == "std_msgs/msg/Float32"

    d = got[f"{ns}/world/description"][0]
    assert list(d.features) == list(iface.features) and d.name == iface.name
    assert [a.name for a in d.actions] == list(iface.actions)
    assert [[(e.feature, bool(e.value)) for e in a.effects] for a in d.actions] == [
        [(iface.features[f], bool(v)) for f, v in effs] for effs in iface.effects
    ]
    assert d.episode_length == iface.episode_length
    tr = got[f"{ns}/world/transitions"]
    assert [m.seq for m in tr] == list(range(1, N_TRANSITIONS + 1))
    for m, sent in zip(tr, transitions):
        assert (m.action, m.action_index, m.session, m.world) == (
            sent.action,
            sent.action_index,
            "s1",
            iface.name,
        )
        assert list(map(bool, m.before)) == list(sent.before) and list(map(bool, m.after)) == list(
            sent.after
        )
        assert (m.stamp.sec, m.stamp.nanosec) == (sent.stamp.sec, sent.stamp.nanosec)
    st = got[f"{ns}/world/state"][0]
    assert list(map(bool, st.values)) == [bool((5 >> i) & 1) for i in range(iface.n_features)]
    ev = got[f"{ns}/skill_server/events"]
    assert [(e.event, e.skill, list(e.arm)) for e in ev] == [
        (e.event, e.skill, list(e.arm)) for e in events
    ]
    assert {kv.key: kv.value for kv in ev[1].data}["success"] == "True"
    lib = got[f"{ns}/skill_server/library"][0]
    assert (lib.observations, lib.steps, lib.n_arms) == (12, 77, 2)
    assert [(list(a.elements), a.n_s, a.n_t) for a in lib.skills[0].arms] == [
        (["get_stone"], 3, 4),
        (["get_wood", "get_stone"], 0, 0),
    ]
    res = got[f"{ns}/goal_executor/result"]
    assert [(g.reply.code, g.success, g.steps, list(g.skills)) for g in res] == [
        (0, True, 7, ["stone_to_1", "wood_to_1"]),
        (Reply.FAILED, False, 50, ["stone_to_1"]),
    ]
    assert [(f.feature, f.value) for f in res[0].goal] == [(iface.features[0], True)]
    sev = got[f"{ns}/world/act/_service_event"]
    assert sorted(e.info.event_type for e in sev) == [
        1,
        1,
        1,
        2,
        2,
        2,
    ]  # REQUEST_RECEIVED, RESPONSE_SENT
    assert sorted(e.request[0].action for e in sev if e.info.event_type == 1) == [
        "craft",
        "get_stone",
        "get_wood",
    ]
    assert sorted(e.response[0].transition.seq for e in sev if e.info.event_type == 2) == [
        1005,
        1008,
        1009,
    ]
    assert {e.response[0].reply.message for e in sev if e.info.event_type == 2} == {
        "did craft",
        "did get_stone",
        "did get_wood",
    }
    fb = got[f"{ns}/skill_server/execute_skill/_action/feedback"]
    assert [m.feedback.steps_done for m in fb] == [1, 2, 3] and {m.feedback.budget for m in fb} == {
        9
    }
    assert [list(map(bool, m.feedback.state)) for m in fb] == [
        [True, True],
        [False, True],
        [True, True],
    ]
    assert bytes(fb[0].goal_id.uuid) == bytes(handle.goal_id.uuid)
    status = got[f"{ns}/skill_server/execute_skill/_action/status"]
    assert status[-1].status_list[-1].status == 4  # SUCCEEDED
    assert [round(float(m.data), 3) for m in got[f"{robot}/battery"]] == [12.5, 11.5]
    assert [m.data for m in got[f"{robot}/odom_count"]] == [100, 101]

    # ---------------------------------------------------------------- the independent mcap reader
    import yaml
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    hashes = {
        t["topic_metadata"]["type"]: t["topic_metadata"]["type_description_hash"]
        for t in meta["topics_with_message_count"]
    }
    assert all(h.startswith("RIHS01_") for t, h in hashes.items() if "/srv/" not in t), (
        hashes
    )  # the live hashes
    assert all(h == "" for t, h in hashes.items() if "/srv/" in t), (
        hashes
    )  # rosbags cannot compute these
    decoded: dict[str, list] = {}
    for f in meta["relative_file_paths"]:
        with open(bag / f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert summary.header_profile if hasattr(summary, "header_profile") else True
            for sc in summary.schemas.values():
                assert sc.encoding == "ros2msg" and sc.data, sc.name
            # mcap-ros2-support's parser accepts only names like pkg/msg/CamelCase: not X_Event,
            # X_FeedbackMessage
            plain = [
                c.topic
                for c in summary.channels.values()
                if "/msg/" in summary.schemas[c.schema_id].name
            ]
            for _sc, ch, _m, msg in reader.iter_decoded_messages(topics=plain):
                decoded.setdefault(ch.topic, []).append(msg)
    assert [m.seq for m in decoded[f"{ns}/world/transitions"]] == list(range(1, N_TRANSITIONS + 1))
    assert list(decoded[f"{ns}/world/description"][0].features) == list(iface.features)
    assert decoded[f"{ns}/goal_executor/result"][1].reply.message == "budget spent"
    assert decoded[f"{ns}/skill_server/library"][0].skills[0].arms[0].elements == ["get_stone"]
    assert (
        decoded[f"{ns}/skill_server/execute_skill/_action/status"][-1].status_list[-1].status == 4
    )

    # ---------------------------------------------------------------- mep bag info | report | learn
    env = ros_env(domain)

    def mep(*args: str) -> subprocess.CompletedProcess:
        p = subprocess.run(
            [*MEP, "bag", *args], capture_output=True, text=True, timeout=120, env=env
        )
        assert p.returncode == 0, p.stdout + p.stderr
        return p

    info = json.loads(mep("info", str(bag), "--json").stdout)
    assert {t: (d["type"], d["count"]) for t, d in info["topics"].items()} == {
        t: (types[t], len(got[t])) for t in expect
    }
    assert info["topics"][f"{ns}/world/description"]["durability"] == ["transient_local"]
    rep = json.loads(mep("report", str(bag), "--json", "--png", str(tmp_path / "r.png")).stdout)
    assert (rep["episodes"], rep["successes"], rep["transitions"], rep["arms_created"]) == (
        2,
        1,
        N_TRANSITIONS,
        1,
    )
    assert rep["events"] == {"arm_created": 1, "arm_selected": 1, "skill_executed": 1}
    assert rep["skill_executions"] == {"stone_to_1": {"executions": 1, "successes": 1}}
    assert rep["library"]["arm_executions"] == 4 and rep["library"]["arm_successes"] == 3
    assert [r["message"] for r in rep["runs"]] == ["ok", "budget spent"]
    lib_path = tmp_path / "lib.json"
    # the test's publishers stand for a world with no world/history: nothing confirmed them (no
    # world record)
    out = mep("learn", str(bag), "--out", str(lib_path), "--unconfirmed").stdout
    assert (
        f"learned from {N_TRANSITIONS} transitions of world {iface.name!r}" in out
        and lib_path.is_file()
    )
    assert "unconfirmed: the bag has no world record" in out


def test_a_stranger_type_on_a_mep_topic_does_not_take_the_channel(children, tmp_path):
    """A String publisher on world/transitions that appears first: the recorder waits for the typed
    publisher."""
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from mep_msgs.msg import RecorderStatus, State, Transition
    from mep_msgs_py.qos import LATCHED, LOSSLESS
    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan

    domain = domain_id()
    ns = f"/s{uuid.uuid4().hex[:8]}"
    bag = tmp_path / "bag"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("stranger", context=ctx, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ctx2 = (
        rclpy.Context()
    )  # another participant: one participant cannot offer two types on one topic
    rclpy.init(context=ctx2, domain_id=domain)
    node2 = rclpy.create_node("stranger2", context=ctx2, use_global_arguments=False)

    def spin_until(cond, what: str):
        def step():
            ex.spin_once(timeout_sec=0.05)
            return cond()

        return wait_until(step, 60, what, step=0.0)

    try:
        topic = f"{ns}/world/transitions"
        wrong = node2.create_publisher(String, topic, LOSSLESS)
        state = node.create_publisher(State, f"{ns}/world/state", LATCHED)
        status: list = []
        node.create_subscription(RecorderStatus, f"{ns}/recorder/status", status.append, LATCHED)
        rec = children(
            recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path)),
            "recorder",
            ros_env(domain),
        )
        spin_until(
            lambda: status and f"{ns}/world/state" in status[-1].topics,
            "recorder recording world/state",
        )
        assert topic not in status[-1].topics  # only the stranger's type is offered so far
        right = node.create_publisher(Transition, topic, LOSSLESS)
        spin_until(
            lambda: topic in status[-1].topics and right.get_subscription_count() >= 1,
            "recorder recording the typed world/transitions",
        )
        _iface, _desc, trans = world_session(5)
        for t in trans:
            wrong.publish(String(data="{}"))
            right.publish(t)
        state.publish(State(world="w"))
        spin_until(lambda: scan(bag).get(topic, 0) >= 5, "5 transitions in the bag")
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        node2.destroy_node()
        rclpy.try_shutdown(context=ctx)
        rclpy.try_shutdown(context=ctx2)
    assert rec.stop() == 0, rec.text()
    with Bag(bag) as b:
        assert b.topics()[topic]["type"] == "mep_msgs/msg/Transition"
        assert [int(m.seq) for _t, m in b.mep("world/transitions")] == [1, 2, 3, 4, 5]


def test_a_recorder_that_joins_late_records_the_whole_replayed_history(children, tmp_path):
    """3,000 transitions are published before the recorder starts and 3,000 more while it joins (a
    training going on): the transient-local writer replays its history at once and the recorder
    keeps every one. (The loss a too shallow reader had shows only when the recorder is slower than
    the replay, on a loaded machine: docs/reliability.md; this test holds the replay itself.)"""
    import threading
    import time

    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan

    domain = domain_id()
    tag = uuid.uuid4().hex[:8]
    ns, robot = f"/b{tag}", f"/rb{tag}"
    bag = tmp_path / "bag"
    n = 6000
    _iface, _desc, transitions = world_session(n)
    peer = Peer(domain, ns, robot)
    pub = peer.pubs["world/transitions"]

    def live() -> None:  # the second half at ~1 kHz, from another thread, while the recorder starts
        for t in transitions[n // 2 :]:
            pub.publish(t)
            time.sleep(0.001)

    try:
        for t in transitions[: n // 2]:
            pub.publish(t)
        # no world/history here: the copies are the record, read by the deep reader
        # (world_record:=false)
        rec = children(
            recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path), world_record="false"),
            "recorder",
            ros_env(domain),
        )
        th = threading.Thread(target=live, daemon=True)
        th.start()
        th.join(60)
        topic = f"{ns}/world/transitions"
        wait_until(
            lambda: scan(bag).get(topic, 0) >= n or rec.p.poll() is not None,
            30,
            f"{n} transitions in the bag",
            step=0.2,
        )
    except AssertionError:
        pass  # the check below says how many
    finally:
        peer.close()
    assert rec.stop() == 0, rec.text()
    with Bag(bag) as b:
        seqs = sorted(int(m.seq) for _, m in b.mep("world/transitions"))
    assert seqs == list(range(1, n + 1)), f"{len(seqs)} of {n} recorded"


def test_what_dds_dropped_is_fetched_from_the_worlds_history_and_written_once(children, tmp_path):
    """A world whose topic lost every third transition and its last five (as a flood or a cut link
    would): the recorder fetches them from the world's ``world/history`` and the bag holds every seq
    exactly once; the seqs the history no longer held are counted in ``recorder/status``
    (unrecovered), the fetched ones too (recovered)."""
    from rclpy.executors import SingleThreadedExecutor

    from mep_msgs.msg import RecorderStatus, Transition
    from mep_msgs.srv import History
    from mep_msgs_py.qos import LATCHED, LOSSLESS
    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan
    from mep_ros.client import SERVICE_QOS

    domain = domain_id()
    ns = f"/g{uuid.uuid4().hex[:8]}"
    bag = tmp_path / "bag"
    n, oldest_held = 300, 31
    _iface, _desc, transitions = world_session(n)
    shown = [t for t in transitions[: n - 5] if t.seq % 3]  # what the topic delivered
    lost = list(range(3, oldest_held, 3))  # dropped, and gone from the history too
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("gappy_world", namespace=ns, context=ctx, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    pub = node.create_publisher(Transition, "world/transitions", LOSSLESS)
    asked: list[tuple[int, int]] = []

    def history(req, res):
        asked.append((int(req.from_seq), int(req.max_count)))
        res.session, res.first_seq, res.last_seq = "s1", oldest_held, n
        res.transitions = [t for t in transitions[oldest_held - 1 :] if t.seq >= req.from_seq][
            : req.max_count or History.Request.MAX_COUNT
        ]
        return res

    status: list = []
    node.create_subscription(RecorderStatus, "recorder/status", status.append, LATCHED)

    def spin_until(cond, timeout, what):
        return wait_until(
            lambda: (ex.spin_once(timeout_sec=0.02), cond())[1], timeout, what, procs=[rec.p]
        )

    topic = f"{ns}/world/transitions"
    for t in shown:
        pub.publish(t)
    rec = children(
        recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path), flush_period=0.05),
        "recorder",
        ros_env(domain),
    )
    try:
        # the world's history answers only once the recorder has what the topic replayed (the order
        # fixed)
        spin_until(
            lambda: scan(bag).get(topic, 0) >= len(shown),
            60,
            f"{len(shown)} replayed transitions in the bag",
        )
        node.create_service(History, "world/history", history, qos_profile=SERVICE_QOS)
        spin_until(
            lambda: status and status[-1].recovered + status[-1].unrecovered >= n - len(shown),
            60,
            "the recorder to fetch or count every missing seq",
        )
    finally:
        code = rec.stop()
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert code == 0, rec.text()
    assert (status[-1].unrecovered, status[-1].recovered) == (
        len(lost),
        n - len(shown) - len(lost),
    ), rec.text()
    with Bag(bag) as b:
        seqs = sorted(int(m.seq) for _, m in b.mep("world/transitions"))
    assert seqs == [s for s in range(1, n + 1) if s not in lost], (
        f"{len(seqs)} recorded, asked {asked[:10]}"
    )
    assert max(c for _, c in asked) > 1, "the last five were not fetched in one call"
    assert "fetched from the history" in rec.text()
