"""System tests: real processes started by the orchestrator; the bag read back with rosbags."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


def domain() -> str:
    return os.environ.get("ROS_DOMAIN_ID") or str(10 + os.getpid() % 90)


def env() -> dict[str, str]:
    e = dict(os.environ, ROS_DOMAIN_ID=domain(), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return e


def run_mep(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    code = "import sys; from mep_ros.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], env=env(), capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def orchestrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    p = run_mep(["run", "--world", "mining", "--train-steps", "300", "--episodes", "2", "--seed", "1",
                 "--out", str(out), "--namespace", "/mep_sys"])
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


def test_bag_readable_by_rosbags(orchestrated):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from mep_msgs_py.messages import GoalResult, Transition, decode

    out, _ = orchestrated
    bag = out / "bag"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    for f in meta["relative_file_paths"]:
        assert (bag / f).is_file() and f.endswith(".mcap")
    assert not list(bag.glob("*.active"))
    res = json.loads((out / "results.json").read_text())
    steps = res["train"]["steps"] + sum(e["steps"] for e in res["episodes"])
    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=ts) as r:
        conns = {c.topic: c for c in r.connections}
        ns = "/mep_sys"
        for t in ("world/state", "world/transitions", "world/description", "skill_server/events",
                  "skill_server/library", "skill_server/feedback", "goal_executor/result", "goal_executor/feedback",
                  "world/reset/_service_event", "goal_executor/run/_service_event",
                  "skills/necklace_to_1/execute/_service_event", "skill_server/train/_service_event"):
            assert f"{ns}/{t}" in conns, t
        assert sum(c.msgcount for c in r.connections) == meta["message_count"]
        for t in ("world/state", "skill_server/library", "world/description"):
            assert [q.durability.name for q in conns[f"{ns}/{t}"].ext.offered_qos_profiles] == ["TRANSIENT_LOCAL"]
        assert conns[f"{ns}/world/transitions"].ext.offered_qos_profiles[0].durability.name == "VOLATILE"
        seqs = []
        results = []
        for c, _t, raw in r.messages(connections=[conns[f"{ns}/world/transitions"], conns[f"{ns}/goal_executor/result"]]):
            m = decode(r.deserialize(raw, c.msgtype).data)
            (seqs if isinstance(m, Transition) else results).append(m)
        assert len(seqs) == steps  # every primitive step recorded exactly once
        assert sorted(t.seq for t in seqs) == list(range(1, steps + 1))
        assert [g.success for g in results] == [e["success"] for e in res["episodes"]]
        assert all(isinstance(g, GoalResult) for g in results)
        assert conns[f"{ns}/skills/necklace_to_1/execute/_service_event"].msgcount >= 2


def test_bag_tools_on_the_run(orchestrated, tmp_path):
    out, _ = orchestrated
    bag = str(out / "bag")
    p = run_mep(["bag", "info", bag, "--json"], 60)
    assert p.returncode == 0, p.stderr
    info = json.loads(p.stdout)
    assert info["topics"]["/mep_sys/world/transitions"]["count"] > 300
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
    p = run_mep(["run", "--train-steps", "10", "--episodes", "1", "--no-record", "--out", str(tmp_path / "y"),
                 "-p", "skill_server:gamma:=-5.0", "--ready-timeout", "30"], 120)
    assert p.returncode == 3, p.stdout + p.stderr
    assert "skill_server" in p.stdout and "died" in p.stdout and "gamma" in p.stdout


def test_recorder_kill9_then_recover(tmp_path):
    """kill -9 the recorder mid-run: recover salvages >= 95 % of the transitions published before."""
    from mep_ros.bag.recover import recover
    from mep_ros.bag.reader import Bag
    bag = tmp_path / "bag"
    e = env()
    ns = "/mep_kill"
    procs = [subprocess.Popen([sys.executable, "-m", "mep_ros.nodes.recorder", "--ros-args", "-r", f"__ns:={ns}",
                               "-p", f"bag_path:={bag}"], env=e, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
             subprocess.Popen([sys.executable, "-m", "mep_ros.nodes.world_sim", "--ros-args", "-r", f"__ns:={ns}"],
                              env=e, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    code = f"""
import os, sys, time, rclpy
os.environ['ROS_DOMAIN_ID'] = {domain()!r}
from mep_ros.client import ServiceCaller
rclpy.init()
c = ServiceCaller(namespace={ns!r})
assert c.wait_for('world/describe', 30)
time.sleep(3.0)  # the recorder discovers the topics
n = 0
for i in range(1500):
    c.call('world/act/get_wood' if i % 2 else 'world/act/get_stone', timeout=10)
    n += 1
print(n)
"""
    try:
        p = subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        sent = int(p.stdout.strip().splitlines()[-1])
        time.sleep(1.0)  # > flush_period: what the recorder got is in the OS
        procs[0].send_signal(signal.SIGKILL)
        procs[0].wait(10)
    finally:
        for q in procs:
            if q.poll() is None:
                q.send_signal(signal.SIGINT)
        for q in procs:
            try:
                q.wait(10)
            except subprocess.TimeoutExpired:
                q.kill()
    assert list(bag.glob("*.mcap.active")), "the killed recorder left an unfinished file"
    rep = recover(bag, tmp_path / "rec")
    with Bag(tmp_path / "rec") as b:
        n = sum(1 for _ in b.mep("world/transitions"))
    assert n >= 0.95 * sent, (n, sent, rep.files)
