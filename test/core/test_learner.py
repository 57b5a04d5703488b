"""Tests of the MEP learner's mechanisms on tiny, hand-checkable worlds."""

from __future__ import annotations

import json
import math

import pytest

from mep_ros.core.errors import ConfigError, UnknownNameError
from mep_ros.core.learner import (
    MepAgent,
    MepConfig,
    ucb_score,
)
from mep_ros.core.learner.skills import skill_element
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

from ..kit.worlds import chain_world


def iface(n: int = 3) -> WorldInterface:
    return WorldInterface.of(chain_world(n=n))


# --------------------------------------------------------------------------- config
def test_config_validates_and_round_trips():
    c = MepConfig(gamma=0.3)
    assert MepConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ConfigError, match="epsilon"):
        MepConfig(epsilon=1.5)
    with pytest.raises(ConfigError, match="success_model"):
        MepConfig(success_model="forest")
    with pytest.raises(ConfigError, match="bogus"):
        MepConfig.from_dict({"bogus": 1})


# --------------------------------------------------------------------------- skills and names
def test_initial_skills_and_names():
    ag = MepAgent(iface(), MepConfig.paper(), 0)
    assert ag.skill_names() == ["f0_to_1", "f1_to_1", "f2_to_1"]
    assert ag.skill_for("f1", 1) == "f1_to_1"
    sk = ag.skills[(1, 1)]
    assert list(sk.arms) == [(1,)]
    with pytest.raises(UnknownNameError):
        ag.effect_of("nope_to_1")


# --------------------------------------------------------------------------- arm creation
def test_arm_creation_from_a_known_trace():
    """Trace a0 (f0 appears), a1 (f1 appears): windows ending at a1 give arms (a1) and (a0, a1) for
    f1."""
    ag = MepAgent(iface(), MepConfig.paper(), 0)
    ag.observe(0b000, 0, 0b001)
    ag.observe(0b001, 1, 0b011)
    f1 = ag.skills[(1, 1)]
    assert set(f1.arms) == {(1,), (0, 1)}
    assert (f1.arms[(0, 1)].n_t, f1.arms[(0, 1)].n_s) == (1, 1)
    assert f1.arms[(0, 1)].states == [0b000]  # the window's start state
    # (a0, a1) is not an arm of f0: f0 appeared after a0, not after the window's last element
    assert set(ag.skills[(0, 1)].arms) == {(0,)}


def test_side_effects_and_new_skills():
    """An unexpected effect (here a noise-like flip of f2 to 1 after a0) makes a new arm of that
    skill."""
    ag = MepAgent(iface(), MepConfig.paper(), 0)
    ag.observe(0b000, 0, 0b101)  # f0 and f2 appear together
    assert (0,) in ag.skills[(2, 1)].arms
    ag.observe(0b101, 1, 0b001)  # f1 does not appear, f2 goes to 0: a new skill f2_to_0
    assert "f2_to_0" in ag.skill_names()
    assert set(ag.skills[(2, 0)].arms) == {(1,)}


def test_trim_tail_off_keeps_tails():
    ag = MepAgent(iface(), MepConfig.paper().replace(trim_tail=False, skip_noops=False), 0)
    ag.observe(0b000, 0, 0b001)
    ag.observe(0b001, 2, 0b001)  # a2 fails
    assert (0, 2) in ag.skills[(0, 1)].arms  # the useless tail a2 is kept without trimming
    ag2 = MepAgent(iface(), MepConfig.paper(), 0)
    ag2.observe(0b000, 0, 0b001)
    ag2.observe(0b001, 2, 0b001)
    assert (0, 2) not in ag2.skills[(0, 1)].arms


