"""A learned library of a world imported from PDDL, exported in the problem's original names: the
atoms ``(on a b)``, ground actions ``stack-a-b``; two parsers read it, Fast Downward plans on the
files, and the plan maps back to world actions that reach the goal in the world."""

from __future__ import annotations

import pytest
import yaml

from mep_ros.cli import main as mep
from mep_ros.core.errors import ConfigError
from mep_ros.core.learner import load_library
from mep_ros.core.learner.condition_fit import Condition
from mep_ros.core.pddl_worlds import import_world
from mep_ros.core.port import WorldInterface
from mep_ros.core.stacks.pddl import PlanningModel, domain_text, learned_model, problem_text
from mep_ros.core.world_file import load_world

up = pytest.importorskip("unified_planning")
pddl = pytest.importorskip("pddl")
pytest.importorskip("up_fast_downward")
pytestmark = pytest.mark.timeout(300)

DOMAIN = """
(define (domain blocks)
  (:requirements :strips :typing :equality)
  (:types block)
  (:predicates (on ?x - block ?y - block) (ontable ?x - block) (clear ?x - block)
               (handempty) (holding ?x - block))
  (:action pick-up :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y) (not (= ?x ?y)))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty) (not (= ?x ?y)))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))
"""
PROBLEM = """
(define (problem tower)
  (:domain blocks)
  (:objects a b c - block)
  (:init (clear a) (clear b) (clear c) (ontable a) (ontable b) (ontable c) (handempty))
  (:goal (and (on a b) (on b c))))
"""


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """The blocks world file and a library trained on it with ``mep train`` (2,000 steps)."""
    tmp = tmp_path_factory.mktemp("blocks")
    (tmp / "d.pddl").write_text(DOMAIN)
    (tmp / "p.pddl").write_text(PROBLEM)
    world_file = tmp / "blocks.yaml"
    world_file.write_text(yaml.safe_dump(import_world(tmp / "d.pddl", tmp / "p.pddl")))
    lib = tmp / "lib.json"
    code = mep(["train", "--world", str(world_file), "--steps", "2000", "--out", str(lib)])
    assert code == 0
    return world_file, lib


def export(capsys, lib, out, *extra) -> str:
    code = mep(["library", "export", str(lib), "--pddl", str(out), *extra])
    err = capsys.readouterr().err
    assert code == 0, err
    return err


def test_imported_world_exports_in_original_names_and_its_plan_maps_back(
    imported, tmp_path, capsys
):
    world_file, lib = imported
    world = load_world(world_file)
    err = export(capsys, lib, tmp_path, "--world", str(world_file))
    assert "in the original PDDL names" in err and "Fast Downward plan" in err
    domain = (tmp_path / "domain.pddl").read_text()
    problem = (tmp_path / "problem.pddl").read_text()
    assert "(define (domain blocks)" in domain and "(:constants a b c)" in domain
    assert "(on ?x0 ?x1)" in domain and "(handempty)" in domain and "(holding ?x0)" in domain
    assert "(:action stack-a-b" in domain and "(on a b)" in domain
    assert "(define (problem tower)" in problem and "(:domain blocks)" in problem
    assert "(:init (ontable a) (ontable b) (ontable c) (clear a)" in problem
    assert "(:goal (and (on a b) (on b c)))" in problem
    body = "\n".join(line for line in (domain + problem).splitlines() if ";" not in line)
    assert "on_a_b" not in body and "stack_a_b" not in body  # world names only in comments

    # unified-planning with its strict, default naming, and the pddl package
    from unified_planning.environment import Environment
    from unified_planning.io import PDDLReader

    env = Environment()
    env.credits_stream = None
    strict = PDDLReader(environment=env).parse_problem(
        str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl")
    )
    assert {o.name for o in strict.all_objects} == {"a", "b", "c"}
    assert pddl.parse_domain(str(tmp_path / "domain.pddl")).name == "blocks"
    assert pddl.parse_problem(str(tmp_path / "problem.pddl")).name == "tower"

    # Fast Downward on the files themselves; each planned action back to its world action
    from unified_planning.shortcuts import OneshotPlanner

    from mep_ros.core.stacks.planning import parse

    with OneshotPlanner(name="fast-downward-opt") as planner:
        result = planner.solve(parse(domain, problem), timeout=60)
    steps = [ai.action.name for ai in result.plan.actions]
    agent = load_library(lib, WorldInterface.of(world))
    model = learned_model(agent.interface, agent.preconditions).with_pddl_names(world.pddl)
    acts = [model.names.action_index(s) for s in steps]
    assert [world.pddl["actions"][world.actions[a].name] for a in acts][-1] == "(stack a b)"
    state = world.initial_state
    for a in acts:
        state = world.apply(state, a)  # the true, hidden conditions
    assert all(((state >> world.feature_index[f]) & 1) == v for f, v in world.goal)
    assert len(acts) == 4  # the shortest plan: pick-up b, stack b c, pick-up a, stack a b


