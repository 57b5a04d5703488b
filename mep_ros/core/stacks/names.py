"""PDDL names of a planning model: the world's names made valid PDDL, or an imported PDDL problem's
original atoms and ground actions, and the way back from a planned action to the world's.

:meth:`PddlNames.of` keeps world names where they are valid PDDL (lower case, ``[a-z0-9_-]``, no
keyword; a feature whose name is also an action's becomes ``<name>-on``): one 0-ary predicate per
feature. :meth:`PddlNames.original` takes a world's ``pddl`` mapping (``mep worlds import``): each
feature is its original ground atom (``on_a_b`` -> predicate ``on``, objects ``a b``: the domain's
``(on ?x0 ?x1)`` and its constant objects), each ground action a parameterless action named by its
original words joined with ``-`` (``stack_a_b`` = ``(stack a b)`` -> ``stack-a-b``), so a plan reads
as the original ground actions and :meth:`PddlNames.action_index` maps it back to world actions.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..errors import ConfigError, UnknownNameError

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
_ATOM = re.compile(r"\(\s*([^()\s]+(?:\s+[^()\s]+)*)\s*\)")


def token(text: str, prefix: str) -> str:
    """``text`` as a PDDL name: lower case, ``[a-z0-9_-]``, starting with a letter (``prefix_``)."""
    s = _BAD.sub("_", str(text).lower()).strip("_-") or "unnamed"
    if not s[0].isalpha():
        s = f"{prefix}_{s}"
    return s


def _unique(base: str, used: set[str]) -> str:
    n, k = base, 2
    while n in used:
        n, k = f"{base}-{k}", k + 1
    used.add(n)
    return n


def _words(text: object, where: str) -> tuple[str, ...]:
    m = _ATOM.fullmatch(str(text).strip())
    if not m:
        raise ConfigError(f"{where}: expected a ground PDDL atom such as '(on a b)', got {text!r}")
    return tuple(w.lower() for w in m.group(1).split())


@dataclass(frozen=True)
class PddlNames:
    """Per feature its predicate and objects, per action its PDDL name, and the way back."""

    domain: str
    predicates: tuple[str, ...]
    actions: tuple[str, ...]
    #: per feature, the objects of its atom (empty: every predicate is 0-ary, the world's names)
    args: tuple[tuple[str, ...], ...] = ()
    problem: str = "task"

    @classmethod
    def of(cls, world: str, features: Sequence[str], actions: Sequence[str]) -> PddlNames:
        """The world's names, made valid PDDL."""
        used: set[str] = set(RESERVED)
        acts = [_unique(token(a, "a"), used) for a in actions]
        preds: list[str] = []
        for f in features:
            base = token(f, "f")
            n = base if base not in used else f"{base}-on"
            k = 2
            while n in used:
                n, k = f"{base}-on-{k}", k + 1
            used.add(n)
            preds.append(n)
        return cls(token(world, "w"), tuple(preds), tuple(acts))

    @classmethod
    def original(
        cls, pddl: Mapping, world: str, features: Sequence[str], actions: Sequence[str]
    ) -> PddlNames:
        """The original names of an imported world (``pddl``: the world file's ``pddl`` mapping).

        Raises ConfigError naming the first feature or action the mapping does not name.
        """
        if not pddl:
            raise ConfigError(
                f"world {world!r} has no 'pddl' mapping (only worlds made by 'mep worlds import' "
                "have original PDDL names)"
            )
        texts = {k: pddl.get(k) or {} for k in ("features", "actions")}
        for key, names in (("features", features), ("actions", actions)):
            missing = [n for n in names if n not in texts[key]]
            if missing:
                raise ConfigError(
                    f"world {world!r}: pddl.{key} names no PDDL text for {missing[0]!r}"
                    f"{f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''}"
                )
        atoms = [_words(texts["features"][f], f"pddl.features.{f}") for f in features]
        arity: dict[str, int] = {}
        for f, (p, *objs) in zip(features, atoms):
            if arity.setdefault(p, len(objs)) != len(objs):
                raise ConfigError(f"world {world!r}: pddl.features.{f}: {p} with two arities")
        objects = {o for _, *objs in atoms for o in objs}
        used = set(RESERVED) | set(arity) | objects
        acts = [
            _unique(token("-".join(_words(texts["actions"][a], f"pddl.actions.{a}")), "a"), used)
            for a in actions
        ]
        return cls(
            token(pddl.get("domain") or world, "w"),
            tuple(a[0] for a in atoms),
            tuple(acts),
            tuple(tuple(a[1:]) for a in atoms),
            token(pddl.get("problem") or "task", "p"),
        )

    def objects(self, f: int) -> tuple[str, ...]:
        """The objects of feature ``f``'s atom (none for a world name)."""
        return self.args[f] if self.args else ()

    def atom(self, f: int) -> str:
        """Feature ``f`` as a PDDL atom: ``(on a b)``, or ``(wood)`` for a world name."""
        return "(" + " ".join((self.predicates[f], *self.objects(f))) + ")"

    def arities(self) -> dict[str, int]:
        """Every predicate and its arity, in the order of the features."""
        out: dict[str, int] = {}
        for f, p in enumerate(self.predicates):
            out.setdefault(p, len(self.objects(f)))
        return out

    def constants(self) -> tuple[str, ...]:
        """The objects the atoms name, in order of first use (the domain's ``:constants``)."""
        return tuple(dict.fromkeys(o for objs in self.args for o in objs))

    def action_index(self, name: str) -> int:
        """The world index of PDDL action ``name`` (case-insensitive, as PDDL names are)."""
        try:
            return self.actions.index(name.lower())
        except ValueError:
            raise UnknownNameError(
                f"PDDL action {name!r} is not in the domain {self.domain!r}"
            ) from None
