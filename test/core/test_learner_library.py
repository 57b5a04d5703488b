"""A learned library as a file and a picture: round trip, refused files, the introspection tree and
DOT, the JSON snapshot."""

from __future__ import annotations

import json

import pytest

from mep_ros.core.errors import LibraryError
from mep_ros.core.learner import (
    MepAgent,
    MepConfig,
    format_tree,
    load_library,
    save_library,
    to_dot,
)
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

from ..kit.worlds import chain_world


def _trained(world, seed=0, steps=800):
    port = LocalPort(world)
    world.reset(seed=seed)
    ag = MepAgent(port.interface, MepConfig.paper(), seed)
    ag.train(port, steps)
    return ag


def test_library_round_trip_selects_the_same_arms(tmp_path):
    w = load_world("mining")
    ag = _trained(w.copy(), steps=600)
    path = save_library(ag, tmp_path / "lib.json")
    ag2 = load_library(path, WorldInterface.of(w))
    assert ag2.to_dict() == ag.to_dict()
    runs = []
    for agent in (ag, ag2):
        agent.reseed(7)
        ew = w.copy()
        ew.reset(seed=11)
        picks = []
        agent.add_listener(
            lambda e, picks=picks: picks.append((e["event"], e["skill"], tuple(e["arm"])))
        )
        r = agent.pursue(dict(w.goal), LocalPort(ew), 40)
        runs.append((r.actions, picks))
    assert runs[0] == runs[1]
    assert len(runs[0][0]) > 0


def test_library_refuses_bad_files(tmp_path):
    w = chain_world()
    ag = _trained(w.copy(), steps=200)
    path = save_library(ag, tmp_path / "lib.json")
    text = path.read_text()
    bad = tmp_path / "bad.json"
    bad.write_text(text[: len(text) // 2])
    with pytest.raises(LibraryError, match="JSON"):
        load_library(bad, WorldInterface.of(w))
    d = json.loads(text)
    d["version"] = 99
    bad.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match="version"):
        load_library(bad, WorldInterface.of(w))
    with pytest.raises(LibraryError, match="another world"):
        load_library(path, WorldInterface.of(chain_world(n=4)))
    d = json.loads(text)
    d["skills"][0]["arms"][0]["elements"] = ["no_such_action"]
    bad.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match="no_such_action"):
        load_library(bad, WorldInterface.of(w))
    d = json.loads(text)
    d["skills"][0]["arms"][0]["n_s"] = 10**6
    bad.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match="inconsistent"):
        load_library(bad, WorldInterface.of(w))
    with pytest.raises(LibraryError):
        load_library(tmp_path / "missing.json", WorldInterface.of(w))
    assert not list(tmp_path.glob(".*.tmp"))  # no temp files left behind


def test_introspection_tree_and_dot(tmp_path):
    w = chain_world()
    ag = _trained(w.copy(), steps=300)
    text = format_tree(ag, "f2_to_1", state=0b011)
    assert text.startswith("f2_to_1") and "N_s/N_t=" in text and "P=" in text
    dot = to_dot(ag, "f2_to_1")
    assert dot.startswith("digraph") and "f2_to_1" in dot
    from mep_ros.core.learner import render

    out = render(ag, tmp_path / "lib.png")
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_snapshot_is_json():
    ag = _trained(chain_world(), steps=200)
    snap = ag.snapshot()
    json.dumps(snap)
    assert snap["totals"]["skills"] == len(snap["skills"])
