"""The mep system across simulated hosts: world_sim on A, skill_server on B, goal_executor +
recorder + driver on C.

Each node gets the command line ``mep run`` would give it (``mep_ros.orchestrator.node_commands``);
the driver on C is the orchestrator's own session attached to them (drive.py). The result must equal
a one-host ``mep run`` with the same seeds, and the bag on C must hold every transition (seqs 1..N,
none twice). Faults: B's cable pulled for 5 s during training and during a (slowed) skill execution;
5 % loss.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import pytest

from ...conftest import domain_id, wait_until
from ...kit.procs import MEP
from .conftest import REPO
from .system_runs import (
    EPISODES,
    SEED,
    TRAIN,
    WORLD,
    check_transitions,
    comparable,
    run_on_hosts,
    step_gaps,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]


@pytest.fixture(scope="module")
def one_host(tmp_path_factory):
    """The reference: ``mep run`` with every node on this host (loopback, LOCALHOST discovery)."""
    out = tmp_path_factory.mktemp("onehost") / "r"
    env = dict(
        os.environ,
        PYTHONPATH=str(REPO),
        ROS_DOMAIN_ID=str(domain_id()),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    env.pop("ROS_STATIC_PEERS", None)
    p = subprocess.run(
        [
            *MEP,
            "run",
            "--world",
            WORLD,
            "--train-steps",
            str(TRAIN),
            "--episodes",
            str(EPISODES),
            "--seed",
            str(SEED),
            "--out",
            str(out),
            "--no-plot",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return json.loads((out / "results.json").read_text())


@pytest.mark.parametrize(
    "discovery", ["SUBNET", pytest.param("STATIC_PEERS", marks=pytest.mark.long)]
)
def test_train_and_evaluate_across_three_hosts(hosts, tmp_path, one_host, discovery):
    net = hosts(("A", "B", "C"))
    if discovery == "SUBNET":
        res, bag = run_on_hosts(net, tmp_path, "SUBNET")
    else:  # LOCALHOST range, every host lists the other two
        peers = {
            h: ";".join(net.addr(o) for o in ("A", "B", "C") if o != h) for h in ("A", "B", "C")
        }
        res, bag = run_on_hosts(net, tmp_path, "LOCALHOST", peers)
    assert res["status"] == "ok"
    assert comparable(res) == comparable(one_host)
    print(
        f"\n{discovery}: success {res['successes']}/{EPISODES}, training {res['train']['seconds']} "
        "s "
        f"(one host {one_host['train']['seconds']} s)"
    )
    check_transitions(bag, res)
    assert res["observations"] == 0  # a healthy link: every step's reply came back


@pytest.mark.long
def test_link_cut_during_training(hosts, tmp_path):
    """B's bridge port down for 5 s while it trains: the step fails with a reason, training resumes,
    nothing lost."""
    net = hosts(("A", "B", "C"))
    steps = 8000  # ~20 s of training: the 5 s cut falls inside it
    cut = {}

    def pull_the_cable(drive_log: Path) -> None:
        wait_until(
            lambda: drive_log.exists() and "training:" in drive_log.read_text(errors="replace"),
            300,
            "training under way",
            step=0.1,
        )
        net.link("B", up=False)
        cut["down"] = time.monotonic()
        time.sleep(5.0)  # the outage itself (a fixed 5 s), not a wait for a condition
        net.link("B", up=True)
        cut["up"] = time.monotonic()

    res, bag = run_on_hosts(
        net,
        tmp_path,
        "SUBNET",
        during=pull_the_cable,
        train_steps=steps,
        episodes=2,
        params=["skill_server:act_timeout:=2.0"],
    )
    assert res["status"] == "ok" and res["train"]["steps"] == steps
    log = (tmp_path / "nodes" / "logs" / "skill_server.log").read_text(errors="replace")
    failed = [ln for ln in log.splitlines() if "training step failed:" in ln]
    # reported, with the reason: the world service the step was waiting on (a step, or the reset
    # every 60 steps)
    assert failed and ("world/act" in failed[0] or "world/reset" in failed[0]), log[-3000:]
    print(
        f"\nlink down {cut['up'] - cut['down']:.1f} s; skill_server: {failed[0][-160:]}; "
        f"learned from the topic {res['observations']} transitions whose reply was lost; "
        f"training {res['train']['seconds']} s"
    )
    check_transitions(bag, res)


def test_link_cut_during_skill_execution(hosts, tmp_path):
    """B's bridge port down for 5 s inside a skill execution: it fails promptly with the reason, the
    next succeeds.

    The execution is made long on purpose (world_sim's ``step_delay`` 0.5 s: a slow robot) and the
    cable is pulled at its first feedback, so the cut lands inside it every run. The driver on C
    loses B too: the execution's result reaches it once the link is back.
    """
    from mep_msgs.msg import Reply

    net = hosts(("A", "B", "C"))
    delay, act_timeout = (
        0.5,
        3.0,
    )  # the failure still falls inside the outage; a slow repair after it is tolerated
    cut = {}

    def pull_the_cable(drive_log: Path) -> None:
        wait_until(
            lambda: (
                drive_log.exists()
                and "slow execution feedback:" in drive_log.read_text(errors="replace")
            ),
            300,
            "the slow execution under way",
            step=0.1,
        )
        net.link("B", up=False)
        cut["down"] = time.monotonic()
        time.sleep(5.0)  # the outage itself (a fixed 5 s), not a wait for a condition
        net.link("B", up=True)
        cut["up"] = time.monotonic()

    res, bag = run_on_hosts(
        net,
        tmp_path,
        "SUBNET",
        during=pull_the_cable,
        episodes=2,
        driver_args=("--slow-execution", str(delay)),
        params=[f"skill_server:act_timeout:={act_timeout}"],
    )
    assert res["status"] == "ok", res
    ex = {
        x["phase"]: x for x in res["executions"]
    }  # "probe": the last probe, that of the chosen skill
    probe, slow, after = ex["probe"], ex["slow"], ex["after"]
    assert slow["skill"] == probe["skill"] == after["skill"]
    # the interrupted execution: reported failed with the reason, steps that ran counted
    assert slow["outcome"] == "result", slow  # the client got the result once the link was back
    assert slow["code"] == Reply.WORLD_ERROR and "world/act" in slow["message"], slow
    assert 1 <= slow["steps"] < probe["steps"], (
        slow
    )  # stopped where the cut landed, inside the skill
    # promptly: one act_timeout after the last step that answered (not outage_timeout, not the
    # link's return)
    assert slow["seconds"] < slow["steps"] * delay + act_timeout + 1.0, slow
    log = (tmp_path / "nodes" / "logs" / "skill_server.log").read_text(errors="replace")
    failed = [ln for ln in log.splitlines() if "execution failed:" in ln]
    assert len(failed) == 1 and "world/act" in failed[0], log[-3000:]
    # service resumed by itself: the same skill at full speed, nothing restarted (no node ended:
    # run_on_hosts)
    assert after["outcome"] == "result" and after["code"] == Reply.OK and after["success"], after
    assert not any(
        "WORLD_ERROR" in e["message"] or "world/act" in e["message"] for e in res["episodes"]
    )
    print(
        f"\nlink down {cut['up'] - cut['down']:.1f} s inside a {delay} s/step execution of "
        f"{slow['skill']}: "
        f"{slow['steps']} steps, failed after {slow['seconds']} s on the server "
        f"({slow['message'][-120:]}), "
        f"result at the client after {slow['wall']} s; next execution: code {after['code']}, "
        f"success {after['success']}, {after['steps']} steps in {after['seconds']} s; learned from "
        "the topic "
        f"{res['observations']} transitions whose reply was lost"
    )
    check_transitions(bag, res)


@pytest.mark.parametrize("profile", [False, True], ids=["default", "lossy_links"])
@pytest.mark.long
def test_training_under_5_percent_loss(hosts, need_nft, tmp_path, profile):
    """Every host drops 5 % of what it sends: training completes; with lossy_links.xml a step's p99
    is < 0.5 s."""
    net = hosts(("A", "B", "C"))
    for h in ("A", "B", "C"):
        net.loss(h, 5)
    extra = (
        {"FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "dds" / "lossy_links.xml")}
        if profile
        else {}
    )
    steps = (
        1500 if profile else 100
    )  # default DDS: 0.3-1 s a step on average (docs/fleet.md), keep CI short
    res, bag = run_on_hosts(
        net,
        tmp_path,
        "SUBNET",
        train_steps=steps,
        episodes=2,
        extra_env=extra,
        params=["skill_server:act_timeout:=10.0"],
        tolerate_slow_exit=not profile,
    )
    assert res["status"] == "ok" and res["train"]["steps"] == steps
    # an evaluation episode whose execute reply was lost counts 0 steps the server did take: check
    # the bag only
    check_transitions(bag, res, learned=False, tail=0 if profile else 20)
    gaps = sorted(step_gaps(bag, 1, steps))
    p99 = gaps[int(0.99 * (len(gaps) - 1))]
    print(
        f"\n5 % loss each way, {'lossy_links.xml' if profile else 'default DDS'}: {steps} training "
        "steps in "
        f"{res['train']['seconds']} s, step p50 {1000 * gaps[len(gaps) // 2]:.1f} ms p99 "
        f"{1000 * p99:.0f} ms "
        f"max {1000 * gaps[-1]:.0f} ms, {sum(g > 0.5 for g in gaps)} steps > 0.5 s"
    )
    if profile:
        assert p99 < 0.5
