"""Hand-made world files cannot stall or fool the loader: aliases, duplicate keys, long DAG chains,
big worlds."""

from __future__ import annotations

import time

import pytest
import yaml

from mep_ros.core import strict_yaml
from mep_ros.core.errors import WorldFileError
from mep_ros.core.strict_yaml import PyStrictLoader, StrictLoader
from mep_ros.core.world_file import load_world, world_from_dict, world_from_text

from ..kit.worlds import chain_dict, chain_text

HEAD = "name: t\nfeatures: [a, b]\nepisode_length: 5\n"


@pytest.fixture(params=["libyaml", "python"])
def loader(request, monkeypatch):
    """Run the test with both strict loaders (libyaml's parser, and the pure-Python fallback)."""
    if request.param == "python":
        monkeypatch.setattr(strict_yaml, "StrictLoader", PyStrictLoader)
    return request.param


def alias_bomb(levels: int = 9) -> str:
    """A valid-looking world whose conditions nest anchors 9 wide and ``levels`` deep (9**levels
    units)."""
    lines = [
        HEAD.rstrip("\n"),
        "goal: {a: 1}",
        "actions:",
        "- {name: l0, effects: {a: 1}, condition: &l0 "
        "[a==1,a==1,a==1,a==1,a==1,a==1,a==1,a==1,a==1]}",
    ]
    for i in range(1, levels):
        aliases = ",".join([f"*l{i - 1}"] * 9)
        lines.append(f"- {{name: l{i}, effects: {{a: 1}}, condition: &l{i} [{aliases}]}}")
    return "\n".join(lines) + "\n"


def test_strict_loaders_are_safe_loaders():
    assert issubclass(PyStrictLoader, yaml.SafeLoader)
    assert issubclass(StrictLoader, yaml.constructor.SafeConstructor)
    assert not issubclass(
        StrictLoader, (yaml.constructor.FullConstructor, yaml.constructor.UnsafeConstructor)
    )


def test_alias_bomb_refused_fast(loader):
    text = alias_bomb()
    assert (
        len(text.encode()) < 1024
    )  # the bomb was 580 bytes; this one expands to 9**9 units
    t0 = time.process_time()
    with pytest.raises(
        WorldFileError,
        match=r"^bomb\.yaml: line 7, column 42: item 0 of the list is an alias of the node "
        r"anchored at line 6, column 42; anchors and aliases are not allowed",
    ):
        world_from_text(text, "bomb.yaml")
    assert time.process_time() - t0 < 1.0


@pytest.mark.parametrize(
    "text,where",
    [
        (
            "goal: &g {a: 1}\ncurriculum: [*g]\n",
            "line 5, column 13: item 0 of the list is an alias of the node anchored at line 4, "
            "column 7",
        ),
        (
            "description: &d x\nnoise: {model: none, p: 0.0}\ngoal: {a: 1}\n"
            "actions: [{name: x, effects: {a: 1}, condition: *d}]\n",
            "line 7, column 38: the value of 'condition' is an alias of the node anchored at line "
            "4, column 14",
        ),
        (
            "goal: {a: 1}\nactions:\n  - {name: x, effects: &e {a: 1}}\n  - {name: y, effects: "
            "*e}\n",
            "line 7, column 15: the value of 'effects' is an alias of the node anchored at line 6, "
            "column 24",
        ),
    ],
)
def test_aliases_refused_naming_both_places(loader, text, where):
    with pytest.raises(
        WorldFileError, match="^w.yaml: " + where + "; anchors and aliases are not allowed"
    ):
        world_from_text(HEAD + text, "w.yaml")


def test_undefined_alias_and_tagged_collections_refused(loader):
    with pytest.raises(
        WorldFileError, match=r"^w\.yaml: invalid YAML at line 4, column 7: found undefined alias"
    ):
        world_from_text(HEAD + "goal: *g\n", "w.yaml")
    with pytest.raises(
        WorldFileError,
        match=r"^w\.yaml: line 4, column 7: tag 'tag:yaml.org,2002:omap' is not allowed",
    ):
        world_from_text(HEAD + "goal: !!omap [a: 1]\n", "w.yaml")
    with pytest.raises(
        WorldFileError,
        match=r"^w\.yaml: line 4, column 7: tag 'tag:yaml.org,2002:seq' is not allowed",
    ):
        world_from_text(HEAD + "goal: !!seq {a: 1}\n", "w.yaml")
    assert world_from_text(
        HEAD + "goal: !!map {a: 1}\nactions: !!seq [{name: x, effects: {a: 1}}]\n", "w.yaml"
    ).goal


def test_duplicate_top_level_key_names_key_and_lines(loader):
    text = (
        HEAD
        + "actions:\n  - {name: x, effects: {a: 1}}\ngoal: {a: 1}\n"
        + "actions:\n  - {name: y, effects: {b: 1}}\n"
    )
    with pytest.raises(
        WorldFileError,
        match=r"^w\.yaml: line 7, column 1: duplicate key 'actions' \(first at line 4\)",
    ):
        world_from_text(text, "w.yaml")