def test_deduplication_accumulates_statistics():
    ag = MepAgent(iface(), MepConfig.paper(), 0)
    for _ in range(3):  # each pass starts where the last did not end: observe starts a new trace
        ag.observe(0b000, 0, 0b001)
        ag.observe(0b001, 1, 0b011)
        ag.observe(0b011, 2, 0b111)
    f2 = ag.skills[(2, 1)]
    assert set(f2.arms) == {(2,), (1, 2), (0, 1, 2)}
    st = f2.arms[(0, 1, 2)]
    assert (st.n_t, st.n_s, len(st.states)) == (3, 3, 3)


def test_max_arm_length_caps_windows():
    ag = MepAgent(iface(5), MepConfig.paper().replace(max_arm_length=2), 0)
    s = 0
    for i in range(5):
        s2 = s | (1 << i)
        ag.observe(s, i, s2)
        s = s2
    assert max(len(a) for a in ag.skills[(4, 1)].arms) == 2


def test_max_arms_evicts_lowest_ucb():
    ag = MepAgent(iface(), MepConfig.paper().replace(max_arms=3), 0)
    sk = ag.skills[(2, 1)]
    ag.arms.add_arm(sk, (0, 2), 0, False, initial=False)  # a failure: lowest UCB
    ag.arms.add_arm(sk, (1, 2), 0, True, initial=False)
    assert len(sk.arms) == 3
    ag.arms.add_arm(sk, (0, 1, 2), 0, True, initial=False)
    assert len(sk.arms) == 3
    assert (0, 2) not in sk.arms and (0, 2) in sk.retired
    assert (2,) in sk.arms  # the initial arm is kept


# --------------------------------------------------------------------------- retirement
def test_retirement_after_min_tries():
    ag = MepAgent(
        iface(), MepConfig.paper().replace(min_tries=3, delta=0.1, success_model="beta"), 0
    )
    sk = ag.skills[(2, 1)]
    ag.arms.add_arm(sk, (0, 2), 0, None, initial=False)
    events = []
    ag.add_listener(events.append)
    for k in range(20):
        ag.arms.update(sk, (0, 2), 0, False)
        if (0, 2) not in sk.arms:
            break
    # counts fallback (0 + 1) / (n + 2) < 0.1 first at n = 9 failures
    assert k + 1 == 9
    assert (0, 2) in sk.retired
    assert events[-1]["event"] == "arm_retired" and events[-1]["arm"] == ["a0", "a2"]
    # the initial arm is never retired
    for _ in range(20):
        ag.arms.update(sk, (2,), 0, False)
    assert (2,) in sk.arms


# --------------------------------------------------------------------------- UCB
def test_ucb_score_hand_computed():
    # p=0.8, n_s=3, n_t=4, length 2, total 10, gamma 0.5:
    # 0.8 * 3 / (2 * 4) = 0.3 ; 0.5 * sqrt(ln 10 / 4) = 0.5 * sqrt(0.575646...) = 0.379357...
    assert ucb_score(0.8, 3, 4, 2, 10, 0.5) == pytest.approx(
        0.3 + 0.5 * math.sqrt(math.log(10) / 4)
    )
    assert ucb_score(0.8, 3, 4, 2, 10, 0.5) == pytest.approx(0.679357, abs=1e-6)
    assert ucb_score(0.5, 0, 0, 1, 10, 0.5) == math.inf
    assert ucb_score(1.0, 1, 1, 1, 1, 2.0) == 1.0  # ln(1) = 0: no bonus


def test_selection_untried_first_shortest_first():
    ag = MepAgent(iface(), MepConfig.paper().replace(epsilon=0.0), 0)
    sk = ag.skills[(2, 1)]
    ag.arms.add_arm(sk, (0, 1, 2), 0, None, initial=False)
    ag.arms.add_arm(sk, (1, 2), 0, None, initial=False)
    sk.arms[(2,)].n_t = 5
    sk.arms[(2,)].n_s = 5
    assert ag.propose("f2_to_1", 0).arm == [
        "a1",
        "a2",
    ]  # untried before tried, the shortest untried first


