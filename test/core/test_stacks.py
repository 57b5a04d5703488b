"""The learned model as PDDL and BehaviorTree.CPP trees: two parsers, Fast Downward, the plan run in
the world."""

from __future__ import annotations

import json
import sys

import pytest

from mep_ros.cli import main as mep
from mep_ros.core.errors import ConfigError, MepError, PlanningError, UnknownNameError
from mep_ros.core.generator import deep_world
from mep_ros.core.learner import MepAgent, save_library
from mep_ros.core.learner.condition_fit import Condition
from mep_ros.core.methods import get_method
from mep_ros.core.oracle import shortest_plan
from mep_ros.core.port import LocalPort
from mep_ros.core.stacks.bt import tree_xml
from mep_ros.core.stacks.export import export_pddl
from mep_ros.core.stacks.extra import require
from mep_ros.core.stacks.method import plan_and_execute
from mep_ros.core.stacks.pddl import PlanningModel, domain_text, learned_model, problem_text
from mep_ros.core.stacks.planning import solve
from mep_ros.core.world import Noise, World
from mep_ros.core.world_file import load_world

up = pytest.importorskip("unified_planning")
pddl = pytest.importorskip("pddl")
pytest.importorskip("up_fast_downward")
pytestmark = pytest.mark.timeout(900)

WORLDS = ["baking", "mining", "mining_v2", "random"] + [f"deep:{s}" for s in range(10)]


def world_of(ref: str) -> World:
    return deep_world(int(ref[5:])) if ref.startswith("deep:") else load_world(ref)


def trained(world: World, steps: int = 5000, seed: int = 11) -> MepAgent:
    train = world.copy()
    train.reset(seed=seed)
    port = LocalPort(train)
    agent = MepAgent(port.interface, seed=seed)
    agent.train(port, steps)
    return agent


def read_with_both_parsers(folder):
    """The exported files through unified-planning's PDDLReader (a fresh, default environment) and
    the pddl package."""
    from unified_planning.environment import Environment
    from unified_planning.io import PDDLReader

    env = Environment()
    env.credits_stream = None
    problem = PDDLReader(environment=env).parse_problem(
        str(folder / "domain.pddl"), str(folder / "problem.pddl")
    )
    domain2 = pddl.parse_domain(str(folder / "domain.pddl"))
    problem2 = pddl.parse_problem(str(folder / "problem.pddl"))
    return problem, domain2, problem2


def exported_row(ref: str, tmp_path_factory) -> dict:
    """One world: trained 5,000 steps, exported, parsed twice, planned by Fast Downward, the plan
    run in the world."""
    world = world_of(ref)
    agent = trained(world)
    model = learned_model(agent.interface, agent.preconditions)
    folder = tmp_path_factory.mktemp(world.name)
    rep = export_pddl(model, world.initial_state, dict(world.goal), folder)
    problem, domain2, problem2 = read_with_both_parsers(folder)
    state = world.initial_state
    for a in rep.plan.actions:
        state = world.apply(state, a)  # the true, hidden conditions, no noise
    # the same from the world's initial state, executed as mep_plus_fd does: each step reported
    # to the learner, re-planned over the refitted model when a step does not do what the model
    # predicts
    quiet = world.with_noise(Noise("none", 0.0))
    quiet.reset(seed=1)
    run = plan_and_execute(
        lambda agent=agent: learned_model(agent.interface, agent.preconditions),
        agent.observe,
        LocalPort(quiet),
        dict(world.goal),
        budget=4 * world.episode_length,
    )
    return {
        "world": world,
        "model": model,
        "rep": rep,
        "problem": problem,
        "domain2": domain2,
        "problem2": problem2,
        "end": state,
        "oracle": len(shortest_plan(world)),
        "run": run,
    }


