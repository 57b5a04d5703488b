"""The learned model of a world as PDDL text: every primitive an action with its learned
precondition and known effects.

A :class:`PlanningModel` is what a planner may use of a learner: the world's names, each
action's known effects (``feature := 0/1``) and its learned condition (a
:class:`~mep_ros.core.learner.condition_fit.Condition`: AND or OR of literals, negative
literals, none, or unknown). :func:`domain_text` writes it as a STRIPS domain with
``:negative-preconditions`` and ``:disjunctive-preconditions`` where needed (or, with
``durative=True``, as unit-duration durative actions with ``at start`` conditions and
``at end`` effects, the form PlanSys2's planners take); :func:`problem_text` writes a state and a
goal as ``:init`` and ``:goal``. An action whose condition is still unknown, or which has no
known effect, is left out with a comment saying why.

Names (:mod:`.names`): by default the world's, made valid PDDL, one 0-ary predicate per feature,
so a plan step is a ``world/act`` name as it is. A model of a world imported from PDDL
(:meth:`PlanningModel.with_pddl_names`) is written in the problem's original names instead: the
atoms ``(on a b)`` over predicates of their original arity and the objects as ``:constants``, each
ground action a parameterless action ``stack-a-b``; a plan maps back through
:meth:`~.names.PddlNames.action_index` either way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from ..errors import ConfigError, UnknownNameError
from ..learner.condition_fit import Condition
from ..learner.preconditions import Preconditions
from ..port import WorldInterface
from .names import PddlNames, token

__all__ = ["PddlNames", "PlanningModel", "domain_text", "learned_model", "problem_text"]


@dataclass(frozen=True)
class PlanningModel:
    """What a planner may use of a learner: names, known effects, learned conditions (one per
    action)."""

    world: str
    features: tuple[str, ...]
    actions: tuple[str, ...]
    effects: tuple[tuple[tuple[int, int], ...], ...]
    conditions: tuple[Condition, ...]
    #: the PDDL names to write (None: the world's, :meth:`~.names.PddlNames.of`)
    pddl_names: PddlNames | None = None

    def __post_init__(self) -> None:
        if len(self.conditions) != len(self.actions) or len(self.effects) != len(self.actions):
            raise ConfigError(
                f"planning model of {self.world!r}: {len(self.actions)} actions, "
                f"{len(self.effects)} effect rows, {len(self.conditions)} conditions"
            )

    @classmethod
    def learned(cls, interface: WorldInterface, conditions: Sequence[Condition]) -> PlanningModel:
        """The model of ``interface`` with the learner's current ``conditions`` (one per action, in
        order)."""
        return cls(
            interface.name,
            tuple(interface.features),
            tuple(interface.actions),
            tuple(tuple(map(tuple, e)) for e in interface.effects),
            tuple(conditions),
        )

    @property
    def names(self) -> PddlNames:
        if self.pddl_names is not None:
            return self.pddl_names
        return PddlNames.of(self.world, self.features, self.actions)

    def with_pddl_names(self, pddl: Mapping) -> PlanningModel:
        """This model written in an imported world's original PDDL names (``pddl``: its world
        file's ``pddl`` mapping; ConfigError naming what it lacks)."""
        names = PddlNames.original(pddl, self.world, self.features, self.actions)
        return replace(self, pddl_names=names)

    def usable(self, action: int) -> bool:
        """Whether ``action`` is in the domain (its condition is known and it has a known
        effect)."""
        return self.conditions[action].form != "unknown" and bool(self.effects[action])

    def holds(self, action: int, state: int) -> bool:
        """Whether the learned condition of ``action`` holds at ``state`` (False while unknown)."""
        return bool(self.conditions[action].holds(state))

    def apply(self, action: int, state: int) -> int:
        """The state the model predicts after ``action`` at ``state`` (unchanged where its condition
        fails)."""
        if not self.usable(action) or not self.holds(action, state):
            return state
        for f, v in self.effects[action]:
            state = (state | (1 << f)) if v else (state & ~(1 << f))
        return state

    def goal_literals(self, goal: Mapping[str, int]) -> list[tuple[int, int]]:
        """``goal`` (feature -> 0/1) as (feature index, value); a one-line error for an unknown
        feature or value."""
        if not isinstance(goal, Mapping) or not goal:
            raise ConfigError(f"goal: expected feature=0|1[,feature=0|1], got {goal!r}")
        out = []
        for f, v in goal.items():
            if f not in self.features:
                raise UnknownNameError(
                    f"goal: world {self.world!r} has no feature {f!r}; features: "
                    f"{', '.join(self.features[:12])}{', ...' if len(self.features) > 12 else ''}"
                )
            if isinstance(v, bool) or v not in (0, 1):
                raise ConfigError(f"goal {f}={v!r}: features are binary, expected 0 or 1")
            out.append((self.features.index(f), int(v)))
        return out


