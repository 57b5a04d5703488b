"""The baselines: each solves a tiny hand-made world, repeats exactly under a seed, and its parts
behave."""

from __future__ import annotations

import random

import pytest

from mep_ros.core.baselines import (
    FastSim,
    MctsConfig,
    MctsPlanner,
    QLearningPlanner,
    RrtConfig,
    RrtPlanner,
)
from mep_ros.core.baselines.qlearning import QLearningConfig, _greedy
from mep_ros.core.errors import ConfigError, UnknownNameError
from mep_ros.core.methods import REGISTRY, Status, get_method, method_names
from mep_ros.core.seeds import derive_seed, mep_seed
from mep_ros.core.world_file import load_world, world_from_dict

from ..kit.worlds import tiny_dict

BASELINES = [
    "qlearning",
    "mcts100",
    "mcts1000",
    "mcts5000",
    "rrt1000",
    "rrt10000",
    "oracle",
    "random",
]
SOLVERS = ["qlearning", "mcts100", "mcts1000", "mcts5000", "rrt1000", "rrt10000", "oracle"]


@pytest.fixture(scope="module")
def tiny():
    return world_from_dict(tiny_dict())


def test_every_baseline_is_registered():
    names = method_names()
    for m in BASELINES:
        assert m in names and m in REGISTRY
    assert get_method("mcts5000").config.simulations == 5000
    assert get_method("rrt10000").config.nodes == 10000
    assert get_method("qlearning").config == QLearningConfig(20_000, 0.99, 0.1, 0.1)


@pytest.mark.parametrize("method", SOLVERS)
@pytest.mark.parametrize("consume", [True, False])
def test_baseline_solves_tiny_world(method, consume):
    world = world_from_dict(tiny_dict(consume=consume))
    for seed in range(2):
        r = get_method(method).run(world, seed)
        assert r.status is Status.SUCCESS, (method, seed, r)
        assert r.trajectory[-1] == "make_goal"
        assert 4 <= r.steps <= 12
        assert r.steps == len(r.trajectory)
    if method in ("oracle", "qlearning", "mcts1000", "mcts5000"):
        assert r.steps == 4, r.trajectory  # shortest plan on a deterministic world


def test_random_planner_acts_uniformly_and_fails_long_chains(tiny):
    r = get_method("random").run(world_from_dict({**tiny_dict(), "episode_length": 3}), 0)
    assert r.status is Status.FAILURE and r.steps == 3  # a 4-step chain cannot be done in 3
    counts = {}
    for seed in range(30):
        for a in get_method("random").run(tiny, seed).trajectory:
            counts[a] = counts.get(a, 0) + 1
    assert set(counts) == {a.name for a in tiny.actions}


@pytest.mark.parametrize("method", BASELINES)
def test_planners_repeat_exactly_under_a_seed(method):
    world = load_world("mining")
    if method in ("mcts1000", "mcts5000"):
        world = world_from_dict({**tiny_dict(noise="single_flip"), "episode_length": 8})

    def make():
        if method == "qlearning":  # fewer episodes: the same code path, a fraction of the time
            return QLearningPlanner(QLearningConfig(episodes=3000))
        return get_method(method)

    a = make().run(world, 7).to_dict()
    b = make().run(world, 7).to_dict()
    for d in (a, b):
        d.pop("train_seconds")
        d.pop("plan_seconds")
    assert a == b
    if method not in ("oracle",):
        c = make().run(world, 8).to_dict()
        assert c["trajectory"] != a["trajectory"] or c["seed"] != a["seed"]


def test_fastsim_matches_world_simulate_exactly():
    for name in ("mining", "mining_v2", "baking", "random"):
        w = load_world(name)
        sim = FastSim(w)
        gen = random.Random(5)
        for _ in range(300):
            s = gen.getrandbits(w.n_features)
            a = gen.randrange(w.n_actions)
            assert sim.apply(s, a) == w.apply(s, a)
            seed = gen.random()
            assert sim.step(s, a, random.Random(seed)) == w.simulate(s, a, random.Random(seed))
            assert sim.stepper(random.Random(seed))(s, a) == w.simulate(s, a, random.Random(seed))
    for noise in ("independent_flip", "none"):
        w = world_from_dict(tiny_dict(noise=noise))
        sim = FastSim(w)
        for seed in range(50):
            want = w.simulate(0b111, 2, random.Random(seed))
            assert sim.step(0b111, 2, random.Random(seed)) == want
            assert sim.stepper(random.Random(seed))(0b111, 2) == want


def test_fastsim_condition_kinds():
    w = load_world("random")
    sim = FastSim(w)
    assert set(sim.kind) <= {0, 1, 2}  # Random's OR lists are compiled to "any of these bits"
    assert 2 in sim.kind
    assert set(FastSim(load_world("mining")).kind) == {0, 1}


