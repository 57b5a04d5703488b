"""Node parameters over the core validator, without a node: descriptors, refusals, the learner's
parameters."""

from __future__ import annotations

import pytest

from mep_ros.core.errors import ConfigError
from mep_ros.core.learner import VARIANTS, MepConfig
from mep_ros.core.params import choice, integer, number, text
from mep_ros.ros.process.params import Param
from mep_ros.ros.skill.params import PARAMS, TRAIN_STEPS, learner_params


def test_descriptor_carries_the_spec():
    p = Param("history_depth", integer(10, "kept transitions", min=1, max=100))
    d = p.descriptor()
    assert (
        d.read_only
        and d.description == "kept transitions (allowed: an integer in [1, 100]; default 10)"
    )
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (
        1,
        100,
    ) and not d.floating_point_range
    f = Param("delay", number(0.0, "seconds", min=0.0), dynamic=True).descriptor()
    assert (
        not f.read_only
        and f.floating_point_range[0].from_value == 0.0
        and f.floating_point_range[0].to_value == 1e308
    )
    open_bound = Param(
        "delta", number(0.1, "threshold", min=0.0, max=1.0, max_open=True)
    ).descriptor()
    assert (
        open_bound.floating_point_range[0].to_value == 1.0
        and "a number in [0.0, 1.0)" in open_bound.description
    )
    assert not Param("world", text("mining", "name")).descriptor().integer_range
    assert (
        "one of 'a', 'b'" in Param("mode", choice("a", ("a", "b"), "mode")).descriptor().description
    )


def test_check_names_the_node_and_parameter():
    p = Param("noise", number(-1.0, "override", min=-1.0, max=1.0))
    assert p.check(1, "world_sim") == 1.0 and isinstance(p.check(1, "world_sim"), float)
    with pytest.raises(
        ConfigError,
        match=r"^world_sim\.noise: got 2\.0; allowed: a number in \[-1\.0, 1\.0\] "
        r"\(default -1\.0\)$",
    ):
        p.check(2.0, "world_sim")


def test_learner_parameters_are_mepconfigs_specs_with_the_variants_defaults():
    for variant, config in VARIANTS.items():
        params = {p.name: p for p in learner_params(variant)}
        assert list(params) == [r["name"] for r in MepConfig.describe()]
        assert {n: p.default for n, p in params.items()} == config.to_dict()
        assert all(type(p.default) is float for p in params.values() if p.spec.kind == "float")
    params = {p.name: p for p in learner_params("mep")}
    assert (
        params["max_depth"].default == 4 and "(MepConfig.max_depth)" in params["max_depth"].spec.doc
    )
    assert params["delta"].spec.max_open and not params["delta"].dynamic
    with pytest.raises(
        ConfigError, match=r"^skill_server\.delta: got 1\.0; allowed: a number in \[0\.0, 1\.0\)"
    ):
        params["delta"].check(1.0, "skill_server")
    steps = params["train_steps"]  # the one read at each request: its own, narrower range
    assert steps.dynamic and (steps.spec.min, steps.spec.max) == (
        TRAIN_STEPS.spec.min,
        TRAIN_STEPS.spec.max,
    ) == (1, 10**7)
    assert not {p.name for p in PARAMS} & set(params), "one name per setting"
