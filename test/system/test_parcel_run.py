"""``mep run --robot`` over the parcel demo cell: the 7-step chain is learned within the robot
file's training block.

The robot (examples/parcel_robot.py), the bridge, the skill server, the goal executor run as
processes; the evaluation episodes reach the goal with the robot file's learner and budget, and
never in fewer steps than the cell's shortest plan (a shorter success would mean a broken cell: the
goal reachable without the chain).
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from mep_ros.core.robot_file import load_robot

from ..conftest import domain_id
from ..kit.paths import REPO
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.timeout(600)]

PARCEL = REPO / "config" / "robots" / "parcel.yaml"
SHORTEST = 7  # examples/parcel_robot.py PLAN (test_parcel_cell.py checks it)


def mep(*args: str, timeout: float = 400) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    return subprocess.run(
        [*MEP, *args], env=env, capture_output=True, text=True, timeout=timeout, check=False
    )


def test_robot_check_reads_the_parcel_file() -> None:
    p = mep("robot", "check", str(PARCEL), "--offline", timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "7 features, 10 actions" in p.stdout and "file OK" in p.stdout, p.stdout
    assert "800 steps at most (until learned)" in p.stdout and "learner mep_plus" in p.stdout, (
        p.stdout
    )
    assert "allowed: door_closed == 1" in p.stdout


@pytest.mark.slow
@pytest.mark.long
def test_mep_run_robot_learns_the_parcel_chain(tmp_path: Path) -> None:
    spec = load_robot(PARCEL)
    run = tmp_path / "run"
    p = mep(
        "run",
        "--robot",
        str(PARCEL),
        "--episodes",
        "5",
        "--out",
        str(run),
        "--namespace",
        "/mep_parcel",
        "--no-record",
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    res = json.loads((run / "results.json").read_text())
    assert res["world"] == "parcel", res["world"]
    train = res["train"]
    assert 0 < train["steps"] <= spec.training.steps, train
    if spec.training.until_learned:
        assert train["until_learned"] and train["stop"] in ("learned", "budget"), train
    eps = res["episodes"]
    wins = [e for e in eps if e["success"]]
    assert len(eps) == 5 and len(wins) >= 4, p.stdout[-3000:]
    assert all(e["steps"] >= SHORTEST for e in wins), [e["steps"] for e in wins]
    assert min(e["steps"] for e in wins) <= SHORTEST + 2, p.stdout[
        -3000:
    ]  # near the shortest plan, not a random walk
