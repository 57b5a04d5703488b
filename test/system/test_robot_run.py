"""``mep run --robot``: the demo robot, the bridge, the skill server, the goal executor and the
recorder as processes.

The demo goal is learned within the robot file's budget (>= 9/10 evaluation episodes), the library
loads again in a fresh skill server and still reaches the goal, the bag holds the robot's own topics
next to ours and ``mep bag learn`` rebuilds a library from it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mep_ros.core.robot_file import load_robot

from ..conftest import domain_id
from ..kit.paths import REPO
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

TABLETOP = REPO / "config" / "robots" / "tabletop.yaml"


def mep(*args: str, timeout: float = 400) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    return subprocess.run(
        [*MEP, *args], env=env, capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.mark.long
def test_mep_run_robot_learns_reloads_and_records(tmp_path: Path) -> None:
    spec = load_robot(TABLETOP)
    run = tmp_path / "run"
    p = mep("run", "--robot", str(TABLETOP), "--out", str(run), "--namespace", "/mep_robot")
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    res = json.loads((run / "results.json").read_text())
    # the robot file's budget is 800 steps or 1.5 minutes, whichever ends first (a loaded machine:
    # the minutes)
    assert res["world"] == "tabletop" and (
        res["train"]["steps"] == spec.training.steps or res["train"]["stop"] == "time"
    ), res["train"]
    assert res["train"]["seconds"] < 120, res["train"]
    wins = sum(e["success"] for e in res["episodes"])
    assert len(res["episodes"]) == spec.training.episodes and wins >= 9, p.stdout[-3000:]
    for n in ("robot", "robot_bridge", "skill_server", "goal_executor", "recorder"):
        assert (run / "logs" / f"{n}.log").exists(), n

    again = tmp_path / "again"  # a fresh skill server with the saved library, no training
    p = mep(
        "run",
        "--robot",
        str(TABLETOP),
        "--train-steps",
        "0",
        "--episodes",
        "5",
        "--library",
        str(run / "library.json"),
        "--out",
        str(again),
        "--namespace",
        "/mep_robot",
        "--no-record",
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    res2 = json.loads((again / "results.json").read_text())
    assert sum(e["success"] for e in res2["episodes"]) >= 4, p.stdout[-3000:]

    info = mep("bag", "info", str(run / "bag"))
    assert info.returncode == 0, info.stderr
    for topic in (
        "/mep_robot/joint_states",
        "/mep_robot/cup/in_gripper",
        "/mep_robot/shelf/weight",
        "/mep_robot/world/transitions",
        "/mep_robot/skill_server/events",
    ):
        assert topic in info.stdout, topic
    learned = mep("bag", "learn", str(run / "bag"), "--out", str(tmp_path / "from_bag.json"))
    assert learned.returncode == 0, learned.stderr
    assert (
        "of world 'tabletop'" in learned.stdout
        and (tmp_path / "from_bag.json").stat().st_size > 100
    )


def test_training_goes_on_while_a_robot_service_is_down(cell, tmp_path: Path) -> None:
    """The real skill server trains over the bridge; the gripper's service vanishes for a while
    mid-training: those steps fail with the reason (seen in the bridge's act replies), training
    finishes its budget, the learned skills stay, and acting works again once the service is
    back."""
    import time

    from mep_msgs.msg import Reply
    from mep_msgs.srv import Act, ListSkills, Train
    from mep_msgs_py.qos import SERVICE_EVENTS

    c = cell
    c.start_robot()
    c.start_bridge()
    c.ready()
    c.start(
        "skill_server",
        [
            sys.executable,
            "-m",
            "mep_ros.nodes.skill_server",
            "--ros-args",
            "-p",
            "variant:=mep",
            "-p",
            f"allowed_dirs:={tmp_path}",
            "-p",
            "autosave_period:=0.0",
        ],
    )
    replies: list = []
    c.node.create_subscription(
        Act.Event,
        "world/act/_service_event",
        lambda e: replies.extend(r.reply for r in e.response),
        SERVICE_EVENTS,
    )
    c.until(
        lambda: c.call(ListSkills, "skill_server/list", timeout=20).list.world == "tabletop",
        30,
        "the skill server to connect to the bridge",
    )
    cli = c.node.create_client(Train, "skill_server/train")
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(Train.Request(steps=400))
    t0 = time.monotonic()
    c.until(lambda: (c.spin(0.05), len(replies) >= 100)[1], 60, "a hundred training steps")
    c.sim("gripper_offline", True)
    c.until(
        lambda: (c.spin(0.05), any(r.code == Reply.WORLD_ERROR for r in replies))[1],
        30,
        "a training step to fail on the missing service",
    )
    skills_during = set(c.call(ListSkills, "skill_server/list").list.skills)
    c.spin(3.0)
    c.sim("gripper_offline", False)
    c.until(lambda: (c.spin(0.05), fut.done())[1], 180, "training to finish")
    res = fut.result()
    assert res.reply.code == Reply.OK, res.reply.message
    assert res.report.steps == 400
    failed = [r.message for r in replies if r.code == Reply.WORLD_ERROR]
    # a call already sent when the service went away times out ("did not answer"); later ones find
    # it gone
    assert failed and all(
        "gripper/grip" in m and ("not available" in m or "did not answer" in m) for m in failed
    ), failed[:3]
    after_outage = [
        r
        for r in replies[replies.index(next(r for r in replies if r.code == Reply.WORLD_ERROR)) :]
        if r.code == Reply.OK
    ]
    assert after_outage, "training did not act again after the outage"
    assert skills_during <= set(c.call(ListSkills, "skill_server/list").list.skills), (
        "skills were lost"
    )
    assert time.monotonic() - t0 < 170


def test_the_demo_robot_outlives_its_gripper_going_offline_mid_grip(cell) -> None:
    """Grips in flight while the panel takes the gripper's service away and back: the robot stays up
    and answers every panel call (it once died of rclpy's InvalidHandle when the service went
    mid-grip)."""
    import time

    from std_srvs.srv import SetBool

    c = cell
    c.start_robot(latency=0.005)
    node = c.node
    grip = node.create_client(SetBool, "gripper/grip")
    panel = node.create_client(SetBool, "sim/gripper_offline")
    c.until(
        lambda: (c.spin(0.02), grip.service_is_ready() and panel.service_is_ready())[1],
        30,
        "the robot's gripper and panel",
        procs=list(c.procs.values()),
    )
    for k in range(150):
        for _ in range(3):
            grip.call_async(SetBool.Request(data=bool(k % 2)))
        if k % 2:  # a grip under way when the service goes
            c.spin(0.002)
        fut = panel.call_async(SetBool.Request(data=k % 2 == 0))
        end = time.monotonic() + 30
        while not fut.done():
            c.assert_alive("robot")
            assert time.monotonic() < end, f"panel call {k} not answered within 30 s"
            c.spin(0.01)
        assert fut.result().success
    c.assert_alive("robot")


def test_the_robot_files_time_budget_stops_training(tmp_path: Path) -> None:
    robot = tmp_path / "quick.yaml"
    robot.write_text(
        TABLETOP.read_text()
        .replace("training: {steps: 800, minutes: 1.5,", "training: {steps: 100000, minutes: 0.1,")
        .replace("../../examples/tabletop_robot.py", str(REPO / "examples" / "tabletop_robot.py"))
    )
    run = tmp_path / "run"
    p = mep(
        "run",
        "--robot",
        str(robot),
        "--episodes",
        "1",
        "--out",
        str(run),
        "--namespace",
        "/mep_quick",
        "--no-record",
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert "training stopped at the robot file's time budget (0.1 min)" in p.stdout, p.stdout[
        -2000:
    ]
    res = json.loads((run / "results.json").read_text())
    assert 0 < res["train"]["steps"] < 100000 and res["train"]["seconds"] < 30, res["train"]