def test_world_names_on_request_and_the_same_task_either_way(imported, tmp_path, capsys):
    world_file, lib = imported
    err = export(capsys, lib, tmp_path, "--world", str(world_file), "--names", "world")
    assert "original" not in err
    domain = (tmp_path / "domain.pddl").read_text()
    assert "(on_a_b)" in domain and "(:action stack_a_b" in domain and ":constants" not in domain
    world = load_world(world_file)
    agent = load_library(lib, WorldInterface.of(world))
    model = learned_model(agent.interface, agent.preconditions)
    assert domain == domain_text(model, dict(world.goal))  # today's export, unchanged
    from mep_ros.core.stacks.planning import solve

    goal = dict(world.goal)
    plain = solve(model, world.initial_state, goal)
    named = solve(model.with_pddl_names(world.pddl), world.initial_state, goal)
    assert plain.names == named.names and len(plain.actions) == 4


def test_names_pddl_without_a_mapping_is_one_line(imported, tmp_path, capsys):
    _, lib = imported
    args = ["--pddl", str(tmp_path / "x"), "--names", "pddl", "--goal", "on_a_b=1"]
    code = mep(["library", "export", str(lib), *args])
    assert code == 1 and "--names pddl needs --world" in capsys.readouterr().err
    model = PlanningModel("w", ("f",), ("g",), (((0, 1),),), (Condition("none"),))
    with pytest.raises(ConfigError, match="no 'pddl' mapping"):
        model.with_pddl_names({})
    with pytest.raises(ConfigError, match="names no PDDL text for 'g'"):
        model.with_pddl_names({"features": {"f": "(f)"}, "actions": {}})
    with pytest.raises(ConfigError, match="expected a ground PDDL atom"):
        model.with_pddl_names({"features": {"f": "f x"}, "actions": {"g": "(g)"}})
    assert not (tmp_path / "x").exists()


def test_shared_names_and_keyword_predicates_in_the_durative_form(tmp_path):
    """An action named as a predicate or object gets a suffix; a predicate ``at`` (a keyword of
    durative PDDL) stays ``at``: unified-planning reads ``(at start (at r l1))``."""
    model = PlanningModel(
        "trip",
        ("at_r_l1", "at_r_l2", "noop"),
        ("go_r_l1_l2", "noop_2"),
        (((1, 1), (0, 0)), ((2, 1),)),
        (Condition("all", ((0, 1),), 3, 3), Condition("none", (), 3)),
    ).with_pddl_names(
        {
            "domain": "trip",
            "problem": "1",
            "features": {"at_r_l1": "(at r l1)", "at_r_l2": "(at r l2)", "noop": "(noop)"},
            "actions": {"go_r_l1_l2": "(go r l1 l2)", "noop_2": "(noop)"},
        }
    )
    assert model.names.actions == ("go-r-l1-l2", "noop-2")
    domain = domain_text(model, {"at_r_l2": 1}, durative=True)
    problem = problem_text(model, 1, {"at_r_l2": 1})
    assert "(at start (and (at r l1)))" in domain and "(at end (not (at r l1)))" in domain
    assert "(define (problem p_1)" in problem  # a numeric problem name made a PDDL name
    from unified_planning.environment import Environment
    from unified_planning.io import PDDLReader

    env = Environment()
    env.credits_stream = None
    task = PDDLReader(environment=env).parse_problem_string(domain, problem)
    assert {a.name for a in task.actions} == {"go-r-l1-l2", "noop-2"}