def learned_model(interface: WorldInterface, preconditions: Preconditions) -> PlanningModel:
    """The current planning model: the interface's known effects and each action's learned condition
    now."""
    return PlanningModel.learned(
        interface, [preconditions.condition(a) for a in range(interface.n_actions)]
    )


def _lit(names: PddlNames, f: int, v: int) -> str:
    return names.atom(f) if v else f"(not {names.atom(f)})"


def _condition(names: PddlNames, c: Condition) -> str:
    lits = [_lit(names, f, v) for f, v in c.literals]
    if c.form == "none" or not lits:
        return "(and)"
    if c.form == "any" and len(lits) > 1:
        return "(or " + " ".join(lits) + ")"
    return "(and " + " ".join(lits) + ")"


def _requirements(
    model: PlanningModel, goal: Sequence[tuple[int, int]], durative: bool
) -> list[str]:
    used = [c for a, c in enumerate(model.conditions) if model.usable(a)]
    req = [":strips"]
    if any(v == 0 for c in used for _, v in c.literals) or any(v == 0 for _, v in goal):
        req.append(":negative-preconditions")
    if any(c.form == "any" and len(c.literals) > 1 for c in used):
        req.append(":disjunctive-preconditions")
    if durative:
        req.append(":durative-actions")
    return req


def _describe(c: Condition) -> str:
    return (
        f"learned {c.form} ({len(c.literals)} literal(s)) from {c.successes} success(es), "
        f"{c.failures} failure(s), {c.errors} error(s)"
    )


def domain_text(
    model: PlanningModel, goal: Mapping[str, int] | None = None, durative: bool = False
) -> str:
    """The PDDL domain of ``model`` (``goal`` only decides whether the goal's negative literals need
    a requirement)."""
    names = model.names
    lits = model.goal_literals(goal) if goal else []
    out = [
        f"; The learned model of world {model.world!r}, written by mep_ros (docs/stacks.md).",
        "; Each action is a primitive: its precondition is the learned condition, its effects the "
        "known ones.",
    ]
    if model.pddl_names is not None:
        out.append(
            "; Names: the original PDDL problem's atoms; a ground action such as (stack a b) is "
            "the action stack-a-b."
        )
    out += [
        f"(define (domain {names.domain})",
        f"  (:requirements {' '.join(_requirements(model, lits, durative))})",
    ]
    if names.constants():  # PDDL's order: requirements, types, constants, predicates
        out.append(f"  (:constants {' '.join(names.constants())})")
    out += [
        "  (:predicates "
        + " ".join(
            "(" + " ".join([p, *(f"?x{i}" for i in range(n))]) + ")"
            for p, n in names.arities().items()
        )
        + ")",
    ]
    for a, aname in enumerate(model.actions):
        c = model.conditions[a]
        if c.form == "unknown":
            out.append(
                f"  ; {names.actions[a]} ({aname}): left out, its condition is still unknown "
                f"(no informative sample yet)"
            )
            continue
        if not model.effects[a]:
            out.append(f"  ; {names.actions[a]} ({aname}): left out, it has no known effect")
            continue
        effects = [_lit(names, f, v) for f, v in model.effects[a]]
        cond = _condition(names, c)
        label = aname if model.pddl_names is None else f"{names.actions[a]} (world action {aname})"
        out.append(f"  ; {label}: {_describe(c)}")
        if durative:
            start = "(and)" if cond == "(and)" else f"(at start {cond})"
            out.append(
                f"  (:durative-action {names.actions[a]}\n    :parameters ()\n    :duration (= "
                "?duration 1)\n"
                f"    :condition {start}\n"
                f"    :effect (and {' '.join(f'(at end {e})' for e in effects)}))"
            )
        else:
            out.append(
                f"  (:action {names.actions[a]}\n    :parameters ()\n    :precondition {cond}\n"
                f"    :effect (and {' '.join(effects)}))"
            )
    out.append(")")
    return "\n".join(out) + "\n"


def problem_text(
    model: PlanningModel, state: int, goal: Mapping[str, int], name: str | None = None
) -> str:
    """The PDDL problem ``name`` (default: the original problem's name, else ``task``): ``state``
    (bitset; features at 1 are true) as ``:init``, ``goal`` as ``:goal``."""
    names = model.names
    lits = model.goal_literals(goal)
    if (
        isinstance(state, bool)
        or not isinstance(state, int)
        or not 0 <= state < (1 << len(model.features))
    ):
        raise ConfigError(
            f"state: expected a bitset of {len(model.features)} features, got {state!r}"
        )
    init = " ".join(names.atom(f) for f in range(len(model.features)) if (state >> f) & 1)
    return (
        f"; A task in world {model.world!r}: the state as :init, the goal as :goal.\n"
        f"(define (problem {token(name or names.problem, 'p')})\n"
        f"  (:domain {names.domain})\n  (:init {init})\n"
        f"  (:goal (and {' '.join(_lit(names, f, v) for f, v in lits)}))\n)\n"
    )
