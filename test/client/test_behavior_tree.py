"""Learned skills in BehaviorTree.CPP trees ticked by real BehaviorTree.CPP against running nodes:
exported trees, Timeout, reactive pre-emption, retries, Parallel, halts from another thread,
repeated runs."""

from __future__ import annotations

import gc
import os
import threading
import time

import pytest

from mep_msgs.msg import Reply
from mep_ros.cli import main as mep
from mep_ros.core.world_file import load_world

from ..conftest import wait_until
from ..kit.skill_system import SkillSystem

bt = pytest.importorskip("behaviortreepy")
pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]

GOAL = {"stone_pickaxe": 1}  # mining: wood, stick, wooden pickaxe, stone, then the stone pickaxe
S, F, IDLE, RUNNING = (
    bt.NodeStatus.SUCCESS,
    bt.NodeStatus.FAILURE,
    bt.NodeStatus.IDLE,
    bt.NodeStatus.RUNNING,
)


@pytest.fixture(scope="module")
def library(mining_1000):
    return mining_1000


@pytest.fixture(scope="module")
def system(library):
    s = SkillSystem(library)
    try:
        yield s
    finally:
        s.close()


def exported_tree(library, tmp_path, goal="stone_pickaxe=1"):
    out = tmp_path / "tree.xml"
    assert (
        mep(
            [
                "library",
                "export",
                str(library),
                "--world",
                "mining",
                "--bt",
                str(out),
                "--goal",
                goal,
            ]
        )
        == 0
    )
    return out.read_text(encoding="utf-8")


def tree_xml(body: str, *subtrees: str) -> str:
    """A hand-written v4 file: the main tree ``body`` (and subtrees ``<BehaviorTree ID=...>...``),
    no TreeNodesModel."""
    return (
        '<root BTCPP_format="4" main_tree_to_execute="Main">'
        f'<BehaviorTree ID="Main">{body}</BehaviorTree>{"".join(subtrees)}</root>'
    )


def os_threads() -> int:
    return len(os.listdir("/proc/self/task"))


def py_threads() -> set[int]:
    return {t.ident for t in threading.enumerate()}


def first_feedback(runner, nodes, timeout=30.0) -> None:
    """Tick until the last started skill has reported a step."""
    end = time.monotonic() + timeout
    while not (nodes.runs and nodes.runs[-1].call.feedbacks >= 1):
        assert runner.tick() == RUNNING and time.monotonic() < end, [
            (r.skill, r.outcome) for r in nodes.runs
        ]


def test_exported_tree_reaches_the_goal(system, library, tmp_path):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    xml = exported_tree(library, tmp_path)
    assert 'BTCPP_format="4"' in xml and "<stone_pickaxe_to_1" in xml and "<TreeNodesModel>" in xml
    system.fresh(0.0)
    nodes = SkillNodes(system.client, tick_wait=0.05)
    runner = load_tree(xml, nodes)
    assert (
        not runner.gil_free
    )  # no Timeout: the binding's own tick (its C++ errors raise RuntimeError)
    mask, want = load_world("mining").goal_masks(GOAL)
    status, ticks, end = RUNNING, 0, time.monotonic() + 120
    while time.monotonic() < end:
        status = runner.tick()
        ticks += 1
        if status != RUNNING and system.state() & mask == want:
            break
        if status == F:  # the retries are spent: a fresh tree starts again
            runner = load_tree(xml, nodes)
    assert status == S, [(r.skill, r.outcome) for r in nodes.runs]
    assert system.state() & mask == want
    assert ticks > 1 and nodes.runs and nodes.runs[-1].skill == "stone_pickaxe_to_1"
    assert all(
        r.result is not None and r.result.success for r in nodes.runs if r.outcome == "succeeded"
    )


def test_halting_the_tree_cancels_the_running_skill_within_one_step(system, library, tmp_path):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    system.fresh(0.4)  # a step takes longer than a cancel takes to arrive, even on a loaded machine
    nodes = SkillNodes(system.client, tick_wait=0.02)
    runner = load_tree(exported_tree(library, tmp_path), nodes)
    first_feedback(runner, nodes)
    run = nodes.runs[-1]
    assert run.call.feedbacks >= 1 and not run.call.done()
    steps_at_halt = run.call.feedbacks
    runner.halt()
    assert run.outcome == "halted" and runner.tick() == IDLE  # a halted runner ticks no more
    result = run.call.result(30.0)
    assert result.cancelled and not result.success and result.reply.code == Reply.CANCELLED
    assert result.steps <= steps_at_halt + 1, (result.steps, steps_at_halt)


