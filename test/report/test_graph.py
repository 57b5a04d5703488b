"""The learned model as a graph: Mining's picture fits 2,000 px with readable text, the overlay
marks a known wrong condition, filters, and one-line errors of ``mep library export``."""

from __future__ import annotations

import os
import re
import struct

import pytest

from mep_ros.cli import main as mep
from mep_ros.core.learner import MepAgent, MepConfig, load_library, save_library
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world, world_from_text
from mep_ros.report.conditions import Learned
from mep_ros.report.dot import have_dot, render
from mep_ros.report.graph import COLOURS, agent_graph, model_graph

#: Graphviz's dot draws PNG and SVG (.ci/run installs it when root; there, MEP_REQUIRE_ROOT_TESTS=1
#: turns the skip into a failure)
needs_dot = pytest.mark.skipif(
    not have_dot() and os.environ.get("MEP_REQUIRE_ROOT_TESTS") != "1",
    reason="Graphviz's dot program is not installed (Debian: apt-get install graphviz)",
)

#: a small world: make_c needs b (the truth a library trained on LIAR learns wrong)
TRUTH = """
name: abc
features: [a, b, c]
actions:
  - {name: get_a, effects: {a: 1}}
  - {name: get_b, effects: {b: 1}}
  - {name: make_c, effects: {c: 1}, condition: b == 1}
noise: {model: none}
episode_length: 10
goal: {c: 1}
"""
#: the same names, but make_c needs a: a library trained here has a wrong condition for abc
LIAR = TRUTH.replace("condition: b == 1", "condition: a == 1")


def _train(world, steps: int | str = "auto"):
    world.reset(seed=0)
    port = LocalPort(world)
    until = steps == "auto"
    cfg = MepConfig.from_dict(
        {**MepConfig().to_dict(), "train_steps": 5000 if until else steps, "until_learned": until}
    )
    agent = MepAgent(port.interface, cfg, 0)
    agent.train(port, 5000 if until else steps)
    return agent


@pytest.fixture(scope="module")
def mining_lib(tmp_path_factory):
    # a fixed budget: "until learned" stops once the goal is planned, and the conditions off the
    # goal's plan may still be a literal off (seed 0: 585 steps, precision 0.88; 5 of 30 seeds
    # exact)
    return save_library(
        _train(load_world("mining"), 5000), tmp_path_factory.mktemp("lib") / "mining.json"
    )


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


@needs_dot
def test_mining_png_fits_2000_px_and_its_text_is_at_least_10_px(mining_lib, tmp_path, capsys):
    assert (
        mep(
            [
                "library",
                "export",
                str(mining_lib),
                "--world",
                "mining",
                "--out",
                str(tmp_path / "m.png"),
            ]
        )
        == 0
    )
    assert "22 features" in capsys.readouterr().err
    w, h = _png_size((tmp_path / "m.png").read_bytes())
    assert max(w, h) <= 2000, (w, h)
    # the same drawing as SVG: its size in points and every text's font size; at the PNG's scale
    # each is >= 10 px
    assert (
        mep(
            [
                "library",
                "export",
                str(mining_lib),
                "--world",
                "mining",
                "--out",
                str(tmp_path / "m.svg"),
            ]
        )
        == 0
    )
    svg = (tmp_path / "m.svg").read_text()
    width_pt = float(re.search(r'<svg width="([\d.]+)pt"', svg).group(1))
    sizes = [float(x) for x in re.findall(r'font-size="([\d.]+)"', svg)]
    assert sizes and min(sizes) * w / width_pt >= 10, (min(sizes), w, width_pt)
    for f in load_world("mining").features:
        assert f">{f}</text>" in svg


def test_a_known_wrong_condition_is_drawn_learned_but_not_true(tmp_path):
    liar, truth = world_from_text(LIAR, "liar.yaml"), world_from_text(TRUTH, "abc.yaml")
    lib = save_library(_train(liar, 300), tmp_path / "lib.json")
    agent = load_library(lib, WorldInterface.of(truth))
    g = agent_graph(agent, truth)
    kinds = {(e["action"], e["feature"], e["value"]): e["kind"] for e in g.edges}
    assert kinds[("make_c", "a", 1)] == "learned_not_true", kinds
    assert kinds[("make_c", "b", 1)] == "true_not_learned", kinds
    assert g.precision is not None and g.precision < 1 and g.recall is not None and g.recall < 1
    # the DOT edge a -> c carries the learned-but-not-true style
    edge = next(line for line in g.source.splitlines() if re.match(r"\s*a:e -> c:a2:w", line))
    assert f'color="{COLOURS["learned_not_true"]}"' in edge and "class=learned_not_true" in edge
    assert "precision" in g.caption and "recall" in g.caption
    if have_dot():
        svg = render(g.source, "svg").decode()
        assert 'class="edge learned_not_true"' in svg and COLOURS["learned_not_true"] in svg
    pos = next(x for x in g.source.splitlines() if "b:e -> c:a2:w" in x)
    assert "class=true_not_learned" in pos and "arrowhead=onormal" in pos and "style=solid" in pos


def test_negative_literals_are_dashed_and_unknown_conditions_marked():
    iface = WorldInterface.of(world_from_text(TRUTH, "abc.yaml"))
    learned = {
        "get_a": Learned("none"),
        "get_b": Learned("unknown"),
        "make_c": Learned("all", (("a", 0), ("b", 1)), 3),
    }
    g = model_graph(iface.features, iface.actions, iface.effects, learned)
    neg = next(x for x in g.source.splitlines() if "a:e -> c:a2:w" in x)
    assert "style=dashed" in neg
    assert "get_b  ?" in g.source and "1 condition(s) unknown" in g.caption


def test_goal_and_depth_filters_keep_the_chain_behind_the_goal(mining_lib):
    world = load_world("mining")
    agent = load_library(mining_lib, WorldInterface.of(world))
    full = agent_graph(agent, world)
    assert len(full.features) == 22 and full.precision == 1.0
    one = agent_graph(agent, world, goal=["necklace"], depth=1)
    assert set(one.features) == {"necklace", "diamond", "gold"}
    chain = agent_graph(agent, world, goal=["necklace"])
    assert (
        "necklace" in chain.features and "string" not in chain.features
    )  # string is not on necklace's chain
    shallow = agent_graph(agent, world, depth=0)
    assert set(shallow.features) == {"wood", "stone", "string"}


def test_export_bad_input_is_one_line(mining_lib, tmp_path, capsys):
    for args, message in (
        (["--out", str(tmp_path / "x.txt")], "unsupported file type"),
        (["--out", str(tmp_path / "x.dot"), "--goal", "nope=1"], "no feature 'nope'"),
        (["--out", str(tmp_path / "x.dot"), "--skill", "nope"], "unknown skill 'nope'"),
        (["--out", str(tmp_path / "x.dot"), "--depth", "-1"], "--depth"),
    ):
        assert mep(["library", "export", str(mining_lib), *args]) == 1
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    # the arms view of one skill is still there
    assert (
        mep(
            [
                "library",
                "export",
                str(mining_lib),
                "--skill",
                "necklace_to_1",
                "--out",
                str(tmp_path / "a.dot"),
            ]
        )
        == 0
    )
    assert "necklace_to_1__arm0" in (tmp_path / "a.dot").read_text()
