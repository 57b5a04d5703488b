"""The one settings validator (mep_ros.core.params): each rule, the one message shape, describe,
checked dataclasses."""

from __future__ import annotations

import dataclasses
import math

import pytest

from mep_ros.core.errors import ConfigError
from mep_ros.core.params import (
    check_all,
    checked_dataclass,
    choice,
    describe,
    flag,
    from_mapping,
    integer,
    number,
    text,
)


def _refused(spec, value, where="Owner.name"):
    with pytest.raises(ConfigError) as e:
        spec.check(value, where)
    return str(e.value)


def test_integer_rules():
    s = integer(3, "tries", min=1, max=10)
    assert [s.check(v, "O.n") for v in (1, 3, 10)] == [1, 3, 10]
    for bad in (0, 11, True, 2.0, "3", None):
        assert not s.accepts(bad), bad
    assert integer(0, "x", min=0).accepts(10**30) and integer(0, "x").accepts(-5)
    assert (
        integer(0, "x", max=4).allowed() == "an integer <= 4"
        and integer(0, "x").allowed() == "an integer"
    )
    assert _refused(integer(1, "x", min=1, max=10), 2**400).startswith(
        "Owner.name: got an integer of 401 bits;"
    )


def test_number_rules_bounds_open_and_finite():
    s = number(0.1, "threshold", min=0.0, max=1.0, max_open=True)
    assert s.check(0, "O.n") == 0.0 and isinstance(s.check(0, "O.n"), float)  # an int is widened
    assert s.check(0.999, "O.n") == 0.999
    for bad in (1.0, 1, -0.01, math.nan, math.inf, True, "0.5", None):
        assert not s.accepts(bad), bad
    lo_open = number(1.5, "growth", min=1.0, min_open=True)
    assert not lo_open.accepts(1.0) and lo_open.accepts(1e300) and not lo_open.accepts(math.inf)
    assert number(0.0, "x").accepts(-1e300) and not number(0.0, "x").accepts(-math.inf)
    assert s.allowed() == "a number in [0.0, 1.0)" and lo_open.allowed() == "a number in (1.0, inf)"
    assert number(0.0, "x").allowed() == "a number in (-inf, inf)"


def test_flag_choice_and_text_rules():
    f = flag(True, "on")
    assert f.check(False, "O.n") is False and not f.accepts(1) and not f.accepts("true")
    c = choice("svm", ("svm", "logistic"), "model")
    assert (
        c.check("logistic", "O.n") == "logistic" and not c.accepts("tree") and not c.accepts(None)
    )
    assert c.allowed() == "one of 'svm', 'logistic'"
    empty = choice("", ("", "none"), "override")  # '' is a choice and shows as one
    assert empty.accepts("") and empty.allowed() == "one of '', 'none'"
    t = text("", "path")
    assert t.check("a/b", "O.n") == "a/b" and not t.accepts(3) and t.allowed() == "a string"


def test_one_message_shape_names_owner_value_allowed_and_default():
    assert (
        _refused(number(0.5, "g", min=0.0, max=1.0), 1.5, "MepConfig.probe")
        == "MepConfig.probe: got 1.5; allowed: a number in [0.0, 1.0] (default 0.5)"
    )
    assert (
        _refused(choice("a", ("a", "b"), "c"), "z", "world_sim.mode")
        == "world_sim.mode: got 'z'; allowed: one of 'a', 'b' (default 'a')"
    )
    assert (
        _refused(flag(False, "f"), "yes")
        == "Owner.name: got 'yes'; allowed: true or false (default False)"
    )
    assert (
        _refused(integer(None, "n", min=1, max=4096), 0)
        == "Owner.name: got 0; allowed: an integer in [1, 4096]"
    )
    long = _refused(text("", "t"), ["x"] * 1000)
    assert long == "Owner.name: got a list of 1000 item(s); allowed: a string (default '')"


def test_a_bad_declaration_is_refused_at_once():
    with pytest.raises(ValueError, match="default 0 is outside an integer >= 1"):
        integer(0, "x", min=1)
    with pytest.raises(ValueError, match="default 'c'"):
        choice("c", ("a", "b"), "x")


