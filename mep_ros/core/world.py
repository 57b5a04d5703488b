"""The world engine: binary feature worlds with hidden conditions, known effects and noise.

A :class:`World` is built from a world file (see :mod:`mep_ros.core.world_file`) and holds
everything compiled for speed: the state is a Python ``int`` bitset (bit *i* = feature *i*),
each action's hidden condition is a DNF over bitmasks and its known effect three masks
(set, clear, toggle). It behaves like a Gymnasium environment (``reset(seed=...)``,
``step(action)``) and also offers pure functions for planners that use it as a simulator
(:meth:`World.apply`, :meth:`World.simulate`), which never touch the environment's state or
random generator.

Transitions follow the paper's eq. (1): ``s' = T(s (+) e)`` when the action's condition holds
in ``s``, else ``T(s)``, where ``T`` is the noise model.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np

from .conditions import Condition, Dnf, dnf_holds
from .errors import ConfigError, UnknownNameError

#: Noise model names understood by :class:`Noise`.
NOISE_MODELS = ("single_flip", "independent_flip", "none")


@dataclass(frozen=True)
class Noise:
    """The exogenous transition noise ``T``.

    - ``single_flip`` (default): with probability ``p`` exactly one uniformly chosen feature
      other than the acting one flips, after the effect (the original code's model).
    - ``independent_flip``: every feature flips independently with probability ``p``.
    - ``none``: deterministic transitions.
    """

    model: str = "single_flip"
    p: float = 0.05

    def __post_init__(self) -> None:
        if self.model not in NOISE_MODELS:
            raise ConfigError(
                f"noise.model: unknown noise model {self.model!r}; expected one of "
                f"{', '.join(NOISE_MODELS)}"
            )
        if (
            isinstance(self.p, bool)
            or not isinstance(self.p, (int, float))
            or not 0.0 <= float(self.p) <= 1.0
        ):
            raise ConfigError(f"noise.p: expected a probability in [0, 1], got {self.p!r}")


@dataclass(frozen=True)
class Effect:
    """A known effect: unit effects ``feature := value`` (or toggles), compiled to masks."""

    assignments: tuple[tuple[str, int | str], ...]
    set_mask: int
    clear_mask: int
    toggle_mask: int

    def apply(self, state: int) -> int:
        """Apply the effect to a bitset state."""
        return ((state | self.set_mask) & ~self.clear_mask) ^ self.toggle_mask

    def __str__(self) -> str:
        return ", ".join(f"{f} := {v}" for f, v in self.assignments)


@dataclass(frozen=True)
class Action:
    """A primitive action: a name, a known effect, a hidden condition and its acting feature."""

    name: str
    index: int
    effect: Effect
    condition: Condition
    dnf: Dnf
    primary: int  # index of the acting feature (noise never flips it under single_flip)


@dataclass(frozen=True)
class StepInfo:
    """What the world knows about one transition. ``condition_held`` is never shown to a learner."""

    action: int
    condition_held: bool
    flipped: int  # bitmask of the features the noise flipped


@dataclass
class World:
    """A compiled world: features, actions, noise, initial state, goal and episode length.

    Build one with :func:`mep_ros.core.world_file.load_world` or :meth:`from_parts`.
    """

    name: str
    features: tuple[str, ...]
    actions: tuple[Action, ...]
    initial_state: int
    goal: tuple[tuple[str, int], ...]
    episode_length: int
    noise: Noise = field(default_factory=Noise)
    description: str = ""
    curriculum: tuple[tuple[tuple[str, int], ...], ...] = ()
    version: int = 1
    source: str = "<memory>"
    dag: bool = False
    #: an imported PDDL problem's domain, problem and original names (world file key ``pddl``), else
    #: empty
    pddl: dict = field(default_factory=dict)
    state: int = field(init=False, default=0)
    _rng: random.Random = field(init=False, repr=False, default_factory=lambda: random.Random(0))

    def __post_init__(self) -> None:
        self.feature_index = {f: i for i, f in enumerate(self.features)}
        self.action_index = {a.name: a.index for a in self.actions}
        self.n_features = len(self.features)
        self.n_actions = len(self.actions)
        self.full_mask = (1 << self.n_features) - 1
        # hot-path tables, indexed by action
        self._dnf = [a.dnf for a in self.actions]
        self._set = [a.effect.set_mask for a in self.actions]
        self._clear = [~a.effect.clear_mask for a in self.actions]
        self._toggle = [a.effect.toggle_mask for a in self.actions]
        self._primary = [a.primary for a in self.actions]
        # condition kinds: 0 = one conjunctive term (s & mask == want); 1 = OR of single positive
        # bits (s & mask != 0); 2 = general DNF
        self._kind = [
            0 if len(d) == 1 else 1 if d and all(m == w and m & (m - 1) == 0 for m, w in d) else 2
            for d in self._dnf
        ]
        self._mask0 = [
            d[0][0] if len(d) == 1 else sum(m for m, _ in d) if k == 1 else 0
            for d, k in zip(self._dnf, self._kind)
        ]
        self._want0 = [d[0][1] if len(d) == 1 else 0 for d in self._dnf]
        # step()'s table: one tuple per action, and the StepInfo of a noise-free step (shared: it is
        # frozen)
        self._ops = list(
            zip(
                self._kind,
                self._mask0,
                self._want0,
                self._set,
                self._clear,
                self._toggle,
                self._primary,
                self._dnf,
            )
        )
        self._quiet = [(StepInfo(i, False, 0), StepInfo(i, True, 0)) for i in range(self.n_actions)]
        self.state = self.initial_state

    # -------------------------------------------------------------------------- naming
    def action_id(self, action: int | str) -> int:
        """The index of an action given by index or name."""
        if isinstance(action, str):
            try:
                return self.action_index[action]
            except KeyError:
                raise UnknownNameError(
                    f"world {self.name!r} has no action {action!r}; actions: "
                    f"{', '.join(self.action_index)}"
                ) from None
        if (
            isinstance(action, bool)
            or not isinstance(action, (int, np.integer))
            or not 0 <= int(action) < self.n_actions
        ):
            raise UnknownNameError(
                f"world {self.name!r} has no action index {action!r} (0..{self.n_actions - 1})"
            )
        return int(action)

    def feature_id(self, feature: int | str) -> int:
        """The index of a feature given by index or name."""
        if isinstance(feature, str):
            try:
                return self.feature_index[feature]
            except KeyError:
                raise UnknownNameError(
                    f"world {self.name!r} has no feature {feature!r}; features: "
                    f"{', '.join(self.features)}"
                ) from None
        if not 0 <= int(feature) < self.n_features:
            raise UnknownNameError(f"world {self.name!r} has no feature index {feature!r}")
        return int(feature)

    # -------------------------------------------------------------------------- pure dynamics
    def applicable(self, state: int, action: int) -> bool:
        """Whether the hidden condition of ``action`` holds in ``state``."""
        k = self._kind[action]
        if k == 0:
            return state & self._mask0[action] == self._want0[action]
        if k == 1:
            return state & self._mask0[action] != 0
        return dnf_holds(self._dnf[action], state)

    def apply(self, state: int, action: int) -> int:
        """The noise-free successor of ``state`` under ``action`` (unchanged if the condition
        fails)."""
        k = self._kind[action]
        if k == 0:
            if state & self._mask0[action] != self._want0[action]:
                return state
        elif k == 1:
            if not state & self._mask0[action]:
                return state
        elif not dnf_holds(self._dnf[action], state):
            return state
        return ((state | self._set[action]) & self._clear[action]) ^ self._toggle[action]

    def simulate(self, state: int, action: int, rng: random.Random) -> int:
        """One noisy transition from ``state`` with the caller's generator (planners' simulator)."""
        return self._transition(state, action, rng)[0]

    def _transition(self, state: int, action: int, rng: random.Random) -> tuple[int, bool, int]:
        k = self._kind[action]
        if k == 0:
            held = state & self._mask0[action] == self._want0[action]
        elif k == 1:
            held = state & self._mask0[action] != 0
        else:
            held = dnf_holds(self._dnf[action], state)
        if held:
            state = ((state | self._set[action]) & self._clear[action]) ^ self._toggle[action]
        noise = self.noise
        flipped = 0
        if noise.model == "single_flip":
            if self.n_features > 1 and rng.random() < noise.p:
                k = rng.randrange(self.n_features - 1)
                if k >= self._primary[action]:
                    k += 1
                flipped = 1 << k
        elif noise.model == "independent_flip":
            p = noise.p
            for k in range(self.n_features):
                if rng.random() < p:
                    flipped |= 1 << k
        return state ^ flipped, held, flipped

    # -------------------------------------------------------------------------- environment
    def reset(self, seed: int | None = None, state: int | None = None) -> int:
        """Reset to the initial state (or ``state``); reseed the noise generator when ``seed`` is
        given."""
        if seed is not None:
            self._rng = random.Random(seed)
        self.state = self.initial_state if state is None else int(state) & self.full_mask
        return self.state

    def step(self, action: int | str) -> tuple[int, StepInfo]:
        """Execute one primitive action; returns the new state and a :class:`StepInfo`.

        The same transition as :meth:`simulate` with the world's generator (the same draws in the
        same order), written out flat: the hot path of every in-process rollout.
        """
        if type(action) is not int or not 0 <= action < self.n_actions:
            action = self.action_id(action)
        noise = self.noise
        if noise.model == "independent_flip":
            self.state, held, flipped = self._transition(self.state, action, self._rng)
            return self.state, StepInfo(action, held, flipped)
        kind, mask, want, set_, keep, toggle, primary, dnf = self._ops[action]
        s = self.state
        if kind == 0:
            held = s & mask == want
        elif kind == 1:
            held = s & mask != 0
        else:
            held = dnf_holds(dnf, s)
        if held:
            s = ((s | set_) & keep) ^ toggle
        if noise.model == "single_flip" and self.n_features > 1 and self._rng.random() < noise.p:
            k = self._rng.randrange(self.n_features - 1)
            if k >= primary:
                k += 1
            self.state = s ^ (1 << k)
            return self.state, StepInfo(action, held, 1 << k)
        self.state = s
        return s, self._quiet[action][held]

    # -------------------------------------------------------------------------- goals & states
    def goal_masks(
        self, goal: Iterable[tuple[str, int]] | Mapping[str, int] | None = None
    ) -> tuple[int, int]:
        """``(mask, want)`` such that a state meets the goal iff ``state & mask == want``."""
        items = self.goal if goal is None else (goal.items() if isinstance(goal, Mapping) else goal)
        mask = want = 0
        for f, v in items:
            i = self.feature_id(f)
            if v not in (0, 1):
                raise ConfigError(f"goal {f}={v!r}: features are binary, expected 0 or 1")
            mask |= 1 << i
            want |= int(v) << i
        return mask, want

    def satisfies(
        self, state: int, goal: Iterable[tuple[str, int]] | Mapping[str, int] | None = None
    ) -> bool:
        """Whether ``state`` meets ``goal`` (the world's test goal by default)."""
        mask, want = self.goal_masks(goal)
        return state & mask == want

    def to_array(self, state: int) -> np.ndarray:
        """The state as a 0/1 ``uint8`` vector of length ``n_features``."""
        return np.array([(state >> i) & 1 for i in range(self.n_features)], dtype=np.uint8)

    def from_array(self, values: Sequence[int]) -> int:
        """A bitset state from a 0/1 sequence of length ``n_features``."""
        if len(values) != self.n_features:
            raise ConfigError(
                f"state has {len(values)} values, world {self.name!r} has {self.n_features} "
                "features"
            )
        s = 0
        for i, v in enumerate(values):
            if int(v) not in (0, 1):
                raise ConfigError(f"state[{i}] ({self.features[i]}) = {v!r}: features are binary")
            s |= int(v) << i
        return s

    def describe_state(self, state: int) -> str:
        """The features that are 1 in ``state``, comma separated (``-`` when none)."""
        on = [f for i, f in enumerate(self.features) if (state >> i) & 1]
        return ", ".join(on) if on else "-"

    def copy(self) -> "World":
        """An independent environment on the same compiled world (own state and generator)."""
        w = World(
            self.name,
            self.features,
            self.actions,
            self.initial_state,
            self.goal,
            self.episode_length,
            self.noise,
            self.description,
            self.curriculum,
            self.version,
            self.source,
            self.dag,
            self.pddl,
        )
        w.state = self.state
        return w

    def with_noise(self, noise: Noise) -> "World":
        """The same world under another noise model."""
        w = self.copy()
        w.noise = noise
        return w


def parse_goal(text: str) -> dict[str, int]:
    """Parse a goal written ``necklace=1`` or ``a=1,b=0`` into ``{feature: value}`` (ConfigError
    naming the bad part)."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigError("goal: empty; expected feature=0|1[,feature=0|1]")
    goal: dict[str, int] = {}
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        name, sep, value = part.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name or value not in ("0", "1"):
            raise ConfigError(
                f"goal {text!r}: expected feature=0|1[,feature=0|1], bad part {part!r}"
            )
        goal[name] = int(value)
    if not goal:
        raise ConfigError(f"goal {text!r} is empty; expected feature=0|1[,feature=0|1]")
    return goal
