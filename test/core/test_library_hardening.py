"""Hand-made libraries: every field checked against the world and the config, a real library's
round trip, and temp files of killed saves cleaned (the mutation fuzz: test_library_fuzz.py)."""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import time

import pytest

from mep_ros.core.errors import LibraryError
from mep_ros.core.learner import MepAgent, MepConfig, load_library, save_library
from mep_ros.core.learner.library_files import MAX_LIBRARY_BYTES
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

WORLD = load_world("mining")
IFACE = WorldInterface.of(WORLD)
N = IFACE.n_features
HI = 2**N - 1


def _doc(mining_doc: dict) -> dict:
    return copy.deepcopy(mining_doc)


def _arm(d: dict, with_model: str | None = None) -> dict:
    for s in d["skills"]:
        for a in s["arms"]:
            if a["states"] and (with_model is None or (a["model"] or {}).get("kind") == with_model):
                return a
    raise AssertionError("no such arm")


def _where(d: dict, arm: dict) -> str:
    for k, s in enumerate(d["skills"]):
        for j, a in enumerate(s["arms"]):
            if a is arm:
                return f"skills[{k}].arms[{j}]"
    raise AssertionError


def _refused(d: dict, tmp_path, match: str | None) -> str:
    p = tmp_path / "hand.json"
    p.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match=match) as e:
        load_library(p, IFACE)
    msg = str(e.value)
    assert len(msg) < 400, msg
    return msg


def test_states_outside_the_world_are_refused_with_the_field_path(mining_doc, tmp_path):
    d = _doc(mining_doc)
    a = _arm(d)
    a["states"][0] = str(2**64)
    w = _where(d, a)
    msg = _refused(d, tmp_path, None)
    assert f"library: {w}.states[0]: 18446744073709551616 is outside 0..{HI} ({N} features)" in msg
    for bad in ("-1", "12a", "", " 1", "\uff11", "1.0", "9" * 5000):
        d = _doc(mining_doc)
        _arm(d)["states"][0] = bad
        msg = _refused(d, tmp_path, r"\.states\[0\]")
        assert "9" * 100 not in msg
    for bad in (-1, 5, 1.5, None):
        d = _doc(mining_doc)
        _arm(d)["states"][0] = bad
        _refused(d, tmp_path, r"\.states\[0\]: expected a state")
    d = _doc(mining_doc)
    d["recent_states"][3] = str(HI + 1)
    _refused(d, tmp_path, r"recent_states\[3\]")
    d = _doc(mining_doc)
    d["noisy"] = "-5"
    _refused(d, tmp_path, "noisy")
    d = _doc(mining_doc)
    rows = next(r for r in d["conditions"] if r)
    rows[0][0] = str(2**300)
    _refused(d, tmp_path, r"conditions\[\d+\]\[0\]\[0\]: a number of \d+ digits is outside")


def test_counts_and_positions_out_of_range_are_refused(mining_doc, tmp_path):
    cases = [
        (
            lambda d: d.__setitem__("recent_pos", len(d["recent_states"])),
            r"recent_pos: \d+ is outside 0\.\.",
        ),
        (lambda d: d.__setitem__("recent_pos", -1), "recent_pos"),
        (
            lambda d: _arm(d).__setitem__("n_t", 10**400),
            r"\.n_t: an integer of \d+ bits is outside 0\.\.",
        ),
        (lambda d: _arm(d).__setitem__("n_s", _arm(d)["n_t"] + 1), r"\.n_s: \d+ is outside"),
        (lambda d: _arm(d).__setitem__("seen", -3), r"\.seen"),
        (lambda d: _arm(d).__setitem__("cost", 10**13), r"\.cost"),
        (lambda d: _arm(d)["labels"].__setitem__(0, 2), r"\.labels\[0\]: 2 is outside 0\.\.1"),
        (
            lambda d: d["skills"][0].__setitem__("successes", d["skills"][0]["attempts"] + 1),
            r"skills\[0\]\.successes",
        ),
        (lambda d: d.__setitem__("total_steps", -1), "total_steps"),
        (lambda d: d["rng_state"]["internal"].__setitem__(5, -1), r"rng_state\.internal\[5\]"),
        (lambda d: d["rng_state"].__setitem__("version", 2), r"rng_state\.version"),
        (lambda d: _arm(d).__setitem__("built", [99, "all", []]), r"\.built\[0\]: 99 is outside"),
        (
            lambda d: _arm(d).__setitem__("elements", ["x" * 5000]),
            r"\.elements\[0\]: unknown element 'xxx",
        ),
        (lambda d: _arm(d).__setitem__("elements", []), r"\.elements: 0 items"),
        (lambda d: d["config"].__setitem__("dataset_cap", 10**9), r"config\.dataset_cap"),
        (lambda d: d["config"].__setitem__("gamma", "x" * 500), r"config\.gamma: a string of 500"),
        (lambda d: d["config"].__setitem__("x" * 500, 1), r"config: unknown field\(s\) 'xxx"),
        (lambda d: d.__setitem__("extra", [[[]]]), r"top: unknown field\(s\) 'extra'"),
        (lambda d: d["skills"][0].pop("arms"), r"skills\[0\]: missing field 'arms'"),
        (lambda d: d.__setitem__("conditions", d["conditions"][:-1]), r"conditions: \d+ items"),
        (lambda d: d.__setitem__("version", True), r"file version True is not supported"),
    ]
    for mutate, match in cases:
        d = _doc(mining_doc)
        mutate(d)
        msg = _refused(d, tmp_path, match)
        assert "x" * 100 not in msg


