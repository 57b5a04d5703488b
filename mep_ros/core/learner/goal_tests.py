"""Goal tests: before each training decision, an action the goal may need, run where its outcome
teaches something.

:func:`goal_test` picks, among the goal's chain (:mod:`.goal_chain`), an action whose outcome this
state leaves open: its learned condition holds but the samples do not settle it, or features new
to it are on (off at all its failures) and it never worked or its learned condition says no here.
:func:`goal_step` is chain and test at once, as the training loop asks every decision; in a large
world both read the conditions' :class:`~.state_view.StateView`.
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence

import numpy as np

from .goal_chain import chain_array, chain_loops
from .preconditions import Preconditions
from .skills import Effect


def tests_array(state: int, chain: np.ndarray, conditions: Preconditions, batch: int) -> np.ndarray:
    """The actions of ``chain`` :func:`goal_test` may pick at ``state``, in chain order."""
    if not len(chain):
        return chain
    conditions.fresh(chain)
    return conditions.view.at(state, batch).tests(chain)


def goal_test(
    rng: random.Random, state: int, chain: Sequence[int], conditions: Preconditions, batch: int
) -> int | None:
    """An action of the goal's chain to run at ``state`` now, or ``None`` (see module docstring).

    One whose learned condition holds here while its samples leave the outcome open (``open_at``: a
    condition learned from one or two successes; it moves the state towards the goal, and its
    outcome checks the condition), or one this state can teach about otherwise: at least ``batch``
    features new to it are on (one outcome then speaks for all of them), and it never worked while
    its presumed condition (if any) does not fail here, or its learned condition says no here (a
    success would show another parent). An action known to work here is not run for its own sake:
    that would rehearse the plan instead of learning (the demo robot cells lost 5-9 of 50 runs to
    it).

    Args:
        rng: the learner's random generator (one draw when there is a choice).
        state: the current state.
        chain: the goal's chain (:func:`goal_chain`).
        conditions: the learned preconditions.
        batch: fewest new features (at least 1).
    """
    if conditions.table is None:
        tests = _tests_loops(state, chain, conditions, batch)
    else:
        tests = tests_array(state, np.asarray(chain, dtype=np.int64), conditions, batch)
    return _pick(rng, tests)


def _tests_loops(
    state: int, chain: Sequence[int], conditions: Preconditions, batch: int
) -> list[int]:
    """:func:`tests_array` as a loop over the chain (a small world's)."""
    tests = []
    evidence, need = conditions.evidence, max(1, batch)
    for a, verdict in zip(chain, conditions.holds_at(chain, state)):  # verdict None: not known yet
        ev = evidence[a]
        if ev.worked and verdict:
            if ev.open_at(state):
                tests.append(a)
        elif (
            ev.monotone
            and (state & ~ev.failed_on).bit_count() >= need
            and (  # ev.new_features(state), inline
                verdict is False if ev.worked else verdict is not False
            )
        ):
            tests.append(a)
    return tests


def _pick(rng: random.Random, tests: Sequence[int]) -> int | None:
    """One of ``tests`` (a draw only when there is a choice), or ``None``."""
    if not len(tests):
        return None
    return int(tests[0] if len(tests) == 1 else tests[rng.randrange(len(tests))])


def goal_step(
    rng: random.Random,
    state: int,
    goal: Sequence[Effect],
    producers: Mapping[Effect, Sequence[int]],
    conditions: Preconditions,
    depth: int,
    untried_parents: bool,
    batch: int,
) -> int | None:
    """:func:`goal_test` over :func:`goal_chain` (what a training decision asks first)."""
    if conditions.table is None:
        chain = chain_loops(state, goal, producers, conditions, depth, untried_parents)
        return _pick(rng, _tests_loops(state, chain, conditions, batch))
    # the chain's fits are fresh
    chain = chain_array(state, goal, producers, conditions, depth, untried_parents)
    return _pick(rng, conditions.view.at(state, batch).tests(chain) if len(chain) else chain)
