"""Every validation error path of the world-file loader names the file, the entry and the field."""

from __future__ import annotations

import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mep_ros.core.conditions import parse_expression
from mep_ros.core.errors import ConditionSyntaxError, MepError, WorldFileError
from mep_ros.core.world_file import load_world, world_from_dict, world_from_text

BASE = {
    "version": 1,
    "name": "tiny",
    "features": ["a", "b", "c"],
    "actions": [
        {"name": "get_a", "effects": {"a": 1}},
        {"name": "make_b", "effects": {"b": 1}, "condition": "a == 1"},
        {
            "name": "make_c",
            "effects": {"c": 1, "a": 0},
            "condition": {"all": ["a == 1", {"any": ["b == 1", "c == 1"]}]},
        },
    ],
    "episode_length": 10,
    "goal": {"c": 1},
}


def mutate(path, value):
    d = copy.deepcopy(BASE)
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


def test_base_loads():
    w = world_from_dict(BASE, "tiny.yaml")
    assert w.n_features == 3 and w.applicable(0b011, 2) and not w.applicable(0b001, 2)


@pytest.mark.parametrize(
    "path,value,pattern",
    [
        (("name",), KeyError, r"tiny\.yaml: missing required field 'name'"),
        (("features",), KeyError, "missing required field 'features'"),
        (("actions",), KeyError, "missing required field 'actions'"),
        (("goal",), KeyError, "missing required field 'goal'"),
        (("episode_length",), KeyError, "missing required field 'episode_length'"),
        (("version",), 2, "unsupported schema version 2"),
        (("name",), "has space", "name: expected a name"),
        (("features",), [], "features: expected a non-empty list"),
        (("features",), ["a", "a"], r"features\[1\]: duplicate feature name 'a'"),
        (("features",), ["a", "2b"], r"features\[1\]: expected a name"),
        (("actions", 1, "name"), "get_a", "action 'get_a'.name: duplicate action name"),
        (
            ("actions", 1, "condition"),
            "wod == 1",
            r"action 'make_b'\.condition: unknown feature 'wod'",
        ),
        (("actions", 1, "condition"), "a === 1", r"action 'make_b'\.condition: .*"),
        (("actions", 1, "condition"), "a == 1 and", "unexpected end of expression"),
        (("actions", 1, "condition"), "(a == 1", "missing"),
        (("actions", 1, "condition"), "a == x", "expected an integer"),
        (("actions", 1, "condition"), {"every": ["a == 1"]}, "exactly one key, 'all' or 'any'"),
        (("actions", 1, "condition"), 5, "a condition must be a string"),
        (("actions", 1, "effects"), {"zz": 1}, r"action 'make_b'\.effects: unknown feature 'zz'"),
        (("actions", 1, "effects"), {"b": 2}, r"effects\.b: features are binary"),
        (("actions", 1, "effects"), {}, "non-empty mapping"),
        (("actions", 1, "effects"), KeyError, "action 'make_b': missing required field 'effects'"),
        (("actions", 1, "primary"), "zz", r"primary: unknown feature 'zz'"),
        (("actions", 1, "colour"), "red", r"action 'make_b': unknown field\(s\) \['colour'\]"),
        (("actions", 0), "get_a", r"actions\[0\]: expected a mapping"),
        (("noise",), {"model": "gauss"}, "unknown noise model 'gauss'"),
        (("noise",), {"p": 2}, "expected a probability"),
        (("noise",), {"model": "none", "sigma": 1}, r"noise: unknown field\(s\) \['sigma'\]"),
        (("episode_length",), 0, "episode_length: expected a positive integer"),
        (("episode_length",), "ten", "episode_length: expected a positive integer"),
        (("goal",), {"d": 1}, r"goal\.d: unknown feature 'd'; features: a, b"),
        (("goal",), {"c": 3}, r"goal\.c: features are binary"),
        (("initial_state",), {"q": 1}, "initial_state: unknown feature 'q'"),
        (("curriculum",), [{"a": 1}, {"x": 1}], r"curriculum\[1\]\.x: unknown feature 'x'"),
        (("colour",), "red", r"unknown top-level field\(s\) \['colour'\]"),
        (("dag",), "yes", "dag: expected true or false"),
    ],
)
def test_validation_errors(path, value, pattern):
    with pytest.raises(WorldFileError, match=pattern) as e:
        world_from_dict(mutate(path, value), "tiny.yaml")
    assert str(e.value).startswith("tiny.yaml")


def test_cycle_refused_when_dag():
    d = mutate(("actions", 0, "condition"), "c == 1")
    world_from_dict(d, "cyc.yaml")  # cycles are allowed unless the file says dag: true
    d["dag"] = True
    with pytest.raises(WorldFileError, match="cycle: .*a -> .*a"):
        world_from_dict(d, "cyc.yaml")


