"""Shared machinery of the baselines: a compiled simulator and the evaluation episode.

:class:`FastSim` holds a world's dynamics as flat per-action tables so that the planners'
hot loops (Q-learning updates, MCTS rollouts, RRT extensions) can inline a transition
without a method call. ``FastSim.step`` consumes the caller's ``random.Random`` exactly
as :meth:`World.simulate` does, so both give the same successor for the same generator
state (a test checks this); the inlined copies in the planners follow the same recipe.

:func:`evaluate` runs the evaluation episode every planner ends with: a fresh copy of the
world, reset with a seed derived from the run seed, at most ``world.episode_length``
primitive actions, stopping as soon as the goal holds.
"""

from __future__ import annotations

import random
import time
from typing import Callable

from ..conditions import dnf_holds
from ..methods import RunResult, Status
from ..seeds import derive_seed
from ..world import World

#: Condition kinds of :attr:`FastSim.kind`.
ALWAYS, ALL_OF, ANY_BIT, GENERAL = 0, 1, 2, 3


class FastSim:
    """A world's true dynamics as flat tables (the planners use the world as a simulator).

    Per action ``a``: ``kind[a]`` (:data:`ALWAYS`, :data:`ALL_OF` with ``cmask/cwant``,
    :data:`ANY_BIT` with ``cany`` = "any of these bits is 1", or :data:`GENERAL` with the
    DNF in ``dnf``), and the effect as ``set_m``, ``keep_m`` (complement of the clear mask)
    and ``tog_m``. ``prim[a]`` is the acting feature, which single-flip noise never flips.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.n_actions = world.n_actions
        self.n_features = world.n_features
        self.kind: list[int] = []
        self.cmask: list[int] = []
        self.cwant: list[int] = []
        self.cany: list[int] = []
        self.dnf = [a.dnf for a in world.actions]
        for a in world.actions:
            d = a.dnf
            if len(d) == 1 and d[0][0] == 0:
                k, m, w, any_m = ALWAYS, 0, 0, 0
            elif len(d) == 1:
                k, m, w, any_m = ALL_OF, d[0][0], d[0][1], 0
            elif d and all(mk == wt and mk & (mk - 1) == 0 for mk, wt in d):
                k, m, w, any_m = ANY_BIT, 0, 0, 0
                for mk, _ in d:
                    any_m |= mk
            else:
                k, m, w, any_m = GENERAL, 0, 0, 0
            self.kind.append(k)
            self.cmask.append(m)
            self.cwant.append(w)
            self.cany.append(any_m)
        self.set_m = [a.effect.set_mask for a in world.actions]
        self.keep_m = [~a.effect.clear_mask for a in world.actions]
        self.tog_m = [a.effect.toggle_mask for a in world.actions]
        self.prim = [a.primary for a in world.actions]
        noise = world.noise
        self.noise_model = noise.model
        self.single_flip = noise.model == "single_flip" and world.n_features > 1 and noise.p > 0
        self.independent = noise.model == "independent_flip" and noise.p > 0
        self.p = float(noise.p)
        self.goal_mask, self.goal_want = world.goal_masks()
        # "effect is a pure set of bits": lets planners skip the keep/toggle masks
        self.pure_set = all(k == -1 for k in self.keep_m) and not any(self.tog_m)

    def holds(self, state: int, a: int) -> bool:
        """Whether action ``a``'s hidden condition holds in ``state``."""
        k = self.kind[a]
        if k == ALWAYS:
            return True
        if k == ALL_OF:
            return state & self.cmask[a] == self.cwant[a]
        if k == ANY_BIT:
            return state & self.cany[a] != 0
        return dnf_holds(self.dnf[a], state)

    def apply(self, state: int, a: int) -> int:
        """The noise-free successor (equals :meth:`World.apply`)."""
        if self.holds(state, a):
            return ((state | self.set_m[a]) & self.keep_m[a]) ^ self.tog_m[a]
        return state

    def effect(self, state: int, a: int) -> int:
        """The state after ``a``'s *known* effect, ignoring its condition (what an agent can
        predict)."""
        return ((state | self.set_m[a]) & self.keep_m[a]) ^ self.tog_m[a]

    def stepper(self, rng: random.Random) -> Callable[[int, int], int]:
        """``step(state, a)``: :meth:`step` with ``rng``, one closure over the tables for the
        planners' hot loops (the same generator use and result)."""
        kind, cmask, cwant, cany, dnf = self.kind, self.cmask, self.cwant, self.cany, self.dnf
        set_m, keep_m, tog_m, prim = self.set_m, self.keep_m, self.tog_m, self.prim
        rnd, randrange, p = rng.random, rng.randrange, self.p
        nf, nf1 = self.n_features, self.n_features - 1

        def effect(s: int, a: int) -> int:
            k = kind[a]
            if (
                k == ALWAYS
                or (k == ALL_OF and s & cmask[a] == cwant[a])
                or (k == ANY_BIT and s & cany[a])
                or (k > ANY_BIT and any(s & mk == wt for mk, wt in dnf[a]))
            ):
                return ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
            return s

        def single(s: int, a: int) -> int:
            k = kind[a]
            if (
                k == ALWAYS
                or (k == ALL_OF and s & cmask[a] == cwant[a])
                or (k == ANY_BIT and s & cany[a])
                or (k > ANY_BIT and any(s & mk == wt for mk, wt in dnf[a]))
            ):
                s = ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
            if rnd() < p:
                f = randrange(nf1)
                if f >= prim[a]:
                    f += 1
                s ^= 1 << f
            return s

        def independent(s: int, a: int) -> int:
            s = effect(s, a)
            for f in range(nf):
                if rnd() < p:
                    s ^= 1 << f
            return s

        return single if self.single_flip else independent if self.independent else effect

    def step(self, state: int, a: int, rng: random.Random) -> int:
        """One noisy transition (same generator use and result as :meth:`World.simulate`)."""
        if self.holds(state, a):
            state = ((state | self.set_m[a]) & self.keep_m[a]) ^ self.tog_m[a]
        if self.single_flip:
            if rng.random() < self.p:
                k = rng.randrange(self.n_features - 1)
                if k >= self.prim[a]:
                    k += 1
                state ^= 1 << k
        elif self.independent:
            p = self.p
            for k in range(self.n_features):
                if rng.random() < p:
                    state ^= 1 << k
        return state


