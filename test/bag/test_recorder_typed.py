"""The recorder (a real process) records typed mep topics, service events, action topics and robot
topics; rosbags, the mcap reader and ``mep bag`` read every message back with its field values.

One recording (the ``recorded`` module fixture) is read by the three readers, one test each."""

from __future__ import annotations

import json
import subprocess
import uuid
from types import SimpleNamespace

import pytest

from ..conftest import domain_id, wait_until
from ..kit.bag_peer import Peer
from ..kit.bags import recorder_cmd, world_session
from ..kit.procs import MEP, Proc, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]
rclpy = pytest.importorskip("rclpy")

N_TRANSITIONS = 40


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> SimpleNamespace:
    """A recorder process records what the test's Peer sends on every kind of topic, then stops
    cleanly (exit 0, metadata.yaml written, no .active file left)."""

    from mep_ros.bag.recover import scan

    tmp_path = tmp_path_factory.mktemp("recorded")
    rec = None
    domain = domain_id()
    tag = uuid.uuid4().hex[:8]
    ns, robot = f"/b{tag}", f"/rb{tag}"
    bag = tmp_path / "bag"
    iface, desc, transitions = world_session(N_TRANSITIONS)
    peer = Peer(domain, ns, robot)
    try:
        rec = Proc(
            recorder_cmd(
                ns,
                bag_path=str(bag),
                allowed_dirs=str(tmp_path),
                extra_topics=f"{robot}/battery",
                topic_regex=f"{robot}/odom.*",
            ),
            ros_env(domain),
            tmp_path / "recorder.log",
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

        events, handle = peer.send_everything(iface, desc, transitions, robot)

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
        code = rec.stop() if rec is not None else None  # stopped whatever happened above
    assert code == 0, rec.text()
    assert (bag / "metadata.yaml").is_file() and not list(bag.glob("*.active"))
    return SimpleNamespace(
        bag=bag,
        tmp=tmp_path,
        domain=domain,
        ns=ns,
        robot=robot,
        iface=iface,
        expect=expect,
        transitions=transitions,
        events=events,
        goal_id=bytes(handle.goal_id.uuid),
    )


def read_with_rosbags(bag) -> tuple[dict[str, list], dict[str, str]]:
    """Every message of ``bag`` deserialized by rosbags (Jazzy store + the bag's own schemas), by
    topic; and each topic's type."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    got: dict[str, list] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = {c.topic: c for c in r.connections}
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
    return got, types


def test_rosbags_reads_every_message_back_with_its_fields(recorded) -> None:
    from mep_msgs.msg import Reply

    r = recorded
    ns, robot, iface, expect = r.ns, r.robot, r.iface, r.expect
    transitions, events = r.transitions, r.events
    got, types = read_with_rosbags(r.bag)
    assert set(types) == set(expect), sorted(types)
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
    assert bytes(fb[0].goal_id.uuid) == r.goal_id
    status = got[f"{ns}/skill_server/execute_skill/_action/status"]
    assert status[-1].status_list[-1].status == 4  # SUCCEEDED
    assert [round(float(m.data), 3) for m in got[f"{robot}/battery"]] == [12.5, 11.5]
    assert [m.data for m in got[f"{robot}/odom_count"]] == [100, 101]


def test_the_mcap_reader_decodes_the_plain_messages(recorded) -> None:
    bag, ns, iface = recorded.bag, recorded.ns, recorded.iface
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


def test_mep_bag_info_report_learn_read_the_recording(recorded) -> None:
    r = recorded
    bag, tmp_path, ns, iface, expect = r.bag, r.tmp, r.ns, r.iface, r.expect
    domain = r.domain
    got, types = read_with_rosbags(bag)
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
