"""How right a learned model is: each action's learned condition against the world's true one, and
the totals.

A condition is compared as the set of literals ``(feature, value)`` it mentions (a unit such as
``f != 0`` reads as ``(f, 1)``). Per action: the learned and the true text, the literals both have,
and whether the learned condition is *exact*: the same literals in the same form (an AND for a
conjunction of units, an OR for a disjunction, one literal either way, ``none`` for no condition).
Totals: literal precision (learned literals that are true) and recall (true literals learned), both
over every (action, literal) pair, and the count of exact conditions. Used by ``mep library
compare`` and by the experiment table's "exact" column.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from .conditions import AllOf, AnyOf, Unit
from .world import World


def literals_of(c: Any) -> frozenset[tuple[str, int]]:
    """The literals a condition tree mentions (a unit that holds for both values mentions none)."""
    if isinstance(c, Unit):
        ok0, ok1 = c.holds_for(0), c.holds_for(1)
        return frozenset() if ok0 == ok1 else frozenset({(c.feature, 1 if ok1 else 0)})
    out: set[tuple[str, int]] = set()
    for ch in c.children:
        out |= literals_of(ch)
    return frozenset(out)


def true_form(c: Any) -> str:
    """``none``, ``all``, ``any`` or ``nested`` (a mix: never learned exactly by an AND or an OR of
    literals)."""
    lits = literals_of(c)
    if not lits:
        return "none"
    if len(lits) == 1:
        return "one"
    if isinstance(c, AllOf) and all(isinstance(x, Unit) for x in c.children):
        return "all"
    if isinstance(c, AnyOf) and all(isinstance(x, Unit) for x in c.children):
        return "any"
    return "nested"


@dataclass(frozen=True)
class ActionComparison:
    """One action: its learned and true conditions, as text and literal sets, and whether they agree
    exactly."""

    action: str
    learned_form: str
    learned: frozenset[tuple[str, int]]
    true_text: str
    true: frozenset[tuple[str, int]]
    exact: bool

    def to_dict(self) -> dict[str, Any]:
        return {
            "action": self.action,
            "learned_form": self.learned_form,
            "learned": sorted([f, v] for f, v in self.learned),
            "true": self.true_text,
            "true_literals": sorted([f, v] for f, v in self.true),
            "exact": self.exact,
        }


@dataclass(frozen=True)
class Comparison:
    """Every action's comparison and the totals."""

    actions: tuple[ActionComparison, ...]

    @property
    def both(self) -> int:
        return sum(len(a.learned & a.true) for a in self.actions)

    @property
    def precision(self) -> float | None:
        n = sum(len(a.learned) for a in self.actions)
        return self.both / n if n else None

    @property
    def recall(self) -> float | None:
        n = sum(len(a.true) for a in self.actions)
        return self.both / n if n else None

    @property
    def exact(self) -> int:
        return sum(a.exact for a in self.actions)

    def to_dict(self) -> dict[str, Any]:
        return {
            "actions": [a.to_dict() for a in self.actions],
            "precision": self.precision,
            "recall": self.recall,
            "exact": self.exact,
            "n_actions": len(self.actions),
            "share_exact": self.exact / len(self.actions) if self.actions else None,
        }


def compare(rows: Iterable[Mapping[str, Any]], world: World) -> Comparison:
    """Compare learned conditions (rows as :meth:`MepAgent.conditions` gives them: ``action``,
    ``form``, ``literals`` as ``[feature, value]``) with ``world``'s true conditions, in the world's
    action order."""
    learned = {str(r["action"]): r for r in rows}
    out = []
    for a in world.actions:
        r = learned.get(a.name, {"form": "unknown", "literals": ()})
        form = str(r["form"])
        lset = frozenset((str(f), int(v)) for f, v in r.get("literals", ()))
        tset, tform = literals_of(a.condition), true_form(a.condition)
        exact = lset == tset and (
            form == "none"
            if tform == "none"
            else form in ("all", "any")
            if tform == "one"
            else form == tform
        )
        out.append(ActionComparison(a.name, form, lset, str(a.condition), tset, exact))
    return Comparison(tuple(out))
