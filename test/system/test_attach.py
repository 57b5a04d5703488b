"""The orchestrator's attach mode, through its public API: nodes started here from
``node_commands``, then an attached ``Session`` (no children of its own) that trains, evaluates,
runs its hooks and writes results.json."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
from pathlib import Path

import pytest

from mep_ros.core.errors import ConfigError
from mep_ros.orchestrator import Options, Session, node_commands

from ..conftest import domain_id
from ..kit.procs import MEP, stop_all

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


def _stop(procs: dict[str, subprocess.Popen]) -> dict[str, int]:
    """SIGINT every node at once (the recorder finishes its bag), SIGKILL after 30 s; the exit
    codes."""
    return dict(zip(procs, stop_all(procs.values(), 30)))


@pytest.mark.long  # CI runs the command-line way of it (the last test of this file)
def test_an_attached_session_trains_and_evaluates_nodes_it_did_not_start(tmp_path, monkeypatch):
    from mep_msgs.srv import ListSkills
    from mep_msgs_py import names
    from mep_ros.bag.reader import Bag

    domain = domain_id()
    # the session's own link joins this domain; monkeypatch puts the test process's environment back
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = tmp_path / "run"
    opts = Options(
        world="mining",
        train_steps=300,
        episodes=2,
        seed=1,
        out=str(out),
        namespace="/mep_attach",
        domain_id=domain,
        plot=False,
        quiet=True,
    )
    cmds = node_commands(opts)
    assert list(cmds) == ["recorder", "world_sim", "skill_server", "goal_executor"]
    assert not out.exists()  # planning creates nothing
    (out / "logs").mkdir(parents=True)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop("ROS_STATIC_PEERS", None)
    procs: dict[str, subprocess.Popen] = {}
    seen: dict[str, object] = {}

    def after_training(
        s: Session,
    ) -> None:  # a hook: the training is done, the nodes answer its calls
        seen["train"] = dict(s.results["train"])
        seen["skills"] = len(s.call(ListSkills, names.SKILL_SERVER_LIST, timeout=10.0).list.skills)

    def after_evaluation(s: Session) -> None:
        s.results["episodes_seen_by_hook"] = len(s.results["episodes"])

    try:
        for name, cmd in cmds.items():
            with open(out / "logs" / f"{name}.log", "wb") as log:
                procs[name] = subprocess.Popen(
                    cmd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
                )
        session = Session(
            opts, attach=True, after_training=after_training, after_evaluation=after_evaluation
        )
        assert session.node_commands() == cmds
        code = session.run()
        logs = "".join(
            f"\n--- {p.name}\n{p.read_text(errors='replace')[-1500:]}"
            for p in (out / "logs").iterdir()
        )
        assert code == 0, logs
        assert session.children == {}  # it started nothing
        running = [n for n, p in procs.items() if p.poll() is None]
        assert running == list(cmds), f"an attached session stops no node: {running}{logs}"
    finally:
        codes = _stop(procs)
    assert codes == dict.fromkeys(cmds, 0), codes
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok" and res["world"] == "mining" and res["namespace"] == "/mep_attach"
    assert res["domain_id"] == domain and res["train"]["steps"] == 300 and len(res["episodes"]) == 2
    assert seen["train"] == res["train"] and seen["skills"] == res["train"]["skills"] > 0
    assert res["episodes_seen_by_hook"] == 2
    assert res["bag"] == str(out / "bag") and res["library"] == str(out / "library.json")
    assert Path(
        res["library"]
    ).is_file()  # saved by the skill server we started, where its command line said
    with Bag(out / "bag") as b:
        seqs = sorted(int(m.seq) for _, m in b.mep("world/transitions"))
    steps = res["train"]["steps"] + sum(e["steps"] for e in res["episodes"])
    assert seqs == list(
        range(1, steps + 1)
    )  # the recorder we started recorded every step of the attached run


def test_an_attached_session_without_nodes_fails_naming_what_is_missing(tmp_path, monkeypatch):
    domain = domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = tmp_path / "run"
    opts = Options(
        train_steps=10,
        episodes=1,
        out=str(out),
        namespace="/mep_nobody",
        domain_id=domain,
        ready_timeout=2.0,
        plot=False,
        quiet=True,
    )
    assert Session(opts, attach=True).run() == 1
    res = json.loads((out / "results.json").read_text())
    assert (
        res["status"] == "failed"
        and "/mep_nobody/world/describe not available after 2 s" in res["failures"][0]
    )


def test_attach_options_that_need_started_nodes_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="--restart: an attached session starts no node"):
        Session(Options(out=str(tmp_path / "a"), restart=True), attach=True)
    lib = tmp_path / "lib.json"
    lib.write_text("{}")
    with pytest.raises(
        ConfigError, match=f"--library {lib}: an attached session starts no skill_server"
    ):
        Session(Options(out=str(tmp_path / "b"), library=str(lib)), attach=True)
    with pytest.raises(ConfigError, match="Options.out must name the run folder"):
        node_commands(Options())


def test_an_attached_session_may_share_its_folder_with_its_nodes_but_not_an_earlier_result(
    tmp_path,
):
    out = tmp_path / "run"
    (out / "logs").mkdir(parents=True)
    (out / "logs" / "world_sim.log").write_text("the nodes write here\n")
    with pytest.raises(ConfigError, match="exists and is not an empty directory"):
        Session(
            Options(out=str(out), quiet=True)
        )  # a session that starts its nodes wants a new folder
    Session(Options(out=str(out), quiet=True), attach=True)
    (out / "results.json").write_text("{}")
    with pytest.raises(ConfigError, match="holds the results.json of an earlier run"):
        Session(Options(out=str(out), quiet=True), attach=True)


def test_mep_attach_prints_the_node_commands_then_drives_the_nodes_started_from_them(tmp_path):
    """The command-line way of the test above: ``mep attach --commands`` lists the nodes, they are
    started from those lines (as on other hosts), and ``mep attach`` with the same options trains,
    evaluates and reports."""
    domain = domain_id()
    out = tmp_path / "run"
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
    )
    env.pop("ROS_STATIC_PEERS", None)
    mep = [
        *MEP,
        "attach",
        "--out",
        str(out),
        "--namespace",
        "/mep_cli",
        "--train-steps",
        "300",
        "--episodes",
        "2",
        "--seed",
        "1",
        "--no-plot",
    ]
    listed = subprocess.run(
        [*mep, "--commands"], env=env, capture_output=True, text=True, timeout=120, check=True
    )
    cmds = dict(line.split(": ", 1) for line in listed.stdout.splitlines())
    assert list(cmds) == ["recorder", "world_sim", "skill_server", "goal_executor"], listed.stdout
    assert not out.exists()  # listing creates nothing
    (out / "logs").mkdir(parents=True)
    procs: dict[str, subprocess.Popen] = {}
    try:
        for name, line in cmds.items():
            with open(out / "logs" / f"{name}.log", "wb") as log:
                procs[name] = subprocess.Popen(
                    shlex.split(line),
                    env=env,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    stdin=subprocess.DEVNULL,
                )
        run = subprocess.run(mep, env=env, capture_output=True, text=True, timeout=300, check=False)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        assert "attached to nodes started elsewhere" in run.stdout
        assert [n for n, p in procs.items() if p.poll() is None] == list(cmds)  # it stopped none
    finally:
        codes = _stop(procs)
    assert codes == dict.fromkeys(cmds, 0), codes
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok" and res["namespace"] == "/mep_cli" and res["domain_id"] == domain
    assert res["train"]["steps"] == 300 and len(res["episodes"]) == 2 and res["train"]["skills"] > 0
    assert (
        out / "library.json"
    ).is_file()  # saved by the skill server started from the listed line


def test_mep_attach_needs_the_run_folder(capsys):
    from mep_ros.cli import main

    with pytest.raises(SystemExit) as e:
        main(["attach", "--commands"])
    assert (
        e.value.code == 2
        and "the following arguments are required: --out" in capsys.readouterr().err
    )
