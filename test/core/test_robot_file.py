"""Robot files: the demo file loads; malformed files fail with one line naming the file, the entry
and the field."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from mep_ros.core.robot_file import RobotFileError, load_robot, parse_predicate
from mep_ros.core.robot_spec import Predicate

from ..kit.paths import REPO

TABLETOP = REPO / "config" / "robots" / "tabletop.yaml"


def _data() -> dict:
    return yaml.safe_load(TABLETOP.read_text())


def _feature(d: dict, name: str) -> dict:
    return next(f for f in d["features"] if f["name"] == name)


def _action(d: dict, name: str) -> dict:
    return next(a for a in d["actions"] if a["name"] == name)


def test_tabletop_loads() -> None:
    spec = load_robot(TABLETOP)
    iface = spec.interface()
    assert iface.features == ("arm_at_cup", "holding", "cup_on_shelf", "area_clear")
    assert iface.actions == ("grasp", "release", "move_to_cup", "move_to_shelf")
    assert iface.effects[2] == ((0, 1),) and iface.effects[3] == ((0, 0),)
    assert iface.goal == (("cup_on_shelf", 1),)
    assert spec.reset.call is not None and spec.reset.call.name == "cell/reset"
    move = spec.actions[2]
    assert move.call.kind == "action" and move.call.request == {"order": 1}
    assert not move.guard_holds(0b0000) and move.guard_holds(0b1000)
    assert [t for t, _ in spec.topics()] == [
        "joint_states",
        "cup/in_gripper",
        "shelf/weight",
        "safety/area_clear",
    ]
    assert spec.training.steps > 0 and spec.training.episodes == 10


@pytest.mark.parametrize(
    "text, value, want",
    [
        ("truthy", 0.0, False),
        ("falsy", False, True),
        ("== 3", 3, True),
        ("!= idle", "busy", True),
        ("> 0.1", 0.25, True),
        ("<= 2", 2.5, False),
        ("in [a, b]", "b", True),
        ("between [0.9, 1.1]", 1.0, True),
        ("between [0.9, 1.1]", 1.2, False),
        (">= -1", -1, True),
    ],
)
def test_predicates(text: str, value: object, want: bool) -> None:
    assert parse_predicate(text, "here")(value) is want


def test_default_predicate_is_truthy() -> None:
    assert parse_predicate(None, "here") == Predicate("truthy")


def _del(d: dict, *path: object) -> None:
    node = d
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]


# (id, mutation, the entry and field the one-line error must name, needs the ROS interfaces)
def _m(fn):
    def apply(d: dict) -> dict:
        d = copy.deepcopy(d)
        fn(d)
        return d

    return apply


CASES = [
    (
        "unknown_type",
        _m(lambda d: _feature(d, "holding").update(type="std_msgs/msg/Boolean")),
        "feature 'holding'.type",
        "std_msgs/msg/Boolean",
        True,
    ),
    (
        "package_not_installed",
        _m(lambda d: _feature(d, "holding").update(type="gripper_msgs/msg/State")),
        "feature 'holding'.type",
        "not installed",
        True,
    ),
    (
        "bad_field_path",
        _m(lambda d: _feature(d, "arm_at_cup").update(field="positon[0]")),
        "feature 'arm_at_cup'.field",
        "positon",
        True,
    ),
    (
        "field_not_a_value",
        _m(lambda d: _feature(d, "arm_at_cup").update(field="position")),
        "feature 'arm_at_cup'.field",
        "sequence<double>",
        True,
    ),
    (
        "index_into_scalar",
        _m(lambda d: _feature(d, "holding").update(field="data[0]")),
        "feature 'holding'.field",
        "not a sequence",
        True,
    ),
    (
        "field_path_syntax",
        _m(lambda d: _feature(d, "holding").update(field="data..x")),
        "feature 'holding'.field",
        "bad field path",
        False,
    ),
    (
        "missing_effect",
        _m(lambda d: _del(_action(d, "grasp"), "effects")),
        "action 'grasp'",
        "effects",
        False,
    ),
    (
        "unknown_feature_in_guard",
        _m(lambda d: _action(d, "move_to_cup").update(allowed="area_clr == 1")),
        "action 'move_to_cup'.allowed",
        "area_clr",
        False,
    ),
    (
        "duplicate_feature",
        _m(lambda d: d["features"].append(copy.deepcopy(_feature(d, "holding")))),
        "feature 'holding'.name",
        "duplicate",
        False,
    ),
    (
        "duplicate_action",
        _m(lambda d: d["actions"].append(copy.deepcopy(_action(d, "grasp")))),
        "action 'grasp'.name",
        "duplicate",
        False,
    ),
    (
        "unknown_feature_in_effect",
        _m(lambda d: _action(d, "release").update(effects={"gripper_open": 1})),
        "action 'release'.effects.gripper_open",
        "unknown feature",
        False,
    ),
    (
        "toggle_effect",
        _m(lambda d: _action(d, "release").update(effects={"holding": "toggle"})),
        "action 'release'.effects.holding",
        "0 or 1",
        False,
    ),
    (
        "service_and_action",
        _m(lambda d: _action(d, "grasp").update(action="arm/move")),
        "action 'grasp'",
        "exactly one of 'service' or 'action'",
        False,
    ),
    (
        "bad_predicate",
        _m(lambda d: _feature(d, "cup_on_shelf").update(predicate="~= 0.1")),
        "feature 'cup_on_shelf'.predicate",
        "unknown predicate",
        False,
    ),
    (
        "number_predicate_on_bool",
        _m(lambda d: _feature(d, "holding").update(predicate="> 0.5")),
        "feature 'holding'.predicate",
        "compares numbers",
        True,
    ),
    (
        "unknown_request_field",
        _m(lambda d: _action(d, "grasp").update(request={"dat": True})),
        "action 'grasp'.request.dat",
        "no field 'dat'",
        True,
    ),
    (
        "request_value_type",
        _m(lambda d: _action(d, "grasp").update(request={"data": "yes"})),
        "action 'grasp'.request.data",
        "cannot set data",
        True,
    ),
    (
        "goal_on_a_service",
        _m(lambda d: _action(d, "grasp").update(goal={"order": 1})),
        "action 'grasp'.goal",
        "takes 'request:'",
        False,
    ),
    (
        "unknown_success_field",
        _m(lambda d: _action(d, "grasp").update(success_field="ok")),
        "action 'grasp'.success_field",
        "no field 'ok'",
        True,
    ),
    (
        "service_type_on_topic",
        _m(lambda d: _feature(d, "holding").update(type="std_srvs/srv/SetBool")),
        "feature 'holding'.type",
        "package/msg/Type",
        False,
    ),
    (
        "negative_staleness",
        _m(lambda d: _feature(d, "cup_on_shelf").update(stale_after=-1)),
        "feature 'cup_on_shelf'.stale_after",
        "seconds",
        False,
    ),
    (
        "reset_unknown_action",
        _m(lambda d: d.update(reset=["grasp", "go_home"])),
        "reset.actions[1]",
        "go_home",
        False,
    ),
    (
        "goal_unknown_feature",
        _m(lambda d: d.update(goal={"cup_on_table": 1})),
        "goal.cup_on_table",
        "unknown feature",
        False,
    ),
    (
        "unknown_action_field",
        _m(lambda d: _action(d, "grasp").update(timout=2)),
        "action 'grasp'",
        "timout",
        False,
    ),
    (
        "bad_topic_name",
        _m(lambda d: _feature(d, "holding").update(topic="cup in gripper")),
        "feature 'holding'.topic",
        "ROS name",
        False,
    ),
    ("no_budget", _m(lambda d: d.update(training={"steps": 0})), "training", "budget", False),
    (
        "until_learned_not_bool",
        _m(lambda d: d.update(training={"steps": 500, "until_learned": "yes"})),
        "training.until_learned",
        "true or false",
        False,
    ),
]


def _error(tmp_path: Path, data: object, ros: bool) -> str:
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(RobotFileError) as info:
        spec = load_robot(path)
        if ros:
            from mep_ros.ros.robot.resolve import resolve

            resolve(spec)
    return str(info.value)


@pytest.mark.parametrize("case, mutate, entry, detail, ros", CASES, ids=[c[0] for c in CASES])
def test_malformed_robot_file(
    tmp_path: Path, case: str, mutate, entry: str, detail: str, ros: bool
) -> None:
    if ros:
        pytest.importorskip("rclpy")
    text = _error(tmp_path, mutate(_data()), ros)
    assert "\n" not in text, text
    assert text.startswith(str(tmp_path / "robot.yaml") + ": "), text
    assert entry in text, text
    assert detail in text, text


def test_invalid_yaml(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text("name: x\nfeatures: [a\n")
    with pytest.raises(RobotFileError, match=r"robot.yaml: invalid YAML at line \d+"):
        load_robot(path)


@pytest.mark.parametrize(
    "extra, refused",
    [
        ("x_anchor: &d cell\nx_alias: *d\n", "anchors and aliases are not allowed in robot files"),
        ("goal: {cup_on_shelf: true}\n", "duplicate key 'goal'"),
        (
            "x_set: !!set {steps: null}\n",
            "tag 'tag:yaml.org,2002:set' is not allowed in robot files",
        ),
    ],
)
def test_a_robot_file_is_read_by_the_strict_loader_of_world_files(
    tmp_path: Path, extra: str, refused: str
) -> None:
    """Aliases (a bomb's tool), duplicate keys (the last one silently won before) and tagged
    collections are refused with the line, as in world files."""
    p = tmp_path / "robot.yaml"
    p.write_text(TABLETOP.read_text() + extra)
    with pytest.raises(RobotFileError) as e:
        load_robot(p)
    assert refused in str(e.value) and f"{p}: line " in str(e.value), str(e.value)


def test_board_staleness_and_guard_reason() -> None:
    from mep_ros.core.robot_state import FeatureBoard, guard_reason

    spec = load_robot(TABLETOP)
    board = FeatureBoard(spec.features)
    assert len(board.stale(0.0)) == 4 and "no message on joint_states yet" in board.stale(0.0)[0]
    for i in range(4):
        board.update(i, i == 3, 10.0)
    assert board.stale(10.4) == [] and board.bits() == 0b1000
    stale = board.stale(10.7)  # cup_on_shelf has stale_after 0.5, the others 1.0
    assert stale == [
        "feature 'cup_on_shelf': no message on shelf/weight for 0.7 s (stale_after 0.5 s)"
    ]
    assert board.fresh_since(10.0) and not board.fresh_since(10.1)
    move = spec.actions[2]
    assert guard_reason(move, 0b1000, spec.feature_names) == ""
    why = guard_reason(move, 0b0000, spec.feature_names)
    assert why.startswith(
        "guard of action 'move_to_cup' does not hold: allowed only when area_clear == 1"
    )
    assert "area_clear=0" in why


def test_reset_forms(tmp_path: Path) -> None:
    d = _data()
    d["reset"] = ["release", "move_to_cup"]
    p = tmp_path / "r.yaml"
    p.write_text(yaml.safe_dump(d))
    assert load_robot(p).reset.actions == (1, 2)
    d["reset"] = None
    p.write_text(yaml.safe_dump(d))
    assert load_robot(p).reset.none


def test_training_until_learned_is_read_with_steps_as_the_cap(tmp_path: Path) -> None:
    data = _data()
    data["training"] = {"steps": 700, "until_learned": True}
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    t = load_robot(path).training
    assert t.until_learned and t.steps == 700
    assert not load_robot(_write(tmp_path / "b.yaml", _data())).training.until_learned


def _write(path: Path, data: object) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
