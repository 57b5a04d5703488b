"""PDDL problems as worlds: what the importer reads, grounds and refuses (``mep worlds import``), on
files written here."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from mep_ros.core.oracle import shortest_plan
from mep_ros.core.pddl_worlds import PddlError, import_world, load_pddl_world
from mep_ros.core.world_file import load_world

from ..kit.procs import MEP

# a typed domain with constants, negative preconditions, equality and a quantified precondition
DOMAIN = """
(define (domain rooms)
  (:requirements :strips :typing :negative-preconditions :equality :universal-preconditions)
  (:types place - object key)
  (:constants hall - place)
  (:predicates (at ?p - place) (link ?a - place ?b - place) (has ?k - key) (locked ?p - place)
               (keyfor ?k - key ?p - place) (lit ?p - place) (seen ?p - place))
  (:action go
    :parameters (?from - place ?to - place)
    :precondition (and (at ?from) (link ?from ?to) (not (locked ?to)) (not (= ?from ?to)))
    :effect (and (not (at ?from)) (at ?to) (seen ?to)))
  (:action take
    :parameters (?k - key)
    :precondition (and (at hall) (not (has ?k)))
    :effect (has ?k))
  (:action unlock
    :parameters (?k - key ?p - place)
    :precondition (and (has ?k) (keyfor ?k ?p) (locked ?p)
                       (exists (?q - place) (and (at ?q) (link ?q ?p))))
    :effect (not (locked ?p)))
  (:action light
    :parameters (?p - place)
    :precondition (and (at ?p) (forall (?k - key) (has ?k)))
    :effect (lit ?p)))
"""

PROBLEM = """
(define (problem fetch)
  (:domain rooms)
  (:objects study vault - place k1 k2 - key)
  (:init (at hall) (link hall study) (link study hall) (link study vault) (link vault study)
         (locked vault) (keyfor k1 vault))
  (:goal (and (lit vault) (not (locked vault)))))
"""

# PDDLGym's conventions: action predicates named in a comment, :goal before :init, a numeric problem
# name, no :requirements
GYM_DOMAIN = """
(define (domain gym)
  (:types block)
  (:predicates (on ?x - block ?y - block) (clear ?x - block) (free) (holding ?x - block)
               (pick ?x - block) (put ?x - block ?y - block))
  ; (:actions pick put)
  (:action pick :parameters (?x - block)
    :precondition (and (pick ?x) (clear ?x) (free))
    :effect (and (holding ?x) (not (free)) (not (clear ?x))))
  (:action put :parameters (?x - block ?y - block)
    :precondition (and (put ?x ?y) (holding ?x) (clear ?y))
    :effect (and (on ?x ?y) (free) (clear ?x) (not (holding ?x)) (not (clear ?y)))))
"""
GYM_PROBLEM = """
(define (problem 7) (:domain gym)
  (:objects a b c - block)
  (:goal (and (on a b) (on b c)))
  (:init (clear a) (clear b) (clear c) (free)))