def test_greedy_prefers_best_exploitation_score():
    ag = MepAgent(iface(), MepConfig.paper().replace(epsilon=0.0, success_model="beta"), 0)
    sk = ag.skills[(2, 1)]
    ag.arms.add_arm(sk, (1, 2), 0, None, initial=False)
    for _ in range(4):
        ag.arms.update(sk, (1, 2), 0, True)
        ag.arms.update(sk, (2,), 0, False)
    assert ag.propose("f2_to_1", 0, greedy=True).arm == ["a1", "a2"]


# --------------------------------------------------------------------------- refinement
def test_refinement_prunes_a_proper_subset():
    w = chain_world()
    port = LocalPort(w)
    ag = MepAgent(port.interface, MepConfig.paper().replace(epsilon=1.0), 3)
    sk = ag.skills[(2, 1)]
    sk.arms.clear()
    ag.arms.add_arm(sk, (0, 1, 2), 0, True, initial=False)
    events = []
    ag.add_listener(events.append)
    ch = ag.selector.select(sk, 0, False, [])
    assert ch.parent == (0, 1, 2) and ch.new
    arm = ch.arm
    assert 1 <= len(arm) < 3
    it = iter((0, 1, 2))
    assert all(e in it for e in arm)  # a subsequence, order kept
    assert arm not in sk.arms  # select decides only; execute adds it
    res = ag.execute("f2_to_1", port, 10)
    assert tuple(res.arm) == tuple(ag.arm_names(arm))
    assert arm in sk.arms and sk.arms[arm].n_t == 1  # added with empty statistics, then run once
    assert any(e["event"] == "arm_refined" for e in events)


# --------------------------------------------------------------------------- guards
def test_self_recursion_guard_and_depth_cap():
    w = chain_world()
    port = LocalPort(w)
    ag = MepAgent(port.interface, MepConfig.paper().replace(epsilon=0.0), 0)
    sk = ag.skills[(1, 1)]
    sk.arms.clear()
    # f1's only arm refers to itself: the element is skipped, nothing runs, the arm fails
    ag.arms.add_arm(sk, (skill_element((1, 1)),), 0, None, initial=False)
    res = ag.execute("f1_to_1", port, 10)
    assert not res.success and res.steps == 0
    # depth cap 1: nested skills are never entered
    ag2 = MepAgent(port.interface, MepConfig.paper().replace(epsilon=0.0, max_depth=1), 0)
    sk2 = ag2.skills[(1, 1)]
    sk2.arms.clear()
    ag2.arms.add_arm(sk2, (skill_element((0, 1)), 1), 0, None, initial=False)
    w.reset()
    res2 = ag2.execute("f1_to_1", port, 10)
    assert res2.steps == 1 and not res2.success  # only a1 ran, and it failed (f0 missing)


def test_execute_budget_cancel_and_early_stop():
    w = chain_world()
    port = LocalPort(w)
    ag = MepAgent(port.interface, MepConfig.paper().replace(epsilon=0.0), 0)
    sk = ag.skills[(1, 1)]
    sk.arms.clear()
    ag.arms.add_arm(sk, (0, 1, 2, 2), 0, None, initial=False)
    res = ag.execute("f1_to_1", port, 10)
    assert res.success and res.steps == 2  # early stop after a1
    assert res.arm == ["a0", "a1", "a2", "a2"]
    w.reset()
    assert ag.execute("f1_to_1", port, 1).steps == 1  # budget
    w.reset()
    res = ag.execute("f1_to_1", port, 10, cancel=lambda: True)
    assert res.cancelled and not res.success and res.steps == 0
    res = ag.execute("f0_to_1", port, 10)
    with pytest.raises(UnknownNameError):
        ag.execute("zzz_to_1", port, 10)


def test_propose_does_not_act():
    w = chain_world()
    port = LocalPort(w)
    ag = MepAgent(port.interface, MepConfig.paper(), 0)
    d = ag.propose("f1_to_1", 0)
    json.dumps(d.to_dict())
    assert d.arm == ["a1"] and d.reason == "ucb" and d.scores[0]["n_t"] == 0
    assert set(d.scores[0]) >= {"arm", "p", "ucb", "n_s", "n_t"}
    assert w.state == 0


