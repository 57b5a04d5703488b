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
import sys
import time
from pathlib import Path
from typing import Any, Callable

import pytest

from ...conftest import domain_id, wait_until
from ...kit.procs import MEP
from .conftest import REPO, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

DOMAIN = domain_id()
WORLD, TRAIN, EPISODES, SEED = "mining", 1500, 3, 3
PLACEMENT = {"world_sim": "A", "skill_server": "B", "goal_executor": "C", "recorder": "C"}


def _opts(out: Path, **kw) -> dict:
    return {
        "world": WORLD,
        "train_steps": TRAIN,
        "episodes": EPISODES,
        "seed": SEED,
        "namespace": "/mep",
        "out": str(out),
        "plot": False,
        **kw,
    }


def _comparable(res: dict) -> dict:
    return {
        "train_steps": res["train"]["steps"],
        "arms": res["train"]["arms"],
        "skills": res["train"]["skills"],
        "episodes": [
            (e["success"], e["steps"], e["skill_calls"], e["skills"]) for e in res["episodes"]
        ],
    }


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


def _run_on_hosts(
    net,
    tmp_path: Path,
    discovery: str,
    peers: dict[str, str] | None = None,
    during: Callable[[Path], None] | None = None,
    extra_env: dict[str, str] | None = None,
    driver_args: tuple[str, ...] = (),
    tolerate_slow_exit: bool = False,
    **opts: Any,
) -> tuple[dict, Path]:
    """Nodes placed as :data:`PLACEMENT`, the driver on C; ``during(drive_log)`` runs while it
    drives.

    ``tolerate_slow_exit``: a node still exiting 30 s after SIGINT is killed and reported, not a
    failure (under 5 % loss with default DDS a skill server that had saved its library once took
    longer to finish exiting; what the test checks was done by then).
    """
    from mep_ros.orchestrator import Options, node_commands

    nodes_dir = (
        tmp_path / "nodes"
    )  # the nodes' library, bag and logs, and the driver's results.json
    (nodes_dir / "logs").mkdir(parents=True)
    cmds = node_commands(Options(**_opts(nodes_dir, **opts)))
    assert set(cmds) == set(PLACEMENT), cmds
    for name, host in PLACEMENT.items():
        env = ros_env(DOMAIN, discovery, peers.get(host) if peers else None, **(extra_env or {}))
        net.spawn(host, cmds[name], env=env, log=nodes_dir / "logs" / f"{name}.log")
    env = ros_env(DOMAIN, discovery, peers.get("C") if peers else None, **(extra_env or {}))
    driver = net.spawn(
        "C",
        [
            sys.executable,
            str(Path(__file__).with_name("drive.py")),
            *driver_args,
            json.dumps(_opts(nodes_dir, **opts)),
        ],
        env=env,
        log=tmp_path / "drive.log",
    )
    if during is not None:
        during(tmp_path / "drive.log")
    try:
        rc = driver.wait(timeout=700)
    except subprocess.TimeoutExpired:
        pytest.fail("driver did not finish:\n" + (tmp_path / "drive.log").read_text()[-3000:])
    log = (tmp_path / "drive.log").read_text(errors="replace")
    assert rc == 0, log[-3000:] + _logs(nodes_dir)
    crashed = [p.args[-1] for p in net.procs if p is not driver and p.poll() is not None]
    assert not crashed, f"nodes ended during the run: {crashed}" + _logs(nodes_dir)
    for p in net.procs:  # stop the nodes (SIGINT, as mep run does: the recorder finishes its bag)
        if p is not driver and p.poll() is None:
            p.send_signal(2)
    stuck = []
    for p in net.procs:  # then SIGKILL after 30 s, as mep run escalates (its timeouts are shorter)
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            stuck.append(
                next(
                    (n for n, c in cmds.items() if list(p.args[-len(c) :]) == list(c)),
                    str(p.args[-1]),
                )
            )
            p.kill()
            p.wait(timeout=10)
    if stuck and not tolerate_slow_exit:
        pytest.fail(f"nodes did not exit within 30 s of SIGINT: {stuck}" + _logs(nodes_dir))
    if stuck:
        print(f"\n(killed after 30 s: {stuck} did not finish exiting; lossy link, default DDS)")
    res = json.loads((nodes_dir / "results.json").read_text())
    assert res["bag"] == str(nodes_dir / "bag") and res["library"] == str(
        nodes_dir / "library.json"
    ), res
    return res, nodes_dir / "bag"


