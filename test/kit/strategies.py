"""Hypothesis strategies of the fuzz tests, over Mining's interface: JSON values, anything a
duck-typed peer may put in a field, state lists, action names, and transitions as field dicts."""

from __future__ import annotations

from hypothesis import strategies as st

from mep_ros.core.port import WorldInterface
from mep_ros.core.world_file import load_world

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
#: the fields of a Transition: any values, or the right names with any states
transition_fields = st.builds(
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