def test_a_tree_naming_what_is_not_a_skill_is_refused_in_one_line(system):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree
    from mep_ros.core.errors import ConfigError

    nodes = SkillNodes(system.client)
    with pytest.raises(
        ConfigError, match="BehaviorTree.CPP refused the tree: .*no_such_skill"
    ) as e:
        load_tree(tree_xml("<Sequence><wood_to_1/><no_such_skill/></Sequence>"), nodes)
    assert "\n" not in str(e.value) and len(str(e.value)) < 300
    with pytest.raises(ConfigError, match='expected <root BTCPP_format="4">'):
        load_tree("<root><BehaviorTree ID='M'><wood_to_1/></BehaviorTree></root>", nodes)


def test_timeout_cancels_a_longer_skill_and_the_server_serves_the_next(system):
    """The issue's tree: a Timeout fires from BT.CPP's timer thread while necklace_to_1 runs (13
    steps x 0.1 s)."""
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    def jewel(msec: int) -> str:
        return tree_xml(
            "<Sequence><Fallback><wood_to_1/><AlwaysFailure/></Fallback>"
            '<SubTree ID="Jewel"/></Sequence>',
            f'<BehaviorTree ID="Jewel"><ReactiveSequence><AlwaysSuccess/><Timeout msec="{msec}">'
            "<necklace_to_1/></Timeout></ReactiveSequence></BehaviorTree>",
        )

    system.fresh(0.1)
    gc.collect()
    threads, python_threads = os_threads(), py_threads()
    nodes = SkillNodes(system.client, tick_wait=0.05)
    runner = load_tree(jewel(300), nodes)
    assert runner.gil_free
    t0 = time.monotonic()
    status = runner.run(timeout=30)
    took = time.monotonic() - t0
    assert status == F, [(r.skill, r.outcome) for r in nodes.runs]
    necklace = nodes.runs[-1]
    assert [r.skill for r in nodes.runs] == [
        "wood_to_1",
        "necklace_to_1",
    ] and necklace.outcome == "halted"
    assert took - (necklace.started - t0) < 0.3 + 2.0, took  # FAILURE within 2 s of the timeout
    assert runner.close()  # the cancelled skill's result is in
    assert necklace.result.cancelled and not necklace.result.success, necklace.result
    assert necklace.result.steps < 12, necklace.result.steps
    del runner
    gc.collect()
    assert py_threads() == python_threads
    wait_until(
        lambda: os_threads() <= threads, 5, f"the tree's timer threads gone ({threads} before)"
    )
    # the server then serves the next goal: the same tree with a Timeout of 60 s reaches the
    # necklace
    nodes = SkillNodes(system.client, tick_wait=0.05)
    runner = load_tree(jewel(60000), nodes)
    assert runner.run(timeout=60) == S, [
        (r.skill, r.outcome, r.result and r.result.reply.message) for r in nodes.runs
    ]
    assert nodes.runs[-1].result.success and nodes.runs[-1].skill == "necklace_to_1"
    runner.close()


def test_a_skill_cancelled_before_the_server_accepted_it_stops(system):
    """What a Timeout that fires before the goal's acceptance does (a node's on_halted calls
    cancel()): the cancel is sent once the goal is accepted, not lost."""
    system.fresh(0.4)
    call = system.client.execute_async("necklace_to_1")
    call.cancel()  # no poll yet: the goal's acceptance has not been seen
    result = call.result(30.0)
    assert result.cancelled and result.steps <= 1, result


@pytest.mark.parametrize(
    "control, condition_flips_to, tree_ends",
    [
        (
            "ReactiveSequence",
            F,
            F,
        ),  # the condition no longer holds: the running skill is halted, the sequence fails
        (
            "ReactiveFallback",
            S,
            S,
        ),  # a higher-priority condition now holds: the running skill is halted, it succeeds
    ],
)
def test_reactive_control_preempts_a_running_skill(system, control, condition_flips_to, tree_ends):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    system.fresh(0.4)
    before = F if condition_flips_to == S else S
    now = {"status": before}
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_condition("Holds", lambda node: now["status"])
    nodes = SkillNodes(system.client, tick_wait=0.02)
    runner = load_tree(tree_xml(f"<{control}><Holds/><necklace_to_1/></{control}>"), nodes, factory)
    first_feedback(runner, nodes)
    run = nodes.runs[-1]
    steps = run.call.feedbacks
    now["status"] = condition_flips_to
    assert runner.tick() == tree_ends and run.outcome == "halted"
    assert runner.close()
    assert run.result.cancelled and run.result.steps <= steps + 1, (run.result.steps, steps)