def test_yaml_syntax_error_names_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nfeatures: [a, b\nactions: []\n")
    with pytest.raises(WorldFileError, match=r"bad\.yaml: invalid YAML at line \d+"):
        load_world(p)


def test_not_a_mapping_and_binary_file(tmp_path):
    with pytest.raises(WorldFileError, match="must be a YAML mapping"):
        world_from_text("- a\n- b\n", "list.yaml")
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(WorldFileError, match="not UTF-8"):
        load_world(p)


def test_unsafe_yaml_tags_refused():
    with pytest.raises(
        WorldFileError,
        match=r"evil\.yaml: line 1, column 7: tag '.*python/object/apply:os.system' is not allowed",
    ):
        world_from_text("name: !!python/object/apply:os.system ['echo hi']\n", "evil.yaml")
    with pytest.raises(
        WorldFileError, match="invalid YAML"
    ):  # a tagged scalar: no safe constructor for it
        world_from_text("name: !!python/name:os.system x\n", "evil.yaml")


def test_expression_grammar():
    c = parse_expression("a == 1 and (b == 1 or c != 1)")
    assert str(c) == "a == 1 and (b == 1 or c != 1)"
    with pytest.raises(ConditionSyntaxError, match="unexpected character"):
        parse_expression("a == 1; import os")
    with pytest.raises(ConditionSyntaxError):
        parse_expression("__import__('os')")


def test_comparison_operators():
    idx = {"a": 0}
    from mep_ros.core.conditions import compile_dnf, dnf_holds

    for text, ok0, ok1 in [
        ("a == 1", 0, 1),
        ("a != 1", 1, 0),
        ("a < 1", 1, 0),
        ("a <= 0", 1, 0),
        ("a > 0", 0, 1),
        ("a >= 1", 0, 1),
        ("a >= 0", 1, 1),
        ("a > 1", 0, 0),
    ]:
        dnf = compile_dnf(parse_expression(text), idx)
        assert (dnf_holds(dnf, 0), dnf_holds(dnf, 1)) == (bool(ok0), bool(ok1)), text


def test_deep_nesting_is_an_error_not_a_crash():
    text = "(" * 5000 + "a == 1" + ")" * 5000
    d = mutate(("actions", 1, "condition"), text)
    with pytest.raises(MepError):
        world_from_dict(d, "deep.yaml")


# --------------------------------------------------------------------------- fuzzing
yaml_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 3),
    st.text(max_size=12),
    st.sampled_from(["a == 1", "b", "toggle", "a == 1 or (", "all", "any"]),
)
yaml_values = st.recursive(
    yaml_scalars,
    lambda kids: st.one_of(
        st.lists(kids, max_size=4),
        st.dictionaries(
            st.sampled_from(["all", "any", "a", "b", "name", "effects", "condition"])
            | st.text(max_size=6),
            kids,
            max_size=4,
        ),
    ),
    max_leaves=20,
)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(
        [
            ("name",),
            ("features",),
            ("actions",),
            ("actions", 1),
            ("actions", 1, "condition"),
            ("actions", 1, "effects"),
            ("goal",),
            ("noise",),
            ("episode_length",),
            ("curriculum",),
            ("initial_state",),
            ("version",),
        ]
    ),
    yaml_values,
)
def test_fuzz_structured(path, value):
    """Any field replaced by any YAML value: loads, or raises a MepError with a message."""
    try:
        world_from_dict(mutate(path, value), "fuzz.yaml")
    except MepError as e:
        assert str(e)


@settings(max_examples=400, deadline=None)
@given(st.text(max_size=300))
def test_fuzz_text(text):
    """Arbitrary text as a world file: loads, or raises a MepError; nothing else escapes."""
    try:
        world_from_text(text, "fuzz.yaml")
    except MepError as e:
        assert str(e)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="ab()=!<>01 andor", max_size=60))
def test_fuzz_expressions(text):
    try:
        parse_expression(text)
    except MepError as e:
        assert str(e)


def test_fuzz_mutated_yaml_text():
    """Byte-level mutations of a real world file (seeded): load or MepError."""
    import random

    text = yaml.safe_dump(BASE)
    rng = random.Random(0)
    for _ in range(500):
        chars = list(text)
        for _ in range(rng.randint(1, 5)):
            i = rng.randrange(len(chars))
            op = rng.random()
            if op < 0.4:
                chars[i] = rng.choice("[]{}:,-'\"! \n#&*ab01")
            elif op < 0.7:
                del chars[i]
            else:
                chars.insert(i, rng.choice("[]{}:,-'\" \nab01"))
        try:
            world_from_text("".join(chars), "mut.yaml")
        except MepError:
            pass
