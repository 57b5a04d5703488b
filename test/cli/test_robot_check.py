"""``mep robot check``: validates, lists what the robot file uses and whether it is up, reads the
state once."""

from __future__ import annotations

import subprocess
from typing import Any

import pytest

from ..kit.procs import MEP

pytestmark = pytest.mark.ros


def _check(cell: Any, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*MEP, "robot", "check", *args, "--namespace", cell.ns],
        check=False,
        env=cell.env,
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_check_with_the_robot_down_and_up(cell: Any) -> None:
    down = _check(cell, str(cell.tabletop), "--wait", "0.5")
    assert down.returncode == 1, down.stdout + down.stderr
    assert "file OK" in down.stdout
    assert f"{cell.ns}/joint_states" in down.stdout and "no publisher" in down.stdout
    assert f"service {cell.ns}/gripper/grip" in down.stdout and "DOWN" in down.stdout
    assert "arm_at_cup           unknown (no message on joint_states yet)" in down.stdout
    cell.start_robot()
    up = cell.until(
        lambda: (r := _check(cell, str(cell.tabletop), "--wait", "5")).returncode == 0 and r,
        60,
        "check to find the robot up",
    )
    assert "robot ready" in up.stdout
    assert "area_clear           1" in up.stdout and "between [0.9, 1.1]" in up.stdout
    assert "DOWN" not in up.stdout


def test_check_bad_file_is_one_line(cell: Any, tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(cell.tabletop.read_text().replace("field: position[0]", "field: position.x", 1))
    r = _check(cell, str(bad), "--offline")
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"mep robot: error: {bad}: feature 'arm_at_cup'.field: bad field path 'position.x'"
    ), r.stderr