def test_retry_until_successful_reruns_a_failing_skill(system):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    system.fresh(0.0)
    nodes = SkillNodes(
        system.client, budget=1, tick_wait=0.05
    )  # one step: necklace_to_1 cannot succeed
    runner = load_tree(
        tree_xml('<RetryUntilSuccessful num_attempts="3"><necklace_to_1/></RetryUntilSuccessful>'),
        nodes,
    )
    assert runner.run(timeout=30) == F
    assert [(r.skill, r.outcome, r.result.steps, r.result.reply.code) for r in nodes.runs] == [
        ("necklace_to_1", "failed", 1, Reply.FAILED)
    ] * 3
    nodes.budget = 0  # the server's budget: the first attempt succeeds
    assert runner.run(timeout=30) == S and len(nodes.runs) == 4 and nodes.runs[-1].result.success


def test_parallel_skills_on_one_server_one_is_busy(system):
    """One skill server runs one skill at a time: the second goal's result is BUSY (FAILURE); with
    failure_count 1 the Parallel fails and halts the first, which is cancelled."""
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    system.fresh(0.2)
    nodes = SkillNodes(system.client, tick_wait=0.02)
    runner = load_tree(
        tree_xml(
            '<Parallel success_count="2" failure_count="1"><necklace_to_1/><bow_to_1/></Parallel>'
        ),
        nodes,
    )
    assert runner.run(timeout=30) == F
    assert runner.close()
    busy = [r for r in nodes.runs if r.outcome == "failed" and r.result.reply.code == Reply.BUSY]
    halted = [r for r in nodes.runs if r.outcome == "halted" and r.result.cancelled]
    assert len(nodes.runs) == 2 and len(busy) == 1 and len(halted) == 1, [
        (r.skill, r.outcome) for r in nodes.runs
    ]


@pytest.mark.parametrize(
    "body",
    [
        "<Sequence><wood_to_1/><necklace_to_1/></Sequence>",  # ticked through the binding
        # ticked GIL-free
        '<Sequence><wood_to_1/><Timeout msec="60000"><necklace_to_1/></Timeout></Sequence>',
    ],
)
def test_halt_from_another_thread_while_the_tree_ticks(system, body):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    system.fresh(0.2)
    nodes = SkillNodes(system.client, tick_wait=0.05)
    runner = load_tree(tree_xml(body), nodes)
    halted_at, done = [], threading.Event()

    def supervisor() -> None:  # halts the tree once necklace_to_1 has taken a step
        end = time.monotonic() + 30
        while not done.is_set() and time.monotonic() < end:
            if len(nodes.runs) == 2 and nodes.runs[-1].call.feedbacks >= 1:
                halted_at.append(time.monotonic())
                runner.halt()
                return
            time.sleep(0.02)

    th = threading.Thread(target=supervisor)
    th.start()
    status = runner.run(timeout=60)
    done.set()
    th.join(10)
    assert halted_at, (
        status,
        [(r.skill, r.outcome, r.result and r.result.reply.message) for r in nodes.runs],
    )
    assert not th.is_alive() and status == IDLE and runner.halted
    assert time.monotonic() - halted_at[0] < 2.0
    necklace = nodes.runs[-1]
    assert necklace.skill == "necklace_to_1" and necklace.outcome == "halted"
    assert runner.close() and necklace.result.cancelled


def test_halt_from_another_thread_during_a_delay(system):
    """A Delay waiting on its timer thread, halted by a supervisor: the tree stops, its skill never
    starts."""
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    nodes = SkillNodes(system.client, tick_wait=0.05)
    runner = load_tree(tree_xml('<Delay delay_msec="60000"><wood_to_1/></Delay>'), nodes)
    supervisor = threading.Timer(0.2, runner.halt)
    supervisor.start()
    t0 = time.monotonic()
    assert runner.run(timeout=30) == IDLE and runner.halted and not nodes.runs
    assert time.monotonic() - t0 < 2.0
    supervisor.join(5)
    runner.close()


def test_the_same_tree_run_20_times_leaves_no_thread_or_memory_behind(system):
    from mep_ros.client.behavior_tree import SkillNodes, load_tree

    system.fresh(0.0)
    nodes = SkillNodes(system.client, tick_wait=0.05)
    runner = load_tree(
        tree_xml(
            '<Sequence><Delay delay_msec="10"><AlwaysSuccess/></Delay>'
            '<Timeout msec="5000"><wood_to_1/></Timeout></Sequence>'
        ),
        nodes,
    )
    assert runner.run(timeout=30) == S  # warm-up: the first run gets the wood
    gc.collect()
    threads, python_threads, rss = os_threads(), py_threads(), rss_kib()
    for _ in range(20):
        assert runner.run(timeout=30) == S
    gc.collect()
    grown = rss_kib() - rss
    assert py_threads() == python_threads
    wait_until(lambda: os_threads() <= threads, 5, f"no more OS threads than the {threads} before")
    assert len(nodes.runs) == 21 and all(r.result.success for r in nodes.runs)
    assert grown < 4096, f"RSS grew {grown} KiB over 20 runs"
    runner.close()


def rss_kib() -> int:
    with open("/proc/self/status", encoding="ascii") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