"""


def write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def test_typed_domain_with_constants_negation_equality_and_quantifiers(tmp_path: Path) -> None:
    data = import_world(write(tmp_path, "d.pddl", DOMAIN), write(tmp_path, "p.pddl", PROBLEM))
    feats = set(data["features"])
    # static atoms folded: link, keyfor never change; has_k2 is reachable (take k2)
    assert not any(f.startswith(("link", "keyfor")) for f in feats)
    assert {
        "at_hall",
        "at_study",
        "at_vault",
        "locked_vault",
        "has_k1",
        "has_k2",
        "lit_vault",
    } <= feats
    names = {a["name"] for a in data["actions"]}
    assert "go_hall_hall" not in names  # (not (= ?from ?to))
    assert "go_hall_vault" not in names  # no link: pruned while binding
    go = next(a for a in data["actions"] if a["name"] == "go_study_vault")
    assert go["effects"] == {
        "at_vault": 1,
        "seen_vault": 1,
        "at_study": 0,
    }  # the first add effect acts
    assert "locked_vault == 0" in str(go["condition"])  # a negative precondition
    light = next(a for a in data["actions"] if a["name"] == "light_vault")
    assert "has_k1 == 1" in str(light["condition"]) and "has_k2 == 1" in str(
        light["condition"]
    )  # forall
    unlock = next(a for a in data["actions"] if a["name"] == "unlock_k1_vault")
    assert "at_study == 1" in str(unlock["condition"])  # exists, grounded over the linked places
    assert data["goal"] == {"lit_vault": 1, "locked_vault": 0}
    assert data["pddl"]["features"]["at_vault"] == "(at vault)"
    assert data["pddl"]["actions"]["go_study_vault"] == "(go study vault)"
    world = load_pddl_world(tmp_path / "d.pddl", tmp_path / "p.pddl")
    plan = [world.actions[a].name for a in shortest_plan(world)]
    assert plan[:1] == ["take_k1"] or plan[:1] == ["take_k2"]
    assert len(plan) == 6  # take k1, take k2, go study, unlock vault, go vault, light vault
    assert world.episode_length == 3 * len(plan)


def test_pddlgym_conventions(tmp_path: Path) -> None:
    world = load_pddl_world(
        write(tmp_path, "gym.pddl", GYM_DOMAIN), write(tmp_path, "7.pddl", GYM_PROBLEM)
    )
    assert world.name == "gym_7"  # file stems: a numeric problem name is fine
    assert not any(
        f.startswith(("pick", "put")) for f in world.features
    )  # action predicates are the choice
    assert len(shortest_plan(world)) == 4  # pick b, put b c, pick a, put a b
    with pytest.raises(
        PddlError, match="never"
    ):  # read as plain PDDL, no action is ever applicable
        import_world(tmp_path / "gym.pddl", tmp_path / "7.pddl", action_predicates="none")


REFUSED = [
    ("(:action a :parameters () :precondition () :effect (when (p) (q)))", "conditional effects"),
    ("(:action a :parameters () :precondition () :effect (increase (total) 1))", "numeric effects"),
    (
        "(:action a :parameters () :precondition () :effect (probabilistic 0.5 (q)))",
        "probabilistic effects",
    ),
    (
        "(:functions (total)) (:action a :parameters () :precondition () :effect (q))",
        "numeric fluents",
    ),
    (
        "(:derived (r) (p)) (:action a :parameters () :precondition () :effect (q))",
        "derived predicates",
    ),
]


@pytest.mark.parametrize("body,what", REFUSED)
def test_refused_constructs_name_file_and_construct(tmp_path: Path, body: str, what: str) -> None:
    dom = write(tmp_path, "d.pddl", f"(define (domain x) (:predicates (p) (q) (r)) {body})")
    prob = write(tmp_path, "p.pddl", "(define (problem y) (:domain x) (:init (p)) (:goal (q)))")
    with pytest.raises(PddlError) as err:
        import_world(dom, prob)
    msg = str(err.value)
    assert what in msg and str(dom) in msg and "\n" not in msg


def test_refused_goals_and_broken_files(tmp_path: Path) -> None:
    dom = write(
        tmp_path,
        "d.pddl",
        "(define (domain x) (:predicates (p) (q) (r) (s)) "
        "(:action a :parameters () :precondition (p) :effect (q)) "
        "(:action b :parameters () :precondition (p) :effect (r)))",
    )
    cases = {
        "(:goal (or (q) (r)))": "disjunctive goal",
        "(:goal (s))": "no plan reaches the goal",
        "(:goal (p))": "already holds",
    }
    for goal, what in cases.items():
        prob = write(tmp_path, "p.pddl", f"(define (problem y) (:domain x) (:init (p)) {goal})")
        with pytest.raises(PddlError, match=what):
            import_world(dom, prob)
    broken = write(tmp_path, "b.pddl", "(define (problem y) (:domain x)\n  (:init (p)\n")
    with pytest.raises(PddlError, match=r"b.pddl:2: this '\(' is never closed"):
        import_world(dom, broken)


def test_cli_writes_a_world_file_and_writes_nothing_on_refusal(tmp_path: Path) -> None:
    d, p = write(tmp_path, "d.pddl", DOMAIN), write(tmp_path, "p.pddl", PROBLEM)
    out = tmp_path / "w.yaml"
    r = subprocess.run(
        [
            *MEP,
            "worlds",
            "import",
            str(d),
            str(p),
            "--out",
            str(out),
            "--noise",
            "0.05",
            "--episode-factor",
            "2",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    w = load_world(out)
    assert (w.noise.model, w.noise.p) == ("single_flip", 0.05) and w.episode_length == 12
    assert w.pddl["actions"]["light_vault"] == "(light vault)"
    bad = write(
        tmp_path,
        "bad.pddl",
        DOMAIN.replace("(:effect (lit ?p))", "(:effect (when (at ?p) (lit ?p)))").replace(
            ":effect (lit ?p)))", ":effect (when (at ?p) (lit ?p))))"
        ),
    )
    out2 = tmp_path / "never.yaml"
    r = subprocess.run(
        [*MEP, "worlds", "import", str(bad), str(p), "--out", str(out2)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and not out2.exists()
    assert r.stderr.strip().count("\n") == 0 and "conditional effects" in r.stderr


def test_cli_out_makes_its_folder_and_refuses_a_folder(tmp_path: Path, capsys) -> None:
    from mep_ros.cli import main

    d, p = write(tmp_path, "d.pddl", DOMAIN), write(tmp_path, "p.pddl", PROBLEM)
    out = tmp_path / "new" / "folder" / "w.yaml"
    assert main(["worlds", "import", str(d), str(p), "--out", str(out)]) == 0
    assert load_world(out).n_actions > 0
    capsys.readouterr()
    assert main(["worlds", "import", str(d), str(p), "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "--out" in err and "is a folder" in err and "Traceback" not in err
