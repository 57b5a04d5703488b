"""An imported PDDL problem through the ROS system: `mep worlds import`, then `mep run --world`
reaches its goal.

The goal lists the tower top down (on a b before on b c), so pursuing it literal by literal in goal
order stacks a first and strands b; the goal executor plans each skill call over the learned model
instead (mep_ros.core.model_plan) and takes the oracle's four steps.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from ..conftest import domain_id
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]

DOMAIN = """
(define (domain towers)
  (:requirements :strips :typing)
  (:types block)
  (:predicates (on ?x - block ?y - block) (ontable ?x - block) (clear ?x - block) (free)
               (holding ?x - block))
  (:action pick :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (free))
    :effect (and (holding ?x) (not (free)) (not (clear ?x)) (not (ontable ?x))))
  (:action drop :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (ontable ?x) (free) (clear ?x) (not (holding ?x))))
  (:action put :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y) (not (= ?x ?y)))
    :effect (and (on ?x ?y) (free) (clear ?x) (not (holding ?x)) (not (clear ?y))))
  (:action lift :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (free))
    :effect (and (holding ?x) (clear ?y) (not (on ?x ?y)) (not (free)) (not (clear ?x)))))
"""
PROBLEM = """
(define (problem tower3) (:domain towers)
  (:objects a b c - block)
  (:init (ontable a) (ontable b) (ontable c) (clear a) (clear b) (clear c) (free))
  (:goal (and (on a b) (on b c))))
"""


def run_mep(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    return subprocess.run([*MEP, *args], env=env, capture_output=True, text=True, timeout=timeout)


def test_imported_world_goal_reached_through_the_nodes(tmp_path: Path) -> None:
    (tmp_path / "d.pddl").write_text(DOMAIN)
    (tmp_path / "p.pddl").write_text(PROBLEM)
    world = tmp_path / "tower3.yaml"
    r = run_mep(
        [
            "worlds",
            "import",
            str(tmp_path / "d.pddl"),
            str(tmp_path / "p.pddl"),
            "--out",
            str(world),
        ]
    )
    assert r.returncode == 0, r.stderr
    r = run_mep(["worlds", "plan", str(world), "--json"])
    assert json.loads(r.stdout)["length"] == 4
    out = tmp_path / "run"
    r = run_mep(
        [
            "run",
            "--world",
            str(world),
            "--train-steps",
            "1500",
            "--episodes",
            "2",
            "--seed",
            "2",
            "--out",
            str(out),
            "--no-record",
            "--namespace",
            "/mep_pddl",
        ]
    )
    assert r.returncode == 0, r.stdout + r.stderr
    episodes = json.loads((out / "results.json").read_text())["episodes"]
    assert [e["success"] for e in episodes] == [True, True], episodes
    assert [e["steps"] for e in episodes] == [4, 4], episodes
