"""Fuzzing the typed validation point (convert, values), a running skill server, and the skill
library loader."""

from __future__ import annotations

import json
from types import SimpleNamespace
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import bits_to_values, values_to_bits
from mep_ros.core.errors import LibraryError, MepError
from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.learner.library_files import load_library, save_library
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world
from mep_ros.ros.world.messages import Step, description_msg, interface_of, read_transition

MINING = WorldInterface.of(load_world("mining"))
N, K = MINING.n_features, MINING.n_actions

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True)
    | st.text(max_size=10),
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4)
    ),
    max_leaves=15,
)
#: what a duck-typed peer (or a decoded bag) may put in a field: any ints, strings, lists, floats,
#: None
anything = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=80),
    lambda kids: st.lists(kids, max_size=30),
    max_leaves=40,
)
bool_lists = st.lists(st.booleans(), min_size=0, max_size=2 * N + 2) | st.builds(
    lambda v: [bool(v)] * N, st.booleans()
)
names = st.sampled_from(list(MINING.actions) + ["", "fly", "get_wood ", "x" * 300]) | st.text(
    max_size=70
)


def check_step(step: Step) -> None:
    """A Step is only ever made of values that fit the world."""
    assert 0 <= step.action < K and 0 <= step.before < 2**N and 0 <= step.after < 2**N
    assert isinstance(step.session, str) and len(step.session) <= 64 and 0 <= step.seq < 2**64


def read_or_refuse(msg: Any) -> Step | None:
    try:
        step = read_transition(msg, MINING)
    except MessageError as e:
        assert str(e)
        return None
    check_step(step)
    return step


@settings(max_examples=400, deadline=None)
@given(anything, st.integers(-3, 300))
def test_values_to_bits_any_input(values, n):
    try:
        bits = values_to_bits(values, n)
    except MessageError as e:
        assert str(e)
        return
    assert 0 <= bits < 2 ** max(n, 0) and isinstance(values, (list, tuple, bytes, bytearray))


@settings(max_examples=400, deadline=None)
@given(st.integers(), st.integers(0, 300))
def test_bits_round_trip_any_int(bits, n):
    try:
        values = bits_to_values(bits, n)
    except MessageError:
        assert bits < 0 or bits >> n
        return
    assert len(values) == n and values_to_bits(values, n) == bits


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 2**64 - 1),
    st.text(max_size=80),
    st.text(max_size=20) | st.just(MINING.name),
    names,
    st.integers(0, 2**32 - 1) | st.integers(0, K),
    st.integers(0, 2**32 - 1),
    bool_lists,
    bool_lists,
)
def test_fuzz_typed_transition(seq, session, world, action, index, episode, before, after):
    """Any well-typed Transition (the only kind DDS delivers): a valid Step or MessageError."""
    from mep_msgs.msg import Transition

    msg = Transition(
        seq=seq,
        session=session,
        world=world,
        action=action,
        action_index=index,
        episode=episode,
        before=before,
        after=after,
    )
    step = read_or_refuse(msg)
    if step is not None:
        assert (msg.world, msg.action, len(before), len(after)) == (
            MINING.name,
            MINING.actions[index],
            N,
            N,
        )


@settings(max_examples=400, deadline=None)
@given(
    st.fixed_dictionaries(
        {
            k: anything | st.just(v)
            for k, v in dict(
                seq=1,
                session="s",
                world=MINING.name,
                action=MINING.actions[0],
                action_index=0,
                episode=0,
                before=[False] * N,
                after=[False] * N,
            ).items()
        }
    )
)
def test_fuzz_duck_typed_transition(fields):
    """Any ints, strings and lists in any field of a duck-typed transition: a valid Step or
    MessageError."""
    read_or_refuse(SimpleNamespace(**fields))


def description_like(features: Any, actions: Any, goal: Any, length: Any, name: Any) -> Any:
    return SimpleNamespace(
        name=name,
        features=features,
        actions=actions,
        episode_length=length,
        goal=SimpleNamespace(values=goal),
        curriculum=[],
    )


fv = st.builds(
    lambda f, v: SimpleNamespace(feature=f, value=v),
    anything | st.sampled_from(MINING.features),
    anything,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(anything | st.sampled_from(MINING.features), max_size=8),
    st.lists(
        st.builds(
            lambda n, e: SimpleNamespace(name=n, effects=e), anything, st.lists(fv, max_size=3)
        ),
        max_size=4,
    ),
    st.lists(fv, max_size=3),
    anything,
    anything,
)
def test_fuzz_world_description(features, actions, goal, length, name):
    """A peer's WorldDescription: a WorldInterface whose names are unique texts, or MessageError."""
    try:
        iface = interface_of(description_like(features, actions, goal, length, name))
    except MessageError as e:
        assert str(e)
        return
    assert len(set(iface.features)) == len(iface.features) and all(
        isinstance(f, str) for f in iface.features
    )
    assert iface.episode_length >= 0


def test_description_round_trip():
    assert interface_of(description_msg(MINING)) == MINING