class Exported(dict):
    """The worlds' rows, each built on first use (the deep worlds only in the long tier)."""

    def __init__(self, tmp_path_factory):
        super().__init__()
        self.tmp_path_factory = tmp_path_factory

    def __missing__(self, ref: str) -> dict:
        self[ref] = exported_row(ref, self.tmp_path_factory)
        return self[ref]

    def every(self) -> dict[str, dict]:
        return {ref: self[ref] for ref in WORLDS}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    return Exported(tmp_path_factory)


@pytest.mark.parametrize(
    "ref", [r if ":" not in r else pytest.param(r, marks=pytest.mark.long) for r in WORLDS]
)
def test_exported_model_parses_plans_and_reaches_the_goal(exported, ref):
    r = exported[ref]
    world, model, rep = r["world"], r["model"], r["rep"]
    usable = [model.names.actions[a] for a in range(len(model.actions)) if model.usable(a)]
    assert sorted(a.name for a in r["problem"].actions) == sorted(usable)
    assert sorted(a.name for a in r["domain2"].actions) == sorted(usable)
    assert len(r["problem"].fluents) == len(r["domain2"].predicates) == world.n_features
    assert len(r["problem2"].init) == bin(world.initial_state).count("1")
    assert rep.plan is not None and len(rep.plan.actions) >= 1
    assert r["run"]["success"], (
        f"{ref}: planning and executing over the learned model: {r['run']['message']}"
    )


@pytest.mark.long
def test_the_first_plan_alone_reaches_the_goal_in_nearly_every_world(exported):
    """Open loop (the first plan run under the true conditions, never re-planned): a learned
    condition can be looser than the truth (a parent that always held with the true one: Random at
    this seed learned ``a14: f02 or f01`` for ``f13 or f02``), so at most 2 of the 14 worlds may
    need a re-plan."""
    rows = exported.every()
    missed = [ref for ref, r in rows.items() if not r["world"].satisfies(r["end"])]
    print(
        f"\nfirst plan reaches the goal open loop in {len(rows) - len(missed)} of "
        f"{len(rows)} worlds; "
        f"re-planned: {missed}"
    )
    assert len(missed) <= 2, missed


@pytest.mark.long
def test_plan_length_is_within_five_percent_of_the_oracle_on_average(exported):
    """The mean plan length over the 14 worlds is at most 1.05 times the oracle's mean (one seed,
    not tuned)."""
    lengths = {
        ref: (len(r["rep"].plan.actions), r["oracle"]) for ref, r in exported.every().items()
    }
    assert sum(n for n, _ in lengths.values()) <= 1.05 * sum(o for _, o in lengths.values()), (
        lengths
    )


def model_with(
    conditions,
    effects,
    features=("a", "b", "c", "get_egg"),
    actions=("mk_a", "mk_b", "mk_c", "get_egg"),
):
    return PlanningModel("toy", tuple(features), tuple(actions), tuple(effects), tuple(conditions))


def test_or_negative_none_and_unknown_conditions_are_written_as_pddl(tmp_path):
    conds = [
        Condition("none", (), 5, 0),
        Condition("any", ((0, 1), (2, 1)), 5, 5),
        Condition("all", ((1, 0),), 5, 5),
        Condition("unknown"),
    ]
    model = model_with(conds, [((0, 1),), ((1, 1), (0, 0)), ((2, 1),), ((3, 1),)])
    text = domain_text(model, {"b": 1, "a": 0})
    assert ":negative-preconditions" in text and ":disjunctive-preconditions" in text
    assert "(or (a) (c))" in text and "(and (not (b)))" in text and "(:action mk_a" in text
    assert "get_egg (get_egg): left out, its condition is still unknown" in text
    assert "(:action get_egg" not in text
    assert (
        "(get_egg-on)" in text
    )  # the feature that shares the action's name is a predicate of its own name
    rep = export_pddl(model, 0, {"b": 1, "a": 0}, tmp_path)
    assert rep.left_out == ("get_egg",)
    assert rep.plan.names in (("mk_a", "mk_b"), ("mk_c", "mk_b"))
    problem, domain2, _ = read_with_both_parsers(tmp_path)
    assert len(problem.actions) == len(domain2.actions) == 3
    with pytest.raises(PlanningError, match="goal get_egg=1: no plan reaches it"):
        solve(model, 0, {"get_egg": 1})


