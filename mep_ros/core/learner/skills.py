"""Arms, their statistics, skills and traces: the learner's data.

An *element* of an arm is an ``int``: a primitive action index ``a >= 0``, or a reference to
the skill of unit effect ``(feature f, value v)`` encoded as ``-(1 + 2 f + v)``. An *arm* is an
immutable tuple of elements; two arms are the same arm when their tuples are equal.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import NamedTuple

from .models import Model

#: A unit effect (feature index, value).
Effect = tuple[int, int]
#: An arm: a tuple of elements.
Arm = tuple[int, ...]


def skill_element(effect: Effect) -> int:
    """The element that refers to the skill of ``effect``."""
    return -(1 + 2 * effect[0] + effect[1])


def element_effect(element: int) -> Effect:
    """The effect of a skill-reference element (``element < 0``)."""
    k = -element - 1
    return (k >> 1, k & 1)


def is_skill(element: int) -> bool:
    """Whether ``element`` refers to a skill (else it is a primitive action)."""
    return element < 0


def holds(state: int, effect: Effect) -> bool:
    """Whether unit effect ``effect`` holds in ``state``."""
    return (state >> effect[0]) & 1 == effect[1]


class Step(NamedTuple):
    """One entry of a trace: the element run, the states before and after it, the arm it ran."""

    element: int
    before: int
    after: int
    inner: Arm | None  # for a skill element: the arm that skill ran (None if it ran none)


@dataclass
class ArmStats:
    """Per (skill, arm): tries ``n_t``, successes ``n_s``, the dataset and its success model.

    The dataset is a reservoir (Algorithm R) of at most ``cap`` (start state, success) pairs;
    ``seen`` counts every pair ever offered, ``fit_seen`` the value of ``seen`` at the last fit.
    """

    arm: Arm
    initial: bool = False
    n_t: int = 0
    n_s: int = 0
    states: list[int] = field(default_factory=list)
    labels: list[int] = field(default_factory=list)
    seen: int = 0
    fit_seen: int = 0
    model: Model | None = None
    #: executions of this arm (not window observations) and the primitive steps they took in all
    n_exec: int = 0
    cost: int = 0
    #: for an arm built by precondition repair: (action, form, literals) of the condition it was
    #: built from
    built: tuple | None = None

    def record(self, state: int, success: bool, cap: int, rng: random.Random) -> None:
        """Add one observation to the counts and the reservoir."""
        self.n_t += 1
        self.n_s += int(success)
        self.seen += 1
        if len(self.states) < cap:
            self.states.append(state)
            self.labels.append(int(success))
        else:
            j = rng.randrange(self.seen)
            if j < cap:
                self.states[j] = state
                self.labels[j] = int(success)

    def length(self, by_steps: bool) -> float:
        """``||arm||`` of eq. (5): elements, or (``by_steps``) mean primitive steps per
        execution."""
        if by_steps and self.n_exec:
            return max(1.0, self.cost / self.n_exec)
        return float(len(self.arm))

    @property
    def count_p(self) -> float:
        """The count fallback ``(N_s + 1) / (N_t + 2)``."""
        return (self.n_s + 1.0) / (self.n_t + 2.0)


@dataclass
class Skill:
    """The skill of one unit effect: its arms (insertion-ordered) and the arms it retired."""

    effect: Effect
    name: str
    arms: dict[Arm, ArmStats] = field(default_factory=dict)
    #: arms that left (retired or evicted) and are not re-admitted: an insertion-ordered set,
    #: bounded by :meth:`retire` so a server that runs for days keeps bounded memory
    retired: dict[Arm, None] = field(default_factory=dict)
    #: bumped whenever an arm enters, leaves or is refitted (invalidates the batch predictor)
    version: int = 0
    attempts: int = 0
    successes: int = 0
    cache: object | None = None  # (version, order, predictor, model_positions)

    def retire(self, arm: Arm, cap: int) -> None:
        """Remember ``arm`` as retired; past ``cap`` entries the oldest is forgotten (and may
        return)."""
        self.retired.pop(arm, None)
        self.retired[arm] = None
        while len(self.retired) > cap:
            del self.retired[next(iter(self.retired))]