def evaluate(
    method: str,
    world: World,
    seed: int,
    policy: Callable[[int, int], int | None],
    *,
    train_steps: int = 0,
    train_seconds: float = 0.0,
    extra: dict | None = None,
) -> RunResult:
    """Run the evaluation episode of one run and package the :class:`RunResult`.

    Args:
        method: method id for the result.
        world: the world (a copy is stepped; ``world`` itself is not touched).
        seed: the run seed; the environment's noise seed is derived from it.
        policy: ``policy(state, t) -> action`` (``t`` = steps taken so far); ``None`` = give up.
        train_steps, train_seconds, extra: copied into the result.
    """
    env = world.copy()
    state = env.reset(seed=derive_seed(seed, "env"))
    mask, want = world.goal_masks()
    names = [a.name for a in world.actions]
    trajectory: list[str] = []
    status = Status.FAILURE
    message = ""
    t0 = time.perf_counter()
    steps = 0
    while True:
        if state & mask == want:
            status = Status.SUCCESS
            break
        if steps >= world.episode_length:
            status = Status.FAILURE
            message = f"goal not reached within {world.episode_length} steps"
            break
        a = policy(state, steps)
        if a is None:
            status = Status.GAVE_UP
            message = "the planner found no action"
            break
        state, _ = env.step(a)
        trajectory.append(names[a])
        steps += 1
    plan_seconds = time.perf_counter() - t0
    return RunResult(
        method=method,
        world=world.name,
        seed=seed,
        status=status,
        steps=steps,
        trajectory=trajectory,
        train_steps=train_steps,
        train_seconds=train_seconds,
        plan_seconds=plan_seconds,
        message=message,
        extra=dict(extra or {}),
    )