# -------------------- training and evaluation
def test_mep_solves_a_chain_world_reliably():
    w = chain_world(noise=0.05, n=4)
    wins = 0
    for seed in range(10):
        tw = w.copy()
        tw.reset(seed=seed)
        port = LocalPort(tw)
        # skills only for known effects (observed_skills=False): 9/10 here, the paper reading 6/10
        ag = MepAgent(port.interface, MepConfig.paper().replace(observed_skills=False), seed)
        ag.train(port, 600)
        ew = w.copy()
        ew.reset(seed=100 + seed)
        r = ag.pursue(dict(w.goal), LocalPort(ew), w.episode_length)
        wins += r.success
    assert wins >= 8


def test_train_report_and_progress():
    w = chain_world()
    port = LocalPort(w)
    ag = MepAgent(port.interface, MepConfig.paper(), 0)
    seen = []
    rep = ag.train(port, 250, callback=lambda a, b: seen.append((a, b)))
    assert rep.steps == 250 and seen[-1] == (250, 250)
    assert rep.arms >= 3 and rep.skills >= 3


def test_planner_registered_and_runs():
    from mep_ros.core.methods import get_method

    p = get_method("mep")
    r = p.run(chain_world(noise=0.05, n=3), 0)
    assert r.method == "mep" and r.train_steps == 5000
    r2 = p.run(chain_world(noise=0.05, n=3), 0)
    assert r.steps == r2.steps and r.trajectory == r2.trajectory  # repeatable


def test_mep_plus_reaches_the_mining_goal():
    """After 5,000 training steps, mep_plus reaches the necklace in >= 9 of 10 seeds (measured:
    100/100), within 1.25x the oracle's 13 steps on average (measured 13.2)."""
    from mep_ros.core.methods import get_method

    w = load_world("mining")
    p = get_method("mep_plus")
    runs = [p.run(w, seed) for seed in range(10)]
    wins = [r for r in runs if r.success]
    assert len(wins) >= 9, [(r.status.value, r.steps, r.message) for r in runs]
    assert sum(r.steps for r in wins) / len(wins) <= 16


@pytest.mark.slow
@pytest.mark.parametrize(
    "world,min_wins",
    [
        pytest.param("mining_v2", 9, marks=pytest.mark.long),
        # CI keeps the Mining goal test and the baking plan of test_stacks
        pytest.param("baking", 9, marks=pytest.mark.long),
        pytest.param("random", 9, marks=pytest.mark.long),
    ],
)
def test_mep_plus_reaches_the_other_goals(world, min_wins):
    """mep_plus on the other benchmark worlds (measured at 100 runs: 100 %, 100 %, 100 %)."""
    from mep_ros.core.methods import get_method

    w = load_world(world)
    p = get_method("mep_plus")
    wins = sum(p.run(w, seed).success for seed in range(10))
    assert wins >= min_wins


def test_paper_mep_runs_and_reports():
    """The paper's reading stays available as 'mep' and produces a well-formed result."""
    from mep_ros.core.methods import Status, get_method

    r = get_method("mep").run(load_world("mining"), 0)
    assert r.status in (Status.SUCCESS, Status.FAILURE, Status.GAVE_UP) and r.train_steps == 5000


def test_retired_arms_are_bounded():
    """A skill remembers at most max_retired retired arms, oldest forgotten first (bounded
    memory)."""
    from mep_ros.core.learner.skills import Skill

    sk = Skill((0, 1), "a_to_1")
    for i in range(10):
        sk.retire((i,), cap=4)
    assert list(sk.retired) == [(6,), (7,), (8,), (9,)]
    sk.retire((7,), cap=4)  # retiring again refreshes its place
    assert list(sk.retired) == [(6,), (8,), (9,), (7,)]
    with pytest.raises(ConfigError):
        MepConfig(max_retired=-1)
