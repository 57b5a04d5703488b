"""System tests: real processes started by the orchestrator; the bag read back with rosbags."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
import yaml

from ..conftest import domain_id
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


#: the DDS domain of this module's processes and of its in-process client
DOMAIN = domain_id()


def env() -> dict[str, str]:
    e = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return e


def run_mep(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*MEP, *args], env=env(), capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def orchestrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    p = run_mep(
        [
            "run",
            "--world",
            "mining",
            "--train-steps",
            "300",
            "--episodes",
            "2",
            "--seed",
            "1",
            "--out",
            str(out),
            "--namespace",
            "/mep_sys",
        ]
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return out, p.stdout


def test_orchestrator_outputs(orchestrated):
    out, stdout = orchestrated
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok" and len(res["episodes"]) == 2 and res["train"]["steps"] == 300
    assert (out / "results.png").stat().st_size > 1000
    assert (out / "library.json").exists()
    assert "success" in stdout and "stopped by SIGINT" in stdout
    for n in ("world_sim", "skill_server", "goal_executor", "recorder"):
        assert (out / "logs" / f"{n}.log").exists()


def test_bag_decodes_with_rosbags_into_structured_messages(orchestrated):
    """Jazzy typestore + the types registered from the bag's own schemas: every topic decodes, field
    by field."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    out, _ = orchestrated
    bag = out / "bag"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert not list(bag.glob("*.active"))
    res = json.loads((out / "results.json").read_text())
    steps = res["train"]["steps"] + sum(e["steps"] for e in res["episodes"])
    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for c in r.connections:  # the bag's own schemas, nested definitions included
            ts.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        conns = {c.topic: c for c in r.connections}
        ns = "/mep_sys"
        for t in (
            "world/state",
            "world/transitions",
            "world/description",
            "skill_server/events",
            "skill_server/library",
            "skill_server/feedback",
            "goal_executor/result",
            "goal_executor/feedback",
            "world/reset/_service_event",
            "goal_executor/run/_service_event",
            "skill_server/execute/_service_event",
            "skill_server/train/_service_event",
        ):
            assert f"{ns}/{t}" in conns, t
        assert conns[f"{ns}/world/transitions"].msgtype == "mep_msgs/msg/Transition"
        decoded: dict[str, list] = {}
        for (
            c,
            _t,
            raw,
        ) in r.messages():  # every message decodes (rosbags 0.11 files pkg/srv/X as pkg/srv/msg/X)
            name = (
                c.msgtype if c.msgtype in ts.fielddefs else c.msgtype.replace("/srv/", "/srv/msg/")
            )
            decoded.setdefault(c.topic, []).append(ts.deserialize_cdr(raw, name))
        assert sum(len(v) for v in decoded.values()) == meta["message_count"]
        trans = decoded[f"{ns}/world/transitions"]
        assert len(trans) == steps  # every primitive step recorded exactly once
        assert sorted(t.seq for t in trans) == list(range(1, steps + 1))
        desc = decoded[f"{ns}/world/description"][0]
        n = len(desc.features)
        assert n == 22 and all(len(t.before) == n == len(t.after) for t in trans)
        assert all(t.action == desc.actions[t.action_index].name for t in trans)
        results = decoded[f"{ns}/goal_executor/result"]
        assert [g.success for g in results] == [e["success"] for e in res["episodes"]]
        assert all(g.steps <= g.budget for g in results)
        ev = decoded[f"{ns}/skill_server/execute/_service_event"]
        assert any(len(e.response) and e.response[0].result.skill == "necklace_to_1" for e in ev)
        snap = decoded[f"{ns}/skill_server/library"][-1]
        assert snap.n_skills == 22 and len(snap.skills) == 22 and len(snap.skills[0].arms)


# CI keeps test/bag/test_recorder_typed.py's info, report and learn on a recording
@pytest.mark.long
def test_bag_tools_on_the_run(orchestrated, tmp_path):
    out, _ = orchestrated
    bag = str(out / "bag")
    p = run_mep(["bag", "info", bag, "--json"], 60)
    assert p.returncode == 0, p.stderr
    info = json.loads(p.stdout)
    assert info["topics"]["/mep_sys/world/transitions"]["count"] >= 300
    p = run_mep(["bag", "report", bag, "--json", "--png", str(tmp_path / "r.png")], 120)
    assert p.returncode == 0, p.stderr
    rep = json.loads(p.stdout)
    assert rep["episodes"] == 2 and (tmp_path / "r.png").exists()
    lib = tmp_path / "lib.json"
    p = run_mep(["bag", "learn", bag, "--out", str(lib)], 120)
    assert p.returncode == 0, p.stderr
    from mep_ros.core.learner import load_library
    from mep_ros.core.port import WorldInterface
    from mep_ros.core.world_file import load_world

    agent = load_library(lib, WorldInterface.of(load_world("mining")))
    assert len(agent.skill_names()) >= 22


def test_orchestrator_names_a_dead_child(tmp_path):
    # a world file that does not exist for world_sim only: the orchestrator validates --world first
    p = run_mep(["run", "--world", "nope_world", "--out", str(tmp_path / "x")], 60)
    assert p.returncode == 1 and "nope_world" in p.stderr
    # a bad learner parameter makes skill_server exit at start: the run names it and exits non-zero
    p = run_mep(
        [
            "run",
            "--train-steps",
            "10",
            "--episodes",
            "1",
            "--no-record",
            "--out",
            str(tmp_path / "y"),
            "-p",
            "skill_server:gamma:=-5.0",
            "--ready-timeout",
            "30",
        ],
        120,
    )
    assert p.returncode == 3, p.stdout + p.stderr
    assert "skill_server" in p.stdout and "died" in p.stdout and "gamma" in p.stdout


def test_serve_prints_the_names_and_serves_until_ctrl_c(tmp_path):
    """mep serve: ready system, action and service names printed, a skill executes through the
    action, SIGTERM."""
    out = tmp_path / "serve"
    p = subprocess.Popen(
        [
            *MEP,
            "serve",
            "--train-steps",
            "1500",
            "--namespace",
            "/mep_srv",
            "--no-record",
            "--out",
            str(out),
        ],
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines = []
    try:
        for line in p.stdout:
            lines.append(line)
            if "skills:" in line:
                break
        text = "".join(lines)
        assert (
            "action  /mep_srv/skill_server/execute_skill  mep_msgs/action/ExecuteSkill" in text
        ), text
        assert "world reset after training" in text
        import rclpy

        from mep_ros.client import SkillClient

        os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=DOMAIN)
        node = rclpy.create_node("serve_test", context=ctx, namespace="/mep_srv")
        sc = SkillClient(node)
        fbs = []
        r = sc.execute("wood_to_1", budget=10, feedback_cb=fbs.append, timeout=60)
        assert r.success and r.steps >= 1 and fbs and fbs[-1].steps_done == r.steps, (
            r,
            fbs,
        )  # the skill at work
        sc.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    finally:
        p.send_signal(
            signal.SIGTERM
        )  # like Ctrl-C: the children (in their own sessions) are stopped too
        rest, _ = p.communicate(timeout=60)
    assert p.returncode == 0, text + rest
    for node in ("goal_executor", "skill_server", "world_sim"):
        assert f"{node}: stopped by SIGINT" in rest, rest
    assert json.loads((out / "results.json").read_text())["status"] in ("serving", "interrupted")
