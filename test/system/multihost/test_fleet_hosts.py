"""A fleet across simulated hosts: robot k's world_sim, skill_server and goal_executor on host R<k>,
the driver on C."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ...conftest import domain_id
from .conftest import ros_env

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

DOMAIN = domain_id()


@pytest.mark.long
def test_two_robots_on_two_hosts_learn_from_each_other(hosts, tmp_path):
    from mep_ros.orchestrator import Options, fleet_node_commands

    n, steps = 2, 2000
    net = hosts(("R1", "R2", "C"))
    out = tmp_path / "fleet"  # the robots' libraries (out/robot<k>/) and the driver's results
    opts = {
        "world": "mining",
        "train_steps": steps,
        "episodes": 2,
        "seed": 6,
        "record": False,
        "plot": False,
        "out": str(out),
    }
    cmds = fleet_node_commands(Options(**opts), n)
    for k in range(1, n + 1):
        (out / f"robot{k}").mkdir(parents=True)
    env = ros_env(DOMAIN, "SUBNET")
    for k, robot in enumerate(cmds, 1):
        for name in ("world_sim", "skill_server", "goal_executor"):
            net.spawn(f"R{k}", robot[name], env=env, log=tmp_path / f"r{k}_{name}.log")
    drive = Path(__file__).with_name("drive.py")
    driver = net.spawn(
        "C",
        [sys.executable, str(drive), "--robots", str(n), json.dumps(opts)],
        env=env,
        log=tmp_path / "drive.log",
    )
    try:
        rc = driver.wait(timeout=500)
    except subprocess.TimeoutExpired:
        pytest.fail("driver did not finish:\n" + (tmp_path / "drive.log").read_text()[-3000:])
    assert rc == 0, (tmp_path / "drive.log").read_text()[-3000:]
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok"
    for k, r in enumerate(res["per_robot"], 1):
        assert r["namespace"] == f"/robot{k}" and r["train"]["steps"] == steps // n
        assert r["peer_observations"] >= steps // n  # the other robot's training, over the network
    print(
        f"\n2 robots on 2 hosts: training wall {res['train_wall_seconds']:.1f} s, "
        f"success {res['pooled']['successes']}/{2 * n}"
    )