def _logs(d: Path) -> str:
    return "".join(
        f"\n--- {p.name}\n{p.read_text(errors='replace')[-1500:]}"
        for p in sorted((d / "logs").glob("*"))
    )


def _check_transitions(bag: Path, res: dict, learned: bool = True, tail: int = 0) -> None:
    """The bag holds every transition once (seqs 1..N); the server learned each once (own steps +
    from the topic).

    ``tail``: up to that many of the last transitions may still have been in flight when the nodes
    were stopped (default DDS under loss resends after 3 s; delivery is in order, so only the tail
    can miss).
    """
    from mep_ros.bag.reader import Bag

    with Bag(bag) as b:
        seqs = [int(m.seq) for _, m in b.mep("world/transitions")]
    n = res["world_seq"]
    assert sorted(seqs) == list(range(1, len(seqs) + 1)) and n - tail <= len(seqs) <= n, (
        len(seqs),
        n,
    )
    if not learned:
        return
    own = (
        res["train"]["steps"]
        + sum(e["steps"] for e in res["episodes"])
        + sum(x["steps"] for x in res.get("executions", ()))
    )  # drive.py --slow-execution's own executions
    assert own + res["observations"] == res["world_seq"], (
        own,
        res["observations"],
        res["world_seq"],
    )


@pytest.mark.parametrize("discovery", ["SUBNET", "STATIC_PEERS"])
def test_train_and_evaluate_across_three_hosts(hosts, tmp_path, one_host, discovery):
    net = hosts(("A", "B", "C"))
    if discovery == "SUBNET":
        res, bag = _run_on_hosts(net, tmp_path, "SUBNET")
    else:  # LOCALHOST range, every host lists the other two
        peers = {
            h: ";".join(net.addr(o) for o in ("A", "B", "C") if o != h) for h in ("A", "B", "C")
        }
        res, bag = _run_on_hosts(net, tmp_path, "LOCALHOST", peers)
    assert res["status"] == "ok"
    assert _comparable(res) == _comparable(one_host)
    print(
        f"\n{discovery}: success {res['successes']}/{EPISODES}, training {res['train']['seconds']} "
        "s "
        f"(one host {one_host['train']['seconds']} s)"
    )
    _check_transitions(bag, res)
    assert res["observations"] == 0  # a healthy link: every step's reply came back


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

    res, bag = _run_on_hosts(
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
    _check_transitions(bag, res)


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

    res, bag = _run_on_hosts(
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
    # _run_on_hosts)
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
    _check_transitions(bag, res)


def _step_gaps(bag: Path, first: int, last: int) -> list[float]:
    """Seconds between consecutive transitions ``first..last`` (world stamps): one primitive step
    each."""
    from mep_ros.bag.reader import Bag

    with Bag(bag) as b:
        t = {
            int(m.seq): m.stamp.sec + m.stamp.nanosec * 1e-9 for _, m in b.mep("world/transitions")
        }
    return [t[s + 1] - t[s] for s in range(first, last) if s in t and s + 1 in t]


@pytest.mark.parametrize("profile", [False, True], ids=["default", "lossy_links"])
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
    res, bag = _run_on_hosts(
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
    _check_transitions(bag, res, learned=False, tail=0 if profile else 20)
    gaps = sorted(_step_gaps(bag, 1, steps))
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
