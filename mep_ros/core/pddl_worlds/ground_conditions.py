"""Ground conditions and ground actions: building conditions with constant folding, their relaxed
truth and atoms, and the delete-free reachability that keeps the actions some relaxed plan applies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

Atom = tuple[str, ...]
#: a ground condition: True, False, ("lit", atom, value), ("and", [...]), ("or", [...])
Cond = Any


@dataclass
class GroundAction:
    """One ground action before it becomes a world action."""

    schema: str
    args: tuple[str, ...]
    cond: Cond
    add: tuple[Atom, ...]
    delete: tuple[Atom, ...]


def all_of(parts: list[Cond]) -> Cond:
    out: list[Cond] = []
    for p in parts:
        if p is False:
            return False
        if p is True:
            continue
        out.extend(p[1] if p[0] == "and" else [p])
    return True if not out else out[0] if len(out) == 1 else ("and", out)


def any_of(parts: list[Cond]) -> Cond:
    out: list[Cond] = []
    for p in parts:
        if p is True:
            return True
        if p is False:
            continue
        out.extend(p[1] if p[0] == "or" else [p])
    return False if not out else out[0] if len(out) == 1 else ("or", out)


def negated(c: Cond) -> Cond:
    if c is True or c is False:
        return not c
    if c[0] == "lit":
        return ("lit", c[1], 1 - c[2])
    if c[0] == "and":
        return any_of([negated(x) for x in c[1]])
    return all_of([negated(x) for x in c[1]])


def fold_constants(c: Cond, const: dict[Atom, int]) -> Cond:
    if c is True or c is False:
        return c
    if c[0] == "lit":
        v = const.get(c[1])
        return c if v is None else v == c[2]
    parts = [fold_constants(x, const) for x in c[1]]
    return all_of(parts) if c[0] == "and" else any_of(parts)


def relaxed_true(c: Cond, reached: set[Atom]) -> bool:
    """Whether ``c`` can hold in the delete relaxation (negative literals assumed satisfiable)."""
    if c is True or c is False:
        return c
    if c[0] == "lit":
        return c[2] == 0 or c[1] in reached
    if c[0] == "and":
        return all(relaxed_true(x, reached) for x in c[1])
    return any(relaxed_true(x, reached) for x in c[1])


def atoms_of(c: Cond, out: set[Atom]) -> set[Atom]:
    if c is True or c is False:
        return out
    if c[0] == "lit":
        out.add(c[1])
    else:
        for x in c[1]:
            atoms_of(x, out)
    return out


def reachable_and_folded(
    acts: list[GroundAction], init: set[Atom]
) -> tuple[list[GroundAction], set[Atom]]:
    """Actions some relaxed plan reaches, with constant atoms folded, to a fixpoint; and the
    changeable atoms."""
    while True:
        reached = {a for a in init}
        live: list[GroundAction] = []
        pending = list(acts)
        grew = True
        while grew:
            grew = False
            rest = []
            for a in pending:
                if relaxed_true(a.cond, reached):
                    live.append(a)
                    new = [x for x in a.add if x not in reached]
                    if new:
                        reached.update(new)
                        grew = True
                else:
                    rest.append(a)
            pending = rest
        changeable: set[Atom] = set()
        for a in live:
            adds = set(a.add)
            changeable.update(x for x in adds if x not in init)
            changeable.update(x for x in a.delete if x in init and x not in adds)
        const: dict[Atom, int] = {}
        for a in live:
            for x in atoms_of(a.cond, set()):
                if x not in changeable:
                    const[x] = int(x in init)
        folded: list[GroundAction] = []
        for a in live:
            cond = fold_constants(a.cond, const)
            add = tuple(x for x in dict.fromkeys(a.add) if x in changeable)
            dele = tuple(x for x in dict.fromkeys(a.delete) if x in changeable and x not in a.add)
            if cond is False or not (add or dele):
                continue
            folded.append(GroundAction(a.schema, a.args, cond, add, dele))
        if len(folded) == len(acts) and all(f.cond == a.cond for f, a in zip(folded, acts)):
            return folded, changeable
        acts = folded