def test_durative_flavour_parses_with_unified_planning(tmp_path):
    world = load_world("mining")
    agent = trained(world, 3000)
    model = learned_model(agent.interface, agent.preconditions)
    export_pddl(model, world.initial_state, dict(world.goal), tmp_path, durative=True)
    text = (tmp_path / "domain.pddl").read_text()
    assert ":durative-actions" in text and "(at start" in text and "(at end" in text
    from unified_planning.environment import Environment
    from unified_planning.io import PDDLReader

    problem = PDDLReader(environment=Environment()).parse_problem(
        str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl")
    )
    assert len(problem.actions) == sum(model.usable(a) for a in range(len(model.actions)))
    assert all(a.duration.lower.constant_value() == 1 for a in problem.actions)


def test_bad_state_goal_and_names():
    model = model_with([Condition("none")] * 4, [((0, 1),), ((1, 1),), ((2, 1),), ((3, 1),)])
    with pytest.raises(UnknownNameError, match="no feature 'nope'"):
        problem_text(model, 0, {"nope": 1})
    with pytest.raises(ConfigError, match="binary"):
        problem_text(model, 0, {"a": 2})
    with pytest.raises(ConfigError, match="bitset of 4 features"):
        problem_text(model, 1 << 9, {"a": 1})
    odd = PlanningModel(
        "w 1", ("Wood", "wood", "and"), ("2go",), (((0, 1),),), (Condition("none"),)
    )
    assert odd.names.predicates == ("wood", "wood-on", "and-on") and odd.names.actions == ("a_2go",)


@pytest.fixture(scope="module")
def mining_library(tmp_path_factory):
    world = load_world("mining")
    agent = trained(world, 3000)
    return save_library(agent, tmp_path_factory.mktemp("lib") / "mining.json")


def cli(capsys, *args):
    code = mep(list(args))
    return code, capsys.readouterr().err


def test_cli_export_pddl_and_bt(mining_library, tmp_path, capsys):
    out = tmp_path / "pddl"
    code, err = cli(
        capsys, "library", "export", str(mining_library), "--world", "mining", "--pddl", str(out)
    )
    assert code == 0 and "Fast Downward plan" in err
    assert {p.name for p in out.iterdir()} == {"domain.pddl", "problem.pddl"}
    assert "(:goal (and (necklace)))" in (out / "problem.pddl").read_text()
    code, err = cli(
        capsys,
        "library",
        "export",
        str(mining_library),
        "--pddl",
        str(tmp_path / "d"),
        "--goal",
        "stone_pickaxe=1,wood=0",
        "--durative",
        "--no-check",
    )
    assert code == 0 and ":durative-actions" in (tmp_path / "d" / "domain.pddl").read_text()
    assert (
        "(:init )" in (tmp_path / "d" / "problem.pddl").read_text()
    )  # no --world: every feature off
    code, err = cli(
        capsys,
        "library",
        "export",
        str(mining_library),
        "--world",
        "mining",
        "--bt",
        str(tmp_path / "t.xml"),
    )
    assert code == 0 and "<necklace_to_1" in (tmp_path / "t.xml").read_text()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--world", "baking", "--goal", "get_egg=1"], "made for another world"),
        (["--world", "mining", "--goal", "unobtainium=1"], "no feature 'unobtainium'"),
        (["--goal", "necklace=1"], "no plan reaches it"),
        (["--goal", "necklace=7"], "expected feature=0|1"),
        ([], "--goal is needed"),
    ],
)
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    world = load_world("mining")
    empty = save_library(
        MepAgent(LocalPort(world).interface), tmp_path / "empty.json"
    )  # nothing learned yet
    lib = (
        empty
        if message == "no plan reaches it"
        else save_library(trained(world, 300), tmp_path / "lib.json")
    )
    out = tmp_path / "out"
    out.mkdir()
    (out / "domain.pddl").write_text("old")
    for flag, target in (("--pddl", out), ("--bt", out / "tree.xml")):
        code, err = cli(capsys, "library", "export", str(lib), flag, str(target), *args)
        if flag == "--bt" and message == "no plan reaches it":
            continue  # a tree needs no plan; its goal skill exists
        assert code == 1 and message in err and err.count("\n") == 1, err
        assert sorted(p.name for p in out.iterdir()) == ["domain.pddl"]
        assert (out / "domain.pddl").read_text() == "old"