def test_bad_model_parameters_and_dimensions_are_refused(mining_doc, tmp_path):
    for kind, field, value, match in [
        ("svm", "coef", [math.nan], r"\.model\.coef\[0\]: nan is not a finite number"),
        ("svm", "intercept", math.inf, r"\.model\.intercept: inf is not a finite"),
        ("svm", "a", -math.inf, r"\.model\.a: -inf"),
        ("svm", "gamma", -1.0, r"\.model\.gamma: -1\.0 is outside"),
        ("svm", "d", N - 1, rf"\.model\.d: {N - 1} is outside {N}\.\.{N}"),
        ("svm", "sv", [str(HI + 1)], r"\.model\.sv\[0\]"),
        ("logistic", "coef", [0.0] * (N + 1), rf"\.model\.coef: {N + 1} items, allowed {N}\.\.{N}"),
        ("logistic", "constant", 1e400, r"\.model\.constant: inf"),
        ("beta", "p", 2.0, r"\.model\.p: 2\.0 is outside"),
        ("beta", "d", 10**50, r"\.model\.d"),
    ]:
        d = _doc(mining_doc)
        m = _arm(d, kind)["model"]
        if field == "coef" and kind == "svm":
            value = [math.nan] + m["coef"][1:]
        m[field] = value
        _refused(d, tmp_path, match)


def test_a_huge_dataset_is_refused_fast(mining_doc, tmp_path):
    d = _doc(mining_doc)
    a = _arm(d)
    a["states"] = ["1"] * 3_000_000
    a["labels"] = [1] * 3_000_000
    p = tmp_path / "big.json"
    p.write_text(json.dumps(d))
    t = time.perf_counter()
    with pytest.raises(LibraryError, match=r"\.states: 3000000 items, allowed 0\.\.256"):
        load_library(p, IFACE)
    took = time.perf_counter() - t
    print(f"3M-state dataset refused in {took:.2f} s ({p.stat().st_size / 1e6:.1f} MB file)")
    assert took < 10.0


def test_deep_nesting_oversize_and_foreign_format_are_refused_clearly(mining_doc, tmp_path):
    p = tmp_path / "deep.json"
    p.write_text('{"format": ' + "[" * 200_000 + "]" * 200_000 + "}")
    with pytest.raises(LibraryError, match="nested too deeply"):
        load_library(p, IFACE)
    deep: list = []
    node = deep
    for _ in range(100_000):
        node.append([])
        node = node[0]
    d = _doc(mining_doc)
    d["skills"] = deep
    with pytest.raises(LibraryError, match=r"skills\[0\]: expected an object"):
        MepAgent.from_dict(d, IFACE)
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(MAX_LIBRARY_BYTES + 1)  # sparse: nothing is read
    with pytest.raises(LibraryError, match="more than the"):
        load_library(big, IFACE)
    p.write_text(json.dumps({"format": "SECRET-" + "s" * 200, "version": 1}))
    with pytest.raises(LibraryError, match="not a mep_ros skill library") as e:
        load_library(p, IFACE)
    assert "SECRET" not in str(e.value)
    p.write_text("[" + "1" * 5000 + "]")
    with pytest.raises(LibraryError) as e:
        load_library(p, IFACE)
    assert "1" * 100 not in str(e.value)
    d = _doc(mining_doc)
    d["world"]["name"] = "W" * 5000
    with pytest.raises(LibraryError, match="another world") as e:
        MepAgent.from_dict(d, IFACE)
    assert "W" * 100 not in str(e.value)


def test_real_library_round_trip_2000_steps(tmp_path):
    agent = MepAgent(IFACE, MepConfig(), seed=3)
    env = WORLD.copy()
    env.reset(seed=3)
    agent.train(LocalPort(env), 2000)
    path = save_library(agent, tmp_path / "lib.json")
    again = load_library(path, IFACE)
    assert again.to_dict() == agent.to_dict()
    runs = []
    for ag in (agent, again):
        ag.reseed(5)
        ew = WORLD.copy()
        ew.reset(seed=9)
        runs.append(ag.pursue(dict(WORLD.goal), LocalPort(ew), 200).actions)
    assert runs[0] == runs[1] and runs[0]


# -------------------- temp files of killed saves
def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_stale_temp_files_are_removed_and_live_ones_kept(tmp_path):
    agent = MepAgent(IFACE, MepConfig(), seed=0)
    lib = tmp_path / "lib.json"
    dead, live, own = _dead_pid(), os.getppid(), os.getpid()
    outside = tmp_path / "outside.txt"
    outside.write_text("keep")
    names = {
        "dead": f".lib.json.{dead}.0123456789ab.tmp",
        "live": f".lib.json.{live}.0123456789ab.tmp",
        "own": f".lib.json.{own}.0123456789ab.tmp",
        "other": f".other.json.{dead}.0123456789ab.tmp",
        "old": ".lib.json.abcd1234.tmp",
        "young": ".lib.json.wxyz5678.tmp",
    }
    for n in names.values():
        (tmp_path / n).write_text("{")
    os.utime(tmp_path / names["old"], (time.time() - 3600, time.time() - 3600))
    link = tmp_path / f".lib.json.{dead}.ffffffffffff.tmp"
    link.symlink_to(outside)
    save_library(agent, lib)
    left = {p.name for p in tmp_path.iterdir()}
    assert names["dead"] not in left and names["old"] not in left
    assert {names[k] for k in ("live", "own", "other", "young")} <= left
    assert link.is_symlink() and outside.read_text() == "keep"
    assert left == {names[k] for k in ("live", "own", "other", "young")} | {
        "lib.json",
        "outside.txt",
        link.name,
    }
    (tmp_path / names["dead"]).write_text("{")  # a save killed again: the next load cleans it too
    load_library(lib, IFACE)
    assert not (tmp_path / names["dead"]).exists()