def test_qlearning_values_converge_on_a_deterministic_chain(tiny):
    q, steps = QLearningPlanner(QLearningConfig(episodes=3000)).train(tiny, 0)
    s0 = tiny.initial_state
    # optimal: -1 - 0.99 - 0.99^2 (three -1 steps, then 0 on the goal transition)
    assert q[s0][tiny.action_id("get_a")] == pytest.approx(-1 - 0.99 - 0.99**2, abs=0.05)
    assert max(q[s0].values()) == q[s0][tiny.action_id("get_a")]
    assert steps >= 3000 * 4
    assert all(v <= 0.0 for row in q.values() for v in row.values())


def test_greedy_prefers_untried_actions_and_breaks_ties_uniformly():
    rnd = random.Random(0).random
    picks = {_greedy({0: -1.0, 1: -0.5}, 4, rnd) for _ in range(200)}
    assert picks == {2, 3}  # untried actions keep Q = 0, the maximum
    picks = [_greedy({0: -1.0, 1: -0.5, 2: -0.5, 3: -2.0}, 4, rnd) for _ in range(400)]
    assert set(picks) == {1, 2} and 150 < picks.count(1) < 250
    assert 0 <= _greedy(None, 4, rnd) < 4


def test_mcts_picks_the_finishing_action():
    w = world_from_dict(tiny_dict())
    sim = FastSim(w)
    near = w.from_array([1, 0, 1, 0, 0])  # c holds: make_goal finishes
    for seed in range(3):
        a = MctsPlanner(MctsConfig(simulations=100)).search(sim, near, 5, random.Random(seed))
        assert w.actions[a].name == "make_goal"


def test_rrt_picks_the_first_action_of_a_path_to_the_goal():
    w = world_from_dict(tiny_dict())
    sim = FastSim(w)
    planner = RrtPlanner(RrtConfig(nodes=1000))
    near = w.from_array([1, 0, 1, 0, 0])
    picks = {w.actions[planner.search(sim, near, random.Random(seed))].name for seed in range(20)}
    # RRT paths need not be shortest (a detour via make_b or get_junk is a path too), but a path
    # never starts with an action that changes nothing here (get_a: a already holds)
    assert "make_goal" in picks and "get_a" not in picks
    picks = {
        w.actions[planner.search(sim, w.initial_state, random.Random(seed))].name
        for seed in range(20)
    }
    assert "get_a" in picks and picks <= {"get_a", "get_junk"}
    assert planner.goal_trees == 40  # every tree reached the goal


def test_rrt_handles_wide_states():
    w = load_world("random")  # 100 features: two 64-bit words
    r = RrtPlanner(RrtConfig(nodes=300)).run(w, 0)
    assert r.extra["extension_attempts"] > 0
    assert r.status in (Status.SUCCESS, Status.FAILURE)


def test_configs_reject_bad_values():
    with pytest.raises(
        ConfigError,
        match=r"^MctsConfig\.simulations: got 0; allowed: an integer >= 1 \(default 1000\)$",
    ):
        MctsConfig(simulations=0)
    with pytest.raises(
        ConfigError, match=r"^MctsConfig\.c: got nan; allowed: a number in \[0\.0, inf\)"
    ):
        MctsConfig(c=float("nan"))
    with pytest.raises(
        ConfigError, match=r"^RrtConfig\.goal_bias: got 2\.0; allowed: a number in \[0\.0, 1\.0\]"
    ):
        RrtConfig(goal_bias=2.0)
    with pytest.raises(
        ConfigError,
        match=r"^QLearningConfig\.alpha: got -0\.1; allowed: a number in \[0\.0, 1\.0\]",
    ):
        QLearningConfig(alpha=-0.1)
    with pytest.raises(
        ConfigError, match=r"^QLearningConfig\.episodes: got True; allowed: an integer >= 0"
    ):
        QLearningConfig(episodes=True)
    with pytest.raises(UnknownNameError, match="mcts7"):
        get_method("mcts7")


def test_derive_seed_is_stable_and_distinct():
    assert derive_seed(0, "x") == derive_seed(0, "x")
    assert derive_seed(0, "x") != derive_seed(1, "x") != derive_seed(0, "y")
    assert derive_seed(3, "env") == 4657501583389589075  # sha256-based: the same in every process
    assert 0 <= derive_seed(123, "a", 4) < 2**63


def test_mep_seed_keeps_the_seeds_the_mep_figures_were_measured_with():
    assert [mep_seed(5, p) for p in ("agent", "train", "eval")] == [5_007_934, 5_015_853, 5_023_772]
    assert mep_seed(10**6, "train") == (10**12 + 10**6 * 3 + 2 * 7_919) % (2**31 - 1)
    with pytest.raises(KeyError):
        mep_seed(1, "other")