def test_bt_tree_ticks_in_behaviortree_cpp():
    bt = pytest.importorskip("behaviortreepy")
    xml = tree_xml(
        ["a_to_1", "b_to_1"], ["a_to_1", "b_to_1", "c_to_0"], descriptions={"a_to_1": "a := 1"}
    )
    ran = []
    factory = bt.BehaviorTreeFactory()
    for name in ("a_to_1", "b_to_1", "c_to_0"):
        factory.register_simple_action(
            name, lambda node, n=name: ran.append(n) or bt.NodeStatus.SUCCESS
        )
    assert factory.create_tree_from_text(xml).tick_while_running() == bt.NodeStatus.SUCCESS
    assert ran == ["a_to_1", "b_to_1"]
    with pytest.raises(UnknownNameError, match="not a learned skill"):
        tree_xml(["d_to_1"], ["a_to_1"])
    with pytest.raises(ConfigError, match="attempts"):
        tree_xml(["a_to_1"], ["a_to_1"], attempts=0)


def test_mep_plus_fd_run_reaches_the_goal():
    res = get_method("mep_plus_fd").run(load_world("mining"), 5)
    assert res.status.value == "success", res.message
    assert res.extra["plans"] >= 1 and res.extra["first_plan_length"] >= len(
        shortest_plan(load_world("mining"))
    )
    json.dumps(res.to_dict())


def test_a_missing_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "up_fast_downward", None)
    with pytest.raises(ConfigError, match=r"pip install 'mep_ros\[stacks\]'") as e:
        require("unified_planning", "up_fast_downward")
    assert "\n" not in str(e.value) and isinstance(e.value, MepError)


_SOLVER = """
import sys
from mep_ros.core.learner.condition_fit import Condition
from mep_ros.core.stacks.pddl import PlanningModel
from mep_ros.core.stacks.method import plan_and_execute
from mep_ros.core.stacks.planning import solve
n, tag = int(sys.argv[1]), sys.argv[2]
features = tuple(f"{tag}{i}" for i in range(n))
actions = tuple(f"make_{tag}{i}" for i in range(n))
conditions = (Condition("none"),) + tuple(Condition("all", ((i - 1, 1),)) for i in range(1, n))
model = PlanningModel(tag, features, actions, tuple(((i, 1),) for i in range(n)), conditions)
for _ in range(6):
    plan = solve(model, 0, {f"{tag}{n - 1}": 1})
    assert plan.names == tuple(f"make_{tag}{i}" for i in range(n)), plan.names
"""


def test_parallel_planners_in_one_folder_do_not_read_each_others_tasks(tmp_path):
    """Fast Downward's translated task goes to each call's temp folder, not to the shared working
    directory."""
    import subprocess

    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _SOLVER, str(n), tag],
            cwd=tmp_path,
            stderr=subprocess.PIPE,
            text=True,
        )
        for n, tag in ((5, "a"), (8, "b"))
    ]
    errors = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errors
    assert list(tmp_path.iterdir()) == []


def test_export_without_the_extra_is_one_line_naming_it(
    mining_library, tmp_path, capsys, monkeypatch
):
    monkeypatch.setitem(sys.modules, "up_fast_downward", None)
    code, err = cli(
        capsys,
        "library",
        "export",
        str(mining_library),
        "--world",
        "mining",
        "--pddl",
        str(tmp_path / "p"),
    )
    assert code == 1 and "pip install 'mep_ros[stacks]'" in err and err.count("\n") == 1, err
    assert not (tmp_path / "p").exists()