def test_coerce_only_where_nothing_is_lost():
    assert integer(0, "x").coerce(3.0) == 3 and integer(0, "x").coerce(3.5) == 3.5
    assert number(0.0, "x").coerce(2) == 2.0 and number(0.0, "x").coerce(True) is True
    assert flag(True, "x").coerce(1) == 1


@checked_dataclass
class _Demo:
    """A checked dataclass as the package declares them."""

    n: int = integer(2, "count", min=1)
    rate: float = number(0.5, "rate", min=0.0, max=1.0)
    mode: str = choice("a", ("a", "b"), "mode")
    on: bool = flag(True, "switch")

    def __post_init__(self) -> None:
        if self.mode == "b" and self.n > 5:
            raise ConfigError(f"_Demo.n: got {self.n}; allowed: an integer <= 5 with mode 'b'")


def test_settings_class_is_frozen_validated_and_keeps_its_own_rules():
    d = _Demo()
    assert (d.n, d.rate, d.mode, d.on) == (2, 0.5, "a", True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.n = 3  # type: ignore[misc]
    with pytest.raises(
        ConfigError,
        match=r"^_Demo\.rate: got 2; allowed: a number in \[0\.0, 1\.0\] \(default 0\.5\)$",
    ):
        _Demo(rate=2)
    with pytest.raises(ConfigError, match=r"^_Demo\.n: got 0;"):
        dataclasses.replace(d, n=0)  # replace validates too
    with pytest.raises(ConfigError, match="with mode 'b'"):
        _Demo(mode="b", n=6)  # the class's own cross-field rule runs after the fields'
    assert _Demo(rate=1).rate == 1  # accepted as given (no silent rewrite of the value)


def test_describe_rows_and_from_mapping():
    rows = {r["name"]: r for r in describe(_Demo)}
    assert list(rows) == ["n", "rate", "mode", "on"]
    assert rows["n"] == {
        "name": "n",
        "kind": "int",
        "default": 2,
        "allowed": "an integer >= 1",
        "doc": "count",
        "min": 1,
        "max": None,
        "choices": (),
    }
    assert (
        rows["rate"]["min"] == 0.0
        and rows["rate"]["max"] == 1.0
        and rows["mode"]["choices"] == ("a", "b")
    )
    assert from_mapping(_Demo, {"n": 4.0, "rate": 1}) == _Demo(n=4, rate=1.0)
    with pytest.raises(
        ConfigError, match=r"^_Demo: unknown field\(s\) bogus; known: mode, n, on, rate$"
    ):
        from_mapping(_Demo, {"bogus": 1})
    with pytest.raises(ConfigError, match="expected a mapping, got list"):
        from_mapping(_Demo, [1])


def test_check_all_for_function_arguments():
    declared = {
        "nodes": integer(100, "features", min=1, max=4096),
        "lam": number(2.0, "rate", min=0.0, min_open=True),
    }
    check_all("random_world_dict", declared, {"nodes": 10, "lam": 0.5})
    with pytest.raises(
        ConfigError, match=r"^random_world_dict\.lam: got 0\.0; allowed: a number in \(0\.0, inf\)"
    ):
        check_all("random_world_dict", declared, {"nodes": 10, "lam": 0.0})
    assert [r["name"] for r in describe(declared)] == ["nodes", "lam"]


def test_the_package_settings_use_it():
    from mep_ros.core.baselines import MctsConfig, QLearningConfig, RrtConfig
    from mep_ros.core.generator import DEEP_DEFAULTS, DeepOptions, random_world_dict
    from mep_ros.core.learner import MepConfig

    for cls in (MepConfig, MctsConfig, RrtConfig, QLearningConfig, DeepOptions):
        rows = describe(cls)
        assert rows and all(r["doc"] and r["allowed"] for r in rows), cls
        assert [r["name"] for r in rows] == [f.name for f in dataclasses.fields(cls)], cls
    assert DEEP_DEFAULTS == dataclasses.asdict(DeepOptions())
    assert MepConfig.describe() == describe(MepConfig)
    with pytest.raises(
        ConfigError,
        match=r"^random_world_dict\.nodes: got 4097; allowed: an integer in \[1, 4096\]",
    ):
        random_world_dict(4097, 0)
