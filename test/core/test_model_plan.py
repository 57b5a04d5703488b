"""Planning over a learned model (mep_ros.core.model_plan) and how right a learned model is
(model_compare)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from mep_ros.core.learner import MepAgent, MepConfig, save_library
from mep_ros.core.model_compare import compare
from mep_ros.core.model_plan import ActionModel, next_step, plan
from mep_ros.core.oracle import shortest_plan
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import world_from_dict

MEP = [sys.executable, "-c", "import sys; from mep_ros.cli import main; sys.exit(main())"]

# a tower: the goal lists it top down (goal order alone stacks c on b first, then must undo it)
TOWER = {
    "name": "tower",
    "features": ["on_a_b", "on_b_c", "clear_a", "clear_b", "clear_c", "hold_a", "hold_b", "free"],
    "initial_state": {"clear_a": 1, "clear_b": 1, "clear_c": 1, "free": 1},
    "actions": [
        {
            "name": "pick_a",
            "effects": {"hold_a": 1, "clear_a": 0, "free": 0},
            "condition": "clear_a == 1 and free == 1",
        },
        {
            "name": "pick_b",
            "effects": {"hold_b": 1, "clear_b": 0, "free": 0},
            "condition": "clear_b == 1 and free == 1",
        },
        {
            "name": "put_a_b",
            "effects": {"on_a_b": 1, "clear_a": 1, "free": 1, "hold_a": 0, "clear_b": 0},
            "condition": "hold_a == 1 and clear_b == 1",
        },
        {
            "name": "put_b_c",
            "effects": {"on_b_c": 1, "clear_b": 1, "free": 1, "hold_b": 0, "clear_c": 0},
            "condition": "hold_b == 1 and clear_c == 1",
        },
        {
            "name": "drop_a",
            "effects": {"clear_a": 1, "free": 1, "hold_a": 0},
            "condition": "hold_a == 1",
        },
        {
            "name": "drop_b",
            "effects": {"clear_b": 1, "free": 1, "hold_b": 0},
            "condition": "hold_b == 1",
        },
        {
            "name": "lift_a_b",
            "effects": {"hold_a": 1, "clear_b": 1, "on_a_b": 0, "clear_a": 0, "free": 0},
            "condition": "on_a_b == 1 and clear_a == 1 and free == 1",
        },
        {
            "name": "lift_b_c",
            "effects": {"hold_b": 1, "clear_c": 1, "on_b_c": 0, "clear_b": 0, "free": 0},
            "condition": "on_b_c == 1 and clear_b == 1 and free == 1",
        },
    ],
    "noise": {"model": "none"},
    "episode_length": 12,
    "goal": {"on_a_b": 1, "on_b_c": 1},
}


def true_model(world) -> ActionModel:
    iface = WorldInterface.of(world)
    from mep_ros.core.conditions import Unit

    conds = [
        (
            "all",
            [
                (world.feature_index[u.feature], u.value)
                for u in (
                    a.condition.children if not isinstance(a.condition, Unit) else [a.condition]
                )
            ],
        )
        for a in world.actions
    ]
    return ActionModel.of(iface.effects, conds)


def test_plan_over_the_true_model_is_the_oracle_plan() -> None:
    w = world_from_dict(TOWER)
    steps = plan(true_model(w), w.initial_state, [(w.feature_index[f], v) for f, v in w.goal])
    assert steps is not None and len(steps) == len(shortest_plan(w)) == 4
    assert [w.actions[a].name for a in steps] == ["pick_b", "put_b_c", "pick_a", "put_a_b"]
    lit, action = next_step(
        true_model(w), w.initial_state, [(w.feature_index[f], v) for f, v in w.goal]
    )
    assert w.actions[action].name == "pick_b" and lit == (w.feature_index["hold_b"], 1)


def test_unknown_conditions_are_never_planned_and_failures_are_avoided() -> None:
    w = world_from_dict(TOWER)
    m = true_model(w)
    goal = [(w.feature_index["on_b_c"], 1)]
    conds = list(m.conditions)
    conds[1] = ("unknown", ())  # pick_b never worked
    assert plan(ActionModel(m.effects, tuple(conds)), w.initial_state, goal) is None
    # pick_b just failed from this very state: it is not planned from here again (no other plan
    # exists)
    assert plan(m, w.initial_state, goal, avoid=[(1, w.initial_state)]) is None
    assert plan(m, w.initial_state, goal, avoid=[(1, w.initial_state + 1)]) is not None


def test_a_plan_never_comes_back_to_where_its_action_failed() -> None:
    # features door_closed (0), cart_docked (1), label_read (2), shipped (3): read needs the door
    # open, parking the cart needs it closed, shipping needs the label and the cart. A read failed
    # with the door open and the cart docked (a reader that fails at random does that): closing and
    # reopening the door returns to that very state, where the read stays barred, so that loop is
    # no plan; the plan that parks the cart first reads from a state it has not failed at.
    close, open_, park, dock, read, ship = range(6)
    m = ActionModel.of(
        [((0, 1),), ((0, 0),), ((1, 0),), ((1, 1),), ((2, 1),), ((3, 1),)],
        [
            ("none", ()),
            ("all", ((0, 1),)),
            ("all", ((0, 1),)),
            ("none", ()),
            ("all", ((0, 0),)),
            ("all", ((1, 1), (2, 1))),
        ],
    )
    failed_at = 0b0010  # door open, cart docked, no label
    goal = [(3, 1)]
    assert plan(m, failed_at, goal) == [read, ship]
    steps = plan(m, failed_at, goal, avoid=[(read, failed_at)])
    assert steps == [close, park, open_, read, dock, ship], steps
    # after the door is closed, the next step is to park (not to reopen the door and loop)
    closed = 0b0011
    assert next_step(m, closed, goal, avoid=[(read, failed_at)]) == ((1, 0), park)
    assert next_step(m, closed, goal) == ((0, 0), open_)  # nothing failed: reopen and read


def test_the_learner_reaches_a_goal_listed_against_its_order(tmp_path: Path) -> None:
    w = world_from_dict(TOWER)
    agent = MepAgent(WorldInterface.of(w), MepConfig(), seed=3)
    agent.train(LocalPort(w.copy()), steps=600)
    env = w.copy()
    env.reset(seed=1)
    r = agent.pursue(dict(w.goal), LocalPort(env), w.episode_length)
    assert r.success and r.steps == 4, r
    assert r.actions == ["pick_b", "put_b_c", "pick_a", "put_a_b"]

    c = compare(agent.conditions(), w)
    assert c.recall > 0.5 and c.exact >= 2, c.to_dict()
    lib = tmp_path / "lib.json"
    save_library(agent, lib)
    wf = tmp_path / "tower.yaml"
    import yaml

    wf.write_text(yaml.safe_dump(TOWER, sort_keys=False))
    r = subprocess.run(
        [*MEP, "library", "compare", str(lib), "--world", str(wf), "--json"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert (out["exact"], out["n_actions"], out["precision"], out["recall"]) == (
        c.exact,
        8,
        c.precision,
        c.recall,
    )


def test_compare_counts_a_wrong_literal() -> None:
    w = world_from_dict(TOWER)
    rows = [
        {"action": "pick_a", "form": "all", "literals": [["clear_a", 1], ["clear_c", 1]]},
        {"action": "pick_b", "form": "all", "literals": [["clear_b", 1], ["free", 1]]},
    ]
    c = compare(rows, w)
    assert c.exact == 1  # pick_b; pick_a has a stand-in, the others are unknown
    assert c.both == 3 and c.precision == 3 / 4 and c.recall == 3 / 16


def _lifts(n_lifts: int, floors: int) -> ActionModel:
    """``n_lifts`` independent lifts (features: lift i at floor k, then served i): move between any
    two floors, serve at the top floor."""
    effects, conds = [], []

    def at(i: int, k: int) -> int:
        return i * (floors + 1) + k

    for i in range(n_lifts):
        for k in range(floors):
            for j in range(floors):
                if j != k:
                    effects.append([(at(i, j), 1), (at(i, k), 0)])
                    conds.append(("all", [(at(i, k), 1)]))
        effects.append([(at(i, floors), 1)])
        conds.append(("all", [(at(i, floors - 1), 1)]))
    return ActionModel.of(effects, conds)


def test_independent_goal_parts_are_planned_apart_and_joined():
    """Three lifts of 8 floors: three searches of a few states each (one per lift: no feature
    shared) give the shortest plan of the whole within 200 expansions (their product has 9^3
    states)."""
    from mep_ros.core.model_plan import independent_parts

    floors = 8
    model = _lifts(3, floors)
    goal = [(i * (floors + 1) + floors, 1) for i in range(3)]
    start = sum(1 << (i * (floors + 1)) for i in range(3))
    parts = independent_parts(model, goal)
    assert parts == [[g] for g in goal]
    steps = plan(model, start, goal, max_expansions=200)
    assert steps is not None and len(steps) == 6  # per lift: move to the top floor, serve
    state = start
    for a in steps:
        for f, v in model.effects[a]:
            state = state | (1 << f) if v else state & ~(1 << f)
    assert all((state >> f) & 1 == v for f, v in goal)
    # a shared feature joins the parts: lift 0's serving also needs lift 1 at its top floor
    effects = list(model.effects)
    conds = list(model.conditions)
    served0 = floors * (floors - 1)
    conds[served0] = ("all", ((floors - 1, 1), (floors + 1 + floors - 1, 1)))
    joined = independent_parts(ActionModel.of(effects, conds), goal)
    assert joined == [goal[:2], goal[2:]]