@pytest.mark.parametrize(
    "effects,where",
    [
        ("{b: 1, b: 0}", "line 7, column 21: duplicate key 'b' (first at line 7)"),
        (
            "\n      a: 1\n      b: 1\n      a: 0",
            "line 10, column 7: duplicate key 'a' (first at line 8)",
        ),
    ],
)
def test_duplicate_key_in_effects_names_key_and_line(loader, effects, where):
    text = HEAD + f"goal: {{a: 1}}\nactions:\n  - name: x\n    effects: {effects}\n"
    with pytest.raises(
        WorldFileError, match="^w.yaml: " + where.replace("(", r"\(").replace(")", r"\)")
    ):
        world_from_text(text, "w.yaml")


def test_duplicate_keys_that_compare_equal_and_merge_keys_refused(loader):
    with pytest.raises(WorldFileError, match=r"duplicate key 'name' \(first at line 1\)"):
        world_from_text("name: t\n'name': u\n", "w.yaml")
    with pytest.raises(WorldFileError, match=r"line 4, column 1: merge key '<<' is not allowed"):
        world_from_text(HEAD + "<<: {goal: {a: 1}}\n", "w.yaml")


def test_a_valid_file_still_loads(loader):
    w = world_from_text(
        HEAD + "goal: {b: 1}\nactions:\n  - {name: x, effects: {a: 1}}\n"
        "  - {name: y, effects: {b: 1}, condition: [a == 1]}\n",
        "w.yaml",
    )
    assert [a.name for a in w.actions] == ["x", "y"] and w.goal == (("b", 1),)
    assert load_world("mining").name == "mining"


def test_dag_chain_of_1000_features_loads():
    w = world_from_text(chain_text(1000), "chain.yaml")
    assert w.dag and w.n_features == 1000


def test_cycle_through_a_long_chain_still_named():
    with pytest.raises(
        WorldFileError,
        match=r"chain\.yaml: dag: .*form a cycle: f0 -> f1 -> f2 -> .* -> f1999 -> f0$",
    ):
        world_from_text(chain_text(2000, back_edge=True), "chain.yaml")


def test_big_world_loads(tmp_path):
    """20,000 features under ``dag: true`` (1.4 MB) load from a file; scripts/bench_world_load.py
    has 100,000."""
    path = tmp_path / "chain.yaml"
    path.write_text(chain_text(20000), encoding="utf-8")
    w = load_world(path)
    assert w.n_features == 20000 and w.dag and w.actions[-1].name == "a19999"


def test_validation_is_linear_in_size():
    """8x the features cost well under 20x the CPU time (~10x measured; the old loader's list
    look-ups: ~60x).

    The collector is paused while timing, as ``world_from_text`` does when loading: its passes over
    a growing heap made the ratio wander between 6.6x and 16.5x on a quiet machine.
    """
    import gc

    def cpu(n: int) -> float:
        data, best = chain_dict(n), float("inf")
        for _ in range(
            7 if n < 10000 else 3
        ):  # the best of several: a load spike on this shared box only adds
            gc.collect()
            gc.disable()
            try:
                t0 = time.process_time()
                w = world_from_dict(data, "chain.yaml")
                best = min(best, time.process_time() - t0)
            finally:
                gc.enable()
        assert w.n_features == n
        return best

    small, big = cpu(2500), cpu(20000)
    assert big / small < 20, f"2,500 features {small:.3f} s, 20,000 features {big:.3f} s CPU"


@pytest.mark.parametrize(
    "condition",
    [
        "not " * 100_000 + "a == 1",  # the probe's condition: 400,129 characters of error before
        "(" * 100_000 + "a == 1" + ")" * 100_000,  # deep parentheses: a RecursionError before
        "a == 1 and " * 50_000 + "a == ",  # an error at the very end of a long text
        "a == 1 or " * 20_000 + "b $ 1",  # a bad character deep inside
    ],
)
def test_long_or_deep_condition_gives_a_short_one_line_error(tmp_path, capsys, condition):
    from mep_ros.cli import main

    f = tmp_path / "w.yaml"
    f.write_text(
        yaml.safe_dump(
            {
                "name": "t",
                "features": ["a", "b"],
                "episode_length": 5,
                "goal": {"a": 1},
                "actions": [{"name": "x", "effects": {"a": 1}, "condition": condition}],
            },
            width=10**9,
        )
    )
    assert main(["worlds", "check", str(f)]) != 0
    out = capsys.readouterr()
    text = (out.out + out.err).strip()
    assert (
        "\n" not in text
        and len(text) < 600
        and "RecursionError" not in text
        and "Traceback" not in text
    ), text[:2000]
    assert "w.yaml" in text and "condition" in text, text


def test_deeply_nested_condition_lists_give_a_one_line_error(tmp_path, capsys):
    from mep_ros.cli import main

    f = tmp_path / "w.yaml"
    f.write_text(
        HEAD
        + "goal: {a: 1}\nactions:\n- {name: x, effects: {a: 1}, condition: "
        + "{all: [" * 5000
        + "a == 1"
        + "]}" * 5000
        + "}\n"
    )
    assert main(["worlds", "check", str(f)]) != 0
    out = capsys.readouterr()
    text = (out.out + out.err).strip()
    assert "\n" not in text and len(text) < 600 and "Traceback" not in text, text[:2000]
