"""Robot file fields that used to traceback or flood: ``mep robot check --offline`` answers in one
clipped line."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
import yaml

from ..kit.paths import REPO
from ..kit.procs import MEP


def robot_file(tmp_path: Path, field: str) -> Path:
    d = yaml.safe_load((REPO / "config" / "robots" / "tabletop.yaml").read_text())
    d["features"][0]["field"] = field
    p = tmp_path / "robot.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize(
    "field, says",
    [
        ("position[" + "9" * 5000 + "]", "is 5010 characters long, more than the 1000 allowed"),
        ("position[" + "9" * 900 + "]", "has 900 digits, more than the 18"),
        (".".join(["a"] * 100_000), "is 199999 characters long, more than the 1000 allowed"),
        ("position[0]." + "!" * 900, "is not 'name' or 'name[index]'"),
    ],
)
def test_a_hostile_field_path_is_one_short_line(tmp_path, capsys, field, says):
    from mep_ros.cli import main
    from mep_ros.core.robot_file import RobotFileError, load_robot

    path = robot_file(tmp_path, field)
    t0 = time.monotonic()
    with pytest.raises(RobotFileError):
        load_robot(path)
    took = time.monotonic() - t0
    code = main(["robot", "check", "--offline", str(path)])
    err = capsys.readouterr().err
    assert code == 1 and says in err and len(err.strip().splitlines()) == 1 and len(err) < 600, err[
        :2000
    ]
    assert "features[0]" in err or "field" in err
    assert took < 1.0, took


def test_the_5000_digit_index_as_a_process(tmp_path):
    p = subprocess.run(
        [
            *MEP,
            "robot",
            "check",
            "--offline",
            str(robot_file(tmp_path, "position[" + "9" * 5000 + "]")),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        p.returncode == 1
        and "Traceback" not in p.stderr
        and len(p.stderr.strip().splitlines()) == 1
    ), p.stderr


@pytest.mark.parametrize("command", ["info", "learn", "report", "recover"])
def test_a_bag_path_too_long_for_the_os_is_one_short_line(capsys, command):
    """A 10,000-character bag path (the OS: 'File name too long'): one short line, exit 1, never a
    traceback."""
    from mep_ros.cli import main

    extra = ["--out", "/tmp/x"] if command in ("learn", "recover") else []
    assert main(["bag", command, "/nowhere/" + "x" * 10_000, *extra]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and len(err) < 400 and "File name too long" in err, (
        err[-300:]
    )
