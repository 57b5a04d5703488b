"""The parcel demo cell's physics (examples/parcel_robot.py, no ROS): its goal needs 7 steps, and
its world file agrees.

A breadth-first search over the cell's hidden state (failures and noise off) finds no plan shorter
than the documented 7-step ``PLAN``, which reaches the goal as the robot file reads the sensors; the
in-process world file (``test/examples/data/parcel_world.yaml``) has the same interface as the robot
file, the same shortest plan, and the same successor as the cell for every action in every reachable
state.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

from mep_ros.core.oracle import shortest_plan
from mep_ros.core.port import WorldInterface
from mep_ros.core.robot_file import load_robot
from mep_ros.core.world_file import load_world

from ..kit.paths import EXAMPLES, REPO, load_file

PARCEL = REPO / "config" / "robots" / "parcel.yaml"
WORLD = Path(__file__).resolve().parent / "data" / "parcel_world.yaml"
READINGS = {
    "door_closed": "door_closed",
    "parcel_on_belt": "belt_load",
    "parcel_at_scanner": "beam",
    "label_read": "code",
    "diverter_to_cart": "diverter",
    "cart_docked": "cart_x",
    "parcel_in_cart": "cart_weight",
}


m = load_file(EXAMPLES / "parcel_robot.py")
SPEC = load_robot(PARCEL)


def _call(cell: Any, name: str) -> None:
    def move(target: int) -> None:
        start = cell.start_move(target)
        if start is not None:
            cell.move_step(target, start, 1.0)

    {
        "close_door": lambda: cell.door(True),
        "open_door": lambda: cell.door(False),
        "release_parcel": cell.release,
        "advance_belt": cell.advance,
        "read_label": cell.read,
        "divert_to_cart": lambda: cell.divert(True),
        "divert_to_reject": lambda: cell.divert(False),
        "dock_cart": lambda: move(m.DOCKED),
        "park_cart": lambda: move(m.PARKED),
        "push_parcel": cell.push,
    }[name]()


def _bits(cell: Any) -> int:
    """The state as the robot file reads the sensors (noise off)."""
    r = cell.readings()
    return sum(int(f.predicate(r[READINGS[f.name]])) << i for i, f in enumerate(SPEC.features))


def _act(cell: Any, name: str) -> None:
    """One step as the bridge makes it: refused (no call) when the robot file's guard does not
    hold."""
    a = SPEC.actions[SPEC.interface().actions.index(name)]
    if a.guard_holds(_bits(cell)):
        _call(cell, name)


def _hidden(cell: Any) -> tuple:
    return cell.door_closed, cell.parcel, cell.code, cell.to_cart, cell.cart_pose, cell.cart_x


def _restore(cell: Any, h: tuple) -> None:
    cell.door_closed, cell.parcel, cell.code, cell.to_cart, cell.cart_pose, cell.cart_x = h


def _exact() -> Any:
    cell = m.Cell(seed=0, read_p=1.0, move_p=1.0, flicker=0.0)
    cell.rng.gauss = lambda mu, sigma: mu  # sensor noise off
    return cell


def _goal(cell: Any) -> bool:
    bits = _bits(cell)
    return all((bits >> SPEC.feature_names.index(f)) & 1 == v for f, v in SPEC.goal)


def test_the_goal_needs_the_seven_step_plan() -> None:
    cell = _exact()
    names = SPEC.interface().actions
    start = _hidden(cell)
    depth = {start: 0}
    queue = deque([start])
    found = None
    while queue and found is None:
        h = queue.popleft()
        for name in names:
            _restore(cell, h)
            _act(cell, name)
            nxt = _hidden(cell)
            if nxt not in depth:
                depth[nxt] = depth[h] + 1
                if _goal(cell):
                    found = depth[nxt]
                    break
                queue.append(nxt)
    assert found == len(m.PLAN) == 7
    cell.reset()
    for k, name in enumerate(m.PLAN):
        assert not _goal(cell), f"the goal held after {k} steps"
        _act(cell, name)
    assert _goal(cell)


def test_the_robot_refuses_out_of_order_steps() -> None:
    cell = _exact()
    assert cell.advance() is False  # the door is open
    assert cell.push() == (False, "nothing to push")
    cell.door(True)
    cell.release()
    assert cell.advance() is True
    assert cell.divert(True)[0] is False  # no label yet
    assert cell.push()[0] is False  # the interlock
    assert cell.read()[0] is True and cell.divert(True)[0] is True
    assert cell.push()[0] is False  # the cart is not docked


def test_the_world_file_is_the_cells_physics() -> None:
    world = load_world(WORLD)
    assert WorldInterface.of(world).effects == SPEC.interface().effects
    assert (
        world.features == SPEC.feature_names
        and tuple(a.name for a in world.actions) == SPEC.interface().actions
    )
    assert [world.actions[a].name for a in shortest_plan(world)] == list(m.PLAN)
    cell = _exact()
    seen, queue = {_hidden(cell)}, deque([_hidden(cell)])
    while queue:
        h = queue.popleft()
        for i, name in enumerate(SPEC.interface().actions):
            _restore(cell, h)
            before = _bits(cell)
            _act(cell, name)
            assert world.apply(before, i) == _bits(cell), (name, h)
            if _hidden(cell) not in seen:
                seen.add(_hidden(cell))
                queue.append(_hidden(cell))
    assert len(seen) > 20
