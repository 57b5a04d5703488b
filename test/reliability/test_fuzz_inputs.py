"""Fuzzing every decoder of outside input: message payloads and skill library files.

Each input either decodes or raises a MepError with a message; no other exception type escapes,
and nothing hangs (pytest-timeout bounds the whole file).
"""

from __future__ import annotations

import json
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mep_msgs_py import messages
from mep_ros.core.errors import LibraryError, MepError, MessageError
from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.learner.library import agent_from_dict, load_library, save_library
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats(allow_nan=True) | st.text(max_size=10),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=15,
)


def _valid_payloads() -> list[dict]:
    """One valid dict per message type, built by encoding a default-ish instance where possible."""
    out = []
    for name, cls in sorted(messages.REGISTRY.items()):
        import dataclasses

        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
                continue
            tp = str(f.type)
            kwargs[f.name] = ({} if "dict" in tp else () if "tuple" in tp else [] if "list" in tp
                              else 0 if "int" in tp else 0.0 if "float" in tp else False if "bool" in tp else "x")
        try:
            out.append(cls(**kwargs).to_dict())
        except Exception:  # noqa: BLE001 - a type whose required fields need more care: skip it here
            continue
    return out


VALID = _valid_payloads()


def test_valid_payloads_found():
    assert len(VALID) >= 6, "the fuzz corpus should cover most message types"
    for d in VALID:
        assert messages.decode(json.dumps(d)).to_dict() == d


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(range(len(VALID))), st.text(max_size=12), json_values)
def test_fuzz_message_fields(i, key, value):
    """Any field of any message replaced (or added) with any JSON value: decodes or MessageError."""
    d = dict(VALID[i])
    if key == "" and len(d) > 2:
        key = sorted(d)[len(d) // 2]
    d[key] = value
    try:
        text = json.dumps(d, allow_nan=True)
    except (ValueError, OverflowError):
        return
    try:
        messages.decode(text)
    except MessageError as e:
        assert str(e)


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=200) | st.text(max_size=200))
def test_fuzz_message_bytes(data):
    try:
        messages.decode(data)
    except MessageError as e:
        assert str(e)


def test_mutated_message_text():
    rng = random.Random(0)
    for d in VALID:
        text = json.dumps(d)
        for _ in range(200):
            chars = list(text)
            for _ in range(rng.randint(1, 4)):
                j = rng.randrange(len(chars))
                chars[j] = rng.choice('{}[]":,0123456789abcnulltrue-.eE ')
            try:
                messages.decode("".join(chars))
            except MessageError:
                pass


# ------------------------------------------------------------------------------- libraries
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    world = load_world("mining")
    iface = WorldInterface.of(world)
    agent = MepAgent(iface, MepConfig(), seed=0)
    env = world.copy()
    env.reset(seed=0)
    agent.train(LocalPort(env), 600)
    path = tmp_path_factory.mktemp("lib") / "lib.json"
    save_library(agent, path)
    return iface, path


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


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list) and node:
        yield from _paths(node[0], prefix + (0,))


def test_library_field_mutations(trained):
    """Every field of a real library replaced by wrong values: loads or LibraryError, never half-loaded."""
    iface, path = trained
    base = json.loads(path.read_text())
    paths = [p for p in _paths(base) if p]
    bad_values = [None, -1, 10**30, "x", [], {}, 1.5, True, [[1, 2]], {"a": 1}]
    tried = 0
    for p in paths:
        for v in bad_values:  # every wrong value at every field (a sample once hid an OverflowError)
            d = json.loads(json.dumps(base))
            node = d
            for k in p[:-1]:
                node = node[k]
            node[p[-1]] = v
            tried += 1
            try:
                agent_from_dict(d, iface)
            except LibraryError as e:
                assert str(e)
    assert tried > 20


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_fuzz_library_documents(doc):
    iface = WorldInterface.of(load_world("mining"))
    try:
        agent_from_dict(doc, iface)
    except MepError as e:
        assert str(e)