# -------------------- a running skill server
transitions = st.builds(
    dict,
    seq=st.integers(0, 2**64 - 1),
    session=st.text(max_size=70),
    world=st.just(MINING.name) | st.text(max_size=9),
    action=st.sampled_from(MINING.actions) | st.text(max_size=9),
    action_index=st.integers(0, K) | st.integers(0, 2**32 - 1),
    episode=st.integers(0, 2**32 - 1),
    before=bool_lists,
    after=bool_lists,
) | st.builds(
    lambda a, **kw: dict(
        kw, action_index=a, action=MINING.actions[a], world=MINING.name
    ),  # right names, any states
    st.integers(0, K - 1),
    seq=st.integers(0, 2**64 - 1),
    session=st.text(max_size=64),
    episode=st.integers(0, 2**32 - 1),
    before=st.lists(st.booleans(), min_size=N, max_size=N),
    after=st.lists(st.booleans(), min_size=N, max_size=N),
)


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmRSS:"))


def drawn(strategy: Any, n: int) -> list[Any]:
    """``n`` examples of ``strategy`` as hypothesis generates them (varied, edge cases included)."""
    out: list[Any] = []

    @settings(
        max_examples=n,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def collect(x: Any) -> None:
        out.append(x)

    collect()
    return out


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_fuzz_published_transitions_at_a_running_server(procs):
    """Hypothesis-drawn well-typed Transitions published at a running skill server: none is learned
    (each counted), it keeps answering, its RSS stays within 1.2x, and afterwards a save/load round
    trip works and, after training, the skills still reach the Mining goal."""
    from mep_msgs.msg import Reply, Transition
    from mep_msgs.srv import LoadLibrary, SaveLibrary
    from mep_msgs_py import names as ros_names
    from mep_msgs_py.qos import LOSSLESS

    from ..conftest import wait_until
    from ..kit.calls import execute, skill_list, wait_server
    from .test_bad_input import publisher

    lib = procs.tmp / "lib.json"
    procs.start("world_sim", world="mining", seed=7)
    server = procs.start(
        "skill_server",
        seed=7,
        library_path=str(lib),
        allowed_dirs=str(procs.tmp),
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = procs.caller()
    wait_server(c)
    rss0 = rss_mb(server.pid)
    _, pub = publisher(procs, Transition, ros_names.WORLD_TRANSITIONS, LOSSLESS)
    # one message per (session, seq): a repeated key is a duplicate, dropped without a count
    batch = list({(t["session"], t["seq"]): t for t in drawn(transitions, 600)}.values())
    n0 = skill_list(c)
    for i, fields in enumerate(batch):
        pub.publish(Transition(**fields))
        if (
            i % 100 == 99
        ):  # in bursts no deeper than the skill server's hint reader (HINTS, 250): each is read
            assert skill_list(c).world == MINING.name  # still answering while it takes them
            wait_until(
                lambda i=i: skill_list(c).rejected - n0.rejected >= i + 1,
                60,
                what=f"{i + 1} counted",
            )
    wait_until(
        lambda: skill_list(c).rejected - n0.rejected >= len(batch),
        60,
        what="every published transition counted as rejected",
    )
    m = skill_list(c)
    # none is learned: only the world's own record (world/history) teaches; every one is counted
    assert (
        m.rejected - n0.rejected == len(batch)
        and m.observations == n0.observations
        and server.poll() is None
    )
    assert rss_mb(server.pid) < 1.2 * rss0 + 5, (rss0, rss_mb(server.pid))
    assert c.call(SaveLibrary, ros_names.SKILL_SERVER_SAVE, timeout=30).reply.code == Reply.OK
    assert c.call(LoadLibrary, ros_names.SKILL_SERVER_LOAD, timeout=30).reply.code == Reply.OK
    for skill in ("wood_to_1", "stone_to_1"):
        r = execute(c, skill, timeout=60)
        assert r.reply.code in (Reply.OK, Reply.FAILED), r.reply
    # and the skills still reach the Mining goal after the usual training
    from mep_msgs.srv import Reset, Train

    assert (
        c.call(
            Train, ros_names.SKILL_SERVER_TRAIN, Train.Request(steps=5000), timeout=300
        ).reply.code
        == Reply.OK
    )
    reached = 0
    for _ in range(3):
        c.call(Reset, ros_names.WORLD_RESET, timeout=10)
        reached += execute(c, "necklace_to_1", timeout=60).success
    assert reached >= 2, reached
    assert "Traceback" not in procs.log("skill_server")
    print(
        f"published {len(batch)}: learned {m.observations - n0.observations}, rejected "
        f"{m.rejected - n0.rejected}; "
        f"RSS {rss0:.0f} -> {rss_mb(server.pid):.0f} MB"
    )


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
    """Every field of a real library replaced by wrong values: LibraryError with a short message, or
    an agent that then trains without an internal error (a sample once hid an OverflowError)."""
    iface, path = trained
    base = json.loads(path.read_text())
    paths = [p for p in _paths(base) if p]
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
