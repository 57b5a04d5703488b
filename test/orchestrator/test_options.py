"""``mep run`` options: every valid ``ROS_DOMAIN_ID`` is honoured or refused with the reason; a bad
``--out`` is one line."""

from __future__ import annotations

import os
import subprocess

import pytest

from mep_ros.cli import build_parser
from mep_ros.cli.options import options_from_args, out_dir
from mep_ros.core.errors import ConfigError
from mep_ros.orchestrator import MAX_DOMAIN_ID, Options, Session, pick_domain_id

from ..kit.paths import REPO
from ..kit.procs import MEP


def test_max_domain_id_is_the_last_one_whose_rtps_ports_fit_in_16_bits():
    def highest_port(
        domain: int, participant: int
    ) -> int:  # RTPS: 7400 + 250 * domain + d (d <= 11) + 2 * id
        return 7400 + 250 * domain + 11 + 2 * participant

    assert MAX_DOMAIN_ID == 232
    assert highest_port(232, 62) == 65535 and highest_port(233, 0) > 65535


@pytest.mark.parametrize("value", ["0", "7", "101", "102", "201", "214", "215", "232"])
def test_every_valid_ros_domain_id_is_honoured(monkeypatch, value):
    monkeypatch.setenv("ROS_DOMAIN_ID", value)
    assert pick_domain_id() == int(value)


@pytest.mark.parametrize(
    "value", ["233", "300", "65536", "-1", "abc", " 5", "0x10", "1e2", "\u0663"]
)
def test_invalid_ros_domain_id_is_refused_naming_it(monkeypatch, value):
    monkeypatch.setenv("ROS_DOMAIN_ID", value)
    with pytest.raises(ConfigError, match=r"^ROS_DOMAIN_ID=.*: expected an integer 0\.\.232"):
        pick_domain_id()


def test_unset_or_empty_domain_id_is_picked_from_the_pid(monkeypatch):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert pick_domain_id() == 10 + os.getpid() % 90
    monkeypatch.setenv("ROS_DOMAIN_ID", "")
    assert pick_domain_id() == 10 + os.getpid() % 90


def test_the_run_uses_the_domain_it_was_given(monkeypatch, tmp_path):
    monkeypatch.setenv("ROS_DOMAIN_ID", "201")
    o = Session(Options(out=str(tmp_path / "run"), quiet=True))
    assert o.domain == 201 and o.env["ROS_DOMAIN_ID"] == "201"
    args = build_parser().parse_args(["run", "--domain-id", "232", "--out", str(tmp_path / "b")])
    assert options_from_args(args).domain_id == 232
    with pytest.raises(ConfigError, match=r"--domain-id 233: expected 0\.\.232"):
        options_from_args(build_parser().parse_args(["run", "--domain-id", "233"]))


def _parse_error(capsys, out: str) -> str:
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(["run", "--out", out])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err.strip().splitlines()[-1]


def test_out_that_is_a_file_is_a_usage_error(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    assert (
        _parse_error(capsys, str(f))
        == f"mep run: error: argument --out: {f}: exists and is not a directory"
    )
    assert (
        _parse_error(capsys, str(f / "sub"))
        == f"mep run: error: argument --out: {f / 'sub'}: {f} is not a directory"
    )


def test_out_in_proc_or_not_empty_is_a_usage_error(capsys, tmp_path):
    line = _parse_error(capsys, "/proc/x")
    assert line.startswith(
        "mep run: error: argument --out: /proc/x: cannot create a directory in /proc: "
    )
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "f").write_text("x")
    assert _parse_error(capsys, str(tmp_path / "full")).endswith(
        f"{tmp_path / 'full'}: exists and is not empty"
    )


def test_good_out_is_accepted_and_nothing_is_left_behind(tmp_path):
    target = tmp_path / "a" / "b"
    assert build_parser().parse_args(["run", "--out", str(target)]).out == str(target)
    assert out_dir(str(tmp_path)) == str(tmp_path)  # an existing empty folder
    assert list(tmp_path.iterdir()) == []  # the probe folder was removed, nothing created


def test_mep_run_out_file_exits_2_with_one_line(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.run(
        [*MEP, "run", "--out", str(f)],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert (
        p.stderr.strip().splitlines()[-1]
        == f"mep run: error: argument --out: {f}: exists and is not a directory"
    )


def test_train_steps_auto_means_until_learned_with_a_cap(tmp_path):
    args = build_parser().parse_args(["run", "--train-steps", "auto", "--out", str(tmp_path / "a")])
    o = options_from_args(args)
    assert o.until_learned and o.train_steps == 5000
    o = options_from_args(
        build_parser().parse_args(
            ["serve", "--train-steps", "auto:800", "--out", str(tmp_path / "b")]
        )
    )
    assert o.until_learned and o.train_steps == 800
    o = options_from_args(
        build_parser().parse_args(["run", "--train-steps", "300", "--out", str(tmp_path / "c")])
    )
    assert not o.until_learned and o.train_steps == 300
    # the skill server is told
    s = Session(Options(out=str(tmp_path / "d"), quiet=True, until_learned=True, train_steps=900))
    assert "until_learned:=true" in s.node_commands()["skill_server"]
    plain = Session(Options(out=str(tmp_path / "e"), quiet=True))
    assert "until_learned:=true" not in plain.node_commands()["skill_server"]


@pytest.mark.parametrize("value", ["autox", "auto:0", "-3", "many"])
def test_a_bad_train_steps_is_one_line_naming_it(capsys, value):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--train-steps", value])
    assert "--train-steps" in capsys.readouterr().err


def test_a_session_reads_its_options_and_never_changes_them(tmp_path):
    """The robot's name is the session's world; the caller's Options stay as given (and cannot be
    changed)."""
    import dataclasses

    from mep_ros.core.robot_file import load_robot

    robot = REPO / "config" / "robots" / "tabletop.yaml"
    opts = Options(robot=str(robot), out=str(tmp_path / "r"), quiet=True)
    s = Session(opts)
    assert s.world == load_robot(robot).name != "mining" and opts.world == "mining"
    assert list(s.node_commands()) == [
        "recorder",
        "robot",
        "robot_bridge",
        "skill_server",
        "goal_executor",
    ]
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.world = "x"  # type: ignore[misc]
