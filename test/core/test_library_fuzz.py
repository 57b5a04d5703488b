"""Mutated and truncated real libraries: each one is refused on load with one clear line, or an
agent loaded from it executes, trains, saves and loads raising nothing but MepError; field
mutations, other worlds and versions, and any JSON document refused."""

from __future__ import annotations

import copy
import json
import math

import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from mep_ros.core.errors import LibraryError, MepError
from mep_ros.core.learner import MepAgent, load_library, save_library
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

from ..kit.strategies import json_values

WORLD = load_world("mining")
IFACE = WorldInterface.of(WORLD)
N = IFACE.n_features
HI = 2**N - 1


def _doc(mining_doc: dict) -> dict:
    return copy.deepcopy(mining_doc)


# -------------------- property: accepted => usable
def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:40]):
            yield from _paths(v, prefix + (i,))


def _groups(doc: dict) -> dict[tuple, list[tuple]]:
    out: dict[tuple, list[tuple]] = {}
    for p in _paths(doc):
        if p and p[0] != "rng_state" or p[:2] == ("rng_state", "gauss"):
            out.setdefault(tuple("*" if isinstance(k, int) else k for k in p), []).append(p)
    return out


values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 300),
    st.integers(-(2**70), 2**70),
    st.sampled_from([2**N - 1, 2**N, 2**64, 10**12, 10**13, 10**400, -(2**63)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.sampled_from(
        [
            "0",
            "1",
            "-1",
            str(HI),
            str(HI + 1),
            str(2**64),
            "1e3",
            "",
            "mine_stone",
            "skill:stone_to_1",
        ]
    ),
    st.lists(st.integers(-1, 3), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)
_ARM = ("skills", "*", "arms", "*")
#: fields whose values the learner computes with (half the mutations go there; the rest anywhere)
HOT = [
    ("recent_pos",),
    ("recent_states", "*"),
    ("noisy",),
    ("seed",),
    ("total_steps",),
    ("rng_state", "gauss"),
    ("conditions", "*", "*", 0),
    ("conditions", "*", "*", 1),
    ("conditions", "*", "*", 2),
    ("skills", "*", "attempts"),
    ("skills", "*", "successes"),
    ("skills", "*", "value"),
    ("config", "dataset_cap"),
    ("config", "state_memory"),
    ("config", "max_arms"),
    ("config", "min_fit_samples"),
]
HOT += [
    _ARM + (k,) for k in ("n_t", "n_s", "seen", "fit_seen", "n_exec", "cost", "initial", "built")
]
HOT += [
    _ARM + ("states", "*"),
    _ARM + ("labels", "*"),
    _ARM + ("elements", "*"),
    _ARM + ("built", 0),
]
HOT += [
    _ARM + ("model", k)
    for k in ("d", "gamma", "intercept", "a", "b", "constant", "p", "C", "sv", "coef")
]
HOT += [_ARM + ("model", "coef", "*"), _ARM + ("model", "sv", "*")]
mutations = st.lists(
    st.tuples(
        st.integers(0, 10**6) | st.sampled_from(HOT),
        st.integers(0, 10**6),
        st.sampled_from(["tweak"] * 4 + ["set", "set", "delete", "add", "truncate"]),
        values,
        st.integers(-2, 2**N + 1),
    ),
    min_size=1,
    max_size=6,
)


_KEEP = object()


def _tweaked(node, r: int):
    """A value of ``node``'s type, often in range: what gets past the type checks (a list grows in
    place; ``_KEEP``: nothing to tweak)."""
    if isinstance(node, bool):
        return not node
    if isinstance(node, int):  # near, negative, beyond the state space, anything
        return [r % (2 * node + 3), -1 - r % 3, node + 2**N + r % 3, r][r % 4]
    if isinstance(node, float):
        return [node * (r % 7 - 3) + (r % 5) / 4, math.nan, -math.inf, 1e300 * r][r % 4]
    if isinstance(node, str) and node.isdigit():
        return [str(abs(r) % 2**N), "-" + str(abs(r) % 5 + 1), str(2**N + abs(r)), str(2**64)][
            r % 4
        ]
    if isinstance(node, list) and node:
        node.insert(r % (len(node) + 1), node[r % len(node)])
    return _KEEP


def _mutate(doc: dict, groups: dict, keys: list, muts) -> None:
    for gi, pi, op, v, r in muts:
        paths = groups.get(gi if isinstance(gi, tuple) else keys[gi % len(keys)])
        if not paths:
            continue
        path = paths[pi % len(paths)]
        parent = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            key = path[-1]
            node = parent[key]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed it
        if op == "tweak":
            new = _tweaked(node, r)
            if new is not _KEEP:
                parent[key] = new
        elif op == "set":
            parent[key] = v
        elif op == "delete":
            del parent[key]
        elif op == "add" and isinstance(node, dict):
            node["added" if isinstance(v, (int, type(None))) else str(v)[:5]] = v
        elif op == "add" and isinstance(node, list):
            node.append(v)
        elif op == "truncate" and isinstance(node, (list, str)):
            parent[key] = node[: len(node) // 2]


def _use(agent: MepAgent, seed: int, tmp_path) -> None:
    env = WORLD.copy()
    env.reset(seed=seed)
    port = LocalPort(env)
    agent.train(port, 250)
    for name in agent.skill_names()[:4]:
        agent.execute(name, port, 30)
        agent.propose(name, port.observe())
    agent.pursue(dict(WORLD.goal), port, 60)
    again = load_library(save_library(agent, tmp_path / "again.json"), IFACE)
    assert again.to_dict() == agent.to_dict()


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(muts=mutations, seed=st.integers(0, 3))
@example(
    muts=[(("recent_pos",), 0, "set", 100, 0)], seed=0
)  # the reports, then random ones
@example(muts=[(("conditions", "*", "*", 0), 0, "set", "-1", 0)], seed=0)
@example(muts=[(("skills", "*", "arms", "*", "model", "d"), 0, "set", N - 1, 0)], seed=0)
@example(muts=[(("skills", "*", "arms", "*", "states", "*"), 5, "set", str(2**300), 0)], seed=0)
@example(muts=[(("skills", "*", "arms", "*", "n_t"), 3, "set", 10**400, 0)], seed=0)
@pytest.mark.long
def test_any_accepted_library_executes_and_trains(mining_doc, tmp_path, muts, seed):
    """Mutated real libraries: either LibraryError on load, or execute/train/save/load raise nothing
    but MepError."""
    groups = _groups(mining_doc)
    keys = sorted(groups, key=str)
    doc = _doc(mining_doc)
    _mutate(doc, groups, keys, muts)
    p = tmp_path / "mutated.json"
    p.write_text(json.dumps(doc))
    try:
        agent = load_library(p, IFACE)
    except LibraryError as e:
        assert str(e) and len(str(e)) < 400
        event("refused")
        return
    event("accepted")
    try:
        _use(agent, seed, tmp_path)
    except MepError:
        pass


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(cut=st.floats(0.0, 0.9999))
def test_truncated_library_text_is_refused(mining_doc, tmp_path, cut):
    text = json.dumps(mining_doc)
    p = tmp_path / "cut.json"
    p.write_text(text[: int(len(text) * cut)])
    with pytest.raises(LibraryError):
        load_library(p, IFACE)


# -------------------- a library trained here: truncations, other worlds, versions, mutations
@pytest.fixture(scope="module")
def trained(mining_600):
    """Mining's interface and the 600-step library file (test/core/conftest.py)."""
    return IFACE, mining_600


def test_library_truncations_refused(trained, tmp_path):
    iface, path = trained
    data = path.read_bytes()
    assert load_library(path, iface) is not None
    for frac in (0.0, 0.1, 0.5, 0.9, 0.999):
        p = tmp_path / f"cut{frac}.json"
        p.write_bytes(data[: int(len(data) * frac)])
        with pytest.raises(LibraryError):
            load_library(p, iface)


def test_library_other_world_refused(trained):
    _, path = trained
    with pytest.raises(LibraryError):
        load_library(path, WorldInterface.of(load_world("baking")))


def test_library_other_version_refused(trained, tmp_path):
    iface, path = trained
    d = json.loads(path.read_text())
    for key in ("version", "schema_version", "format_version"):
        if key in d:
            d[key] = 999
            break
    else:
        pytest.fail(f"library has no version field: keys {sorted(d)}")
    p = tmp_path / "v999.json"
    p.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match="version"):
        load_library(p, iface)


def _first_paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _first_paths(v, prefix + (k,))
    elif isinstance(node, list) and node:
        yield from _first_paths(node[0], prefix + (0,))


@pytest.mark.long
def test_library_field_mutations(trained):
    """Every field of a real library replaced by wrong values: LibraryError with a short message, or
    an agent that then trains without an internal error (a sample once hid an OverflowError)."""
    iface, path = trained
    base = json.loads(path.read_text())
    paths = [p for p in _first_paths(base) if p]
    bad_values = [
        None,
        -1,
        10**30,
        10**400,
        "x",
        "-1",
        str(2**64),
        [],
        {},
        1.5,
        float("nan"),
        float("inf"),
        True,
        [[1, 2]],
        {"a": 1},
        "y" * 10_000,
    ]
    tried = accepted = 0
    world = load_world("mining")
    for p in paths:
        for v in bad_values:
            d = json.loads(json.dumps(base))
            node = d
            for k in p[:-1]:
                node = node[k]
            node[p[-1]] = v
            tried += 1
            try:
                agent = MepAgent.from_dict(d, iface)
            except LibraryError as e:
                assert str(e) and len(str(e)) < 400 and "y" * 100 not in str(e), (p, str(e)[:500])
                continue
            accepted += 1
            env = world.copy()
            env.reset(seed=0)
            try:
                agent.train(LocalPort(env), 60)
            except MepError:
                pass
    assert tried > 20 and accepted < tried


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_fuzz_library_documents(doc):
    iface = WorldInterface.of(load_world("mining"))
    try:
        MepAgent.from_dict(doc, iface)
    except MepError as e:
        assert str(e)
