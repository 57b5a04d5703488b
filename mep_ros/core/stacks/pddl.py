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

Names: PDDL names are case-insensitive and may not be keywords; :class:`PddlNames` maps every
feature to a predicate and every action to a PDDL action (lower case, ``[a-z0-9_-]``), keeping
world names where they are valid. A feature whose name is also an action's (Baking's
``get_egg``) becomes the predicate ``<name>-on``, so the files parse with readers that refuse
shared names (unified-planning). Action names stay the world's, so a plan step is a
``world/act`` name (or its skill) as it is.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..errors import ConfigError, UnknownNameError
from ..learner.condition_fit import Condition
from ..learner.preconditions import Preconditions
from ..port import WorldInterface

#: Words a PDDL name may not be (PDDL 2.1 keywords and the durative time specifiers).
RESERVED = frozenset(
    {
        "define",
        "domain",
        "problem",
        "and",
        "or",
        "not",
        "imply",
        "either",
        "exists",
        "forall",
        "when",
        "at",
        "over",
        "all",
        "start",
        "end",
        "object",
        "number",
        "increase",
        "decrease",
        "assign",
        "scale-up",
        "scale-down",
        "total-time",
        "minimize",
        "maximize",
        "preference",
        "sometime",
        "always",
    }
)
_BAD = re.compile(r"[^a-z0-9_-]+")


def _token(text: str, prefix: str) -> str:
    s = _BAD.sub("_", str(text).lower()).strip("_-") or "unnamed"
    if not s[0].isalpha():
        s = f"{prefix}_{s}"
    return s


@dataclass(frozen=True)
class PddlNames:
    """The PDDL name of every feature (a predicate) and action, and the way back."""

    domain: str
    predicates: tuple[str, ...]
    actions: tuple[str, ...]

    @classmethod
    def of(cls, world: str, features: Sequence[str], actions: Sequence[str]) -> PddlNames:
        used: set[str] = set(RESERVED)
        acts: list[str] = []
        for a in actions:
            n = base = _token(a, "a")
            k = 2
            while n in used:
                n, k = f"{base}-{k}", k + 1
            used.add(n)
            acts.append(n)
        preds: list[str] = []
        for f in features:
            base = _token(f, "f")
            n = base if base not in used else f"{base}-on"
            k = 2
            while n in used:
                n, k = f"{base}-on-{k}", k + 1
            used.add(n)
            preds.append(n)
        return cls(_token(world, "w"), tuple(preds), tuple(acts))

    def action_index(self, name: str) -> int:
        """The world index of PDDL action ``name`` (case-insensitive, as PDDL names are)."""
        try:
            return self.actions.index(name.lower())
        except ValueError:
            raise UnknownNameError(
                f"PDDL action {name!r} is not in the domain {self.domain!r}"
            ) from None


@dataclass(frozen=True)
class PlanningModel:
    """What a planner may use of a learner: names, known effects, learned conditions (one per
    action)."""

    world: str
    features: tuple[str, ...]
    actions: tuple[str, ...]
    effects: tuple[tuple[tuple[int, int], ...], ...]
    conditions: tuple[Condition, ...]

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
        return PddlNames.of(self.world, self.features, self.actions)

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
    return f"({names.predicates[f]})" if v else f"(not ({names.predicates[f]}))"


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
        f"(define (domain {names.domain})",
        f"  (:requirements {' '.join(_requirements(model, lits, durative))})",
        "  (:predicates " + " ".join(f"({p})" for p in names.predicates) + ")",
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
        out.append(f"  ; {aname}: {_describe(c)}")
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
    model: PlanningModel, state: int, goal: Mapping[str, int], name: str = "task"
) -> str:
    """The PDDL problem: ``state`` (bitset; features at 1 are true) as ``:init``, ``goal`` as
    ``:goal``."""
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
    init = " ".join(
        f"({names.predicates[f]})" for f in range(len(model.features)) if (state >> f) & 1
    )
    return (
        f"; A task in world {model.world!r}: the state as :init, the goal as :goal.\n"
        f"(define (problem {_token(name, 'p')})\n  (:domain {names.domain})\n  (:init {init})\n"
        f"  (:goal (and {' '.join(_lit(names, f, v) for f, v in lits)}))\n)\n"
    )
