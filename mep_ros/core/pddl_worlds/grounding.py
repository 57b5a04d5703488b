"""Grounding a PDDL problem into a world: typed binding, relaxed reachability, static folding,
names.

Steps (docs/pddl.md): every schema is bound over the typed objects, pruned while binding by its
static literals (predicates no action changes; PDDLGym's action predicates count as true for every
typed grounding); then delete-free reachability from the initial state keeps the actions some
relaxed plan can apply; atoms no kept action can change are folded into constants, conditions are
simplified with them, and both repeat to a fixpoint. What is left: features = the atoms some
reachable action changes; one world action per ground action (add -> 1, delete -> 0, add wins; the
first add effect acts); its condition = the precondition over features; the goal = the problem's
goal literals. The episode length is ``episode_factor`` times the shortest plan (the oracle's).
Ground conditions and the reachability fixpoint: :mod:`.ground_conditions`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from itertools import product
from typing import Any

from .ground_conditions import (
    Atom,
    Cond,
    GroundAction,
    all_of,
    any_of,
    negated,
    reachable_and_folded,
)
from .reader import Domain, PddlError, Problem

#: most ground actions built before grounding gives up (a world this large trains too slowly anyway)
MAX_GROUND_ACTIONS = 200_000
#: default multiple of the shortest plan's length taken as the episode length
EPISODE_FACTOR = 3.0
ACTION_PREDICATES = ("auto", "pddlgym", "none")


class _Types:
    def __init__(self, dom: Domain, objects: dict[str, str]) -> None:
        self.parent = dict(dom.types)
        self.objects = objects
        self._cache: dict[str, list[str]] = {}

    def is_a(self, t: str, want: str) -> bool:
        seen = set()
        while t not in seen:
            if t == want:
                return True
            seen.add(t)
            t = self.parent.get(t, "object")
        return want == "object"

    def of(self, want: str) -> list[str]:
        if want not in self._cache:
            self._cache[want] = [o for o, t in self.objects.items() if self.is_a(t, want)]
        return self._cache[want]


def _changed_predicates(dom: Domain) -> set[str]:
    out: set[str] = set()

    def walk(e: Any) -> None:
        if not isinstance(e, list) or not e:
            return
        if e[0] == "and":
            for x in e[1:]:
                walk(x)
        elif e[0] == "forall":
            walk(e[2])
        elif e[0] == "not":
            walk(e[1])
        else:
            out.add(e[0])

    for s in dom.schemas:
        walk(s.effect)
    return out


class _Grounder:
    def __init__(self, dom: Domain, prob: Problem, action_predicates: str) -> None:
        if action_predicates not in ACTION_PREDICATES:
            raise PddlError(
                f"action_predicates: expected one of {ACTION_PREDICATES}, got {action_predicates!r}"
            )
        self.dom, self.prob = dom, prob
        objects = dict(dom.constants)
        objects.update(prob.objects)
        self.types = _Types(dom, objects)
        self.fluent_preds = _changed_predicates(dom)
        use_ap = action_predicates == "pddlgym" or (
            action_predicates == "auto" and bool(dom.action_predicates)
        )
        self.init = set(prob.init)
        # an action predicate the problem lists in :init is read from there (PDDLGym writes some
        # that way)
        listed = {atom[0] for atom in self.init}
        self.always = set(dom.action_predicates) - self.fluent_preds - listed if use_ap else set()
        for atom in self.init:
            if atom[0] not in dom.predicates:
                raise PddlError(f"{prob.source}: :init names an unknown predicate {atom[0]!r}")
        self.where = f"{prob.source}"

    # ---------------------------------------------------------------- formulas
    def static_value(self, atom: Atom) -> bool | None:
        """The value of an atom no action changes, else ``None``."""
        if atom[0] == "=":
            return atom[1] == atom[2]
        if atom[0] in self.fluent_preds:
            return None
        if atom[0] in self.always:
            return True
        return atom in self.init

    def ground(self, e: Any, b: dict[str, str], where: str) -> Cond:
        """A precondition or goal expression under binding ``b``, static atoms folded."""
        if not isinstance(e, list):
            raise PddlError(f"{where}: expected a (formula), got {e!r}")
        if not e:
            return True
        head = e[0]
        if head == "and":
            return all_of([self.ground(x, b, where) for x in e[1:]])
        if head == "or":
            return any_of([self.ground(x, b, where) for x in e[1:]])
        if head == "not":
            if len(e) != 2:
                raise PddlError(f"{where}: (not X) takes one formula")
            return negated(self.ground(e[1], b, where))
        if head == "imply":
            if len(e) != 3:
                raise PddlError(f"{where}: (imply A B) takes two formulas")
            return any_of([negated(self.ground(e[1], b, where)), self.ground(e[2], b, where)])
        if head in ("forall", "exists"):
            if len(e) != 3 or not isinstance(e[1], list):
                raise PddlError(f"{where}: ({head} (?vars) formula) expected")
            parts = [self.ground(e[2], {**b, **nb}, where) for nb in self.bindings(e[1], where)]
            return all_of(parts) if head == "forall" else any_of(parts)
        if head in ("when", "increase", "decrease", ">", "<", ">=", "<="):
            raise PddlError(f"{where}: {head} cannot be a world (numeric or conditional)")
        if not isinstance(head, str) or head.startswith("?"):
            raise PddlError(f"{where}: unreadable formula {e!r}")
        atom = tuple([head] + [self.arg(x, b, where) for x in e[1:]])
        if head != "=" and head not in self.dom.predicates:
            raise PddlError(f"{where}: unknown predicate {head!r}")
        v = self.static_value(atom)
        if v is not None:
            return v
        return ("lit", atom, 1)

    def arg(self, x: Any, b: dict[str, str], where: str) -> str:
        if isinstance(x, list):
            raise PddlError(f"{where}: function terms cannot be a world (numeric fluents)")
        if x.startswith("?"):
            if x not in b:
                raise PddlError(f"{where}: unbound variable {x}")
            return b[x]
        if x not in self.types.objects:
            raise PddlError(f"{where}: unknown object {x!r}")
        return x

    def bindings(self, params: list, where: str) -> Iterator[dict[str, str]]:
        from .reader import _typed_list

        typed = [(n, t if isinstance(t, str) else t[1]) for n, t in _typed_list(params, where)]
        for combo in product(*[self.types.of(t) for _, t in typed]):
            yield dict(zip([n for n, _ in typed], combo))

    def effects(
        self, e: Any, b: dict[str, str], add: list[Atom], dele: list[Atom], where: str
    ) -> None:
        if not isinstance(e, list) or not e:
            return
        if e[0] == "and":
            for x in e[1:]:
                self.effects(x, b, add, dele, where)
        elif e[0] == "forall":
            for nb in self.bindings(e[1], where):
                self.effects(e[2], {**b, **nb}, add, dele, where)
        elif e[0] == "not":
            dele.append(tuple([e[1][0]] + [self.arg(x, b, where) for x in e[1][1:]]))
        else:
            if e[0] not in self.dom.predicates:
                raise PddlError(f"{where}: unknown predicate {e[0]!r} in an effect")
            add.append(tuple([e[0]] + [self.arg(x, b, where) for x in e[1:]]))

    # ---------------------------------------------------------------- binding with pruning
    def ground_actions(self) -> list[GroundAction]:
        out: list[GroundAction] = []
        for s in self.dom.schemas:
            where = f"{self.dom.source}:{s.line}: action {s.name!r}"
            names = [n for n, _ in s.params]
            domains = [self.types.of(t) for _, t in s.params]
            checks = self._prune_checks(s.precondition, names)
            b: dict[str, str] = {}

            def bind(i: int) -> Iterator[dict[str, str]]:
                if i == len(names):
                    yield b
                    return
                for o in domains[i]:
                    b[names[i]] = o
                    if all(self._check(lit, b) for lit in checks[i]):
                        yield from bind(i + 1)
                del b[names[i]]

            for binding in bind(0):
                cond = self.ground(s.precondition, binding, where)
                if cond is False:
                    continue
                add: list[Atom] = []
                dele: list[Atom] = []
                self.effects(s.effect, binding, add, dele, where)
                out.append(
                    GroundAction(
                        s.name, tuple(binding[n] for n in names), cond, tuple(add), tuple(dele)
                    )
                )
                if len(out) > MAX_GROUND_ACTIONS:
                    raise PddlError(f"{self.where}: more than {MAX_GROUND_ACTIONS} ground actions")
        return out

    def _prune_checks(self, pre: Any, names: list[str]) -> list[list[tuple[Any, bool]]]:
        """For each parameter position, the static top-level literals whose last variable it
        binds."""
        conj: list[Any] = []

        def flat(e: Any) -> None:
            if isinstance(e, list) and e and e[0] == "and":
                for x in e[1:]:
                    flat(x)
            else:
                conj.append(e)

        flat(pre)
        checks: list[list[tuple[Any, bool]]] = [[] for _ in names]
        for lit in conj:
            positive = True
            if isinstance(lit, list) and lit and lit[0] == "not" and len(lit) == 2:
                lit, positive = lit[1], False
            if not isinstance(lit, list) or not lit or not isinstance(lit[0], str):
                continue
            if lit[0] in self.fluent_preds or any(isinstance(x, list) for x in lit[1:]):
                continue
            if lit[0] != "=" and lit[0] not in self.dom.predicates:
                continue
            vs = [x for x in lit[1:] if x.startswith("?")]
            if not vs or not all(v in names for v in vs):
                continue  # a ground literal is folded when the precondition is grounded
            last = max((names.index(v) for v in vs), default=0)
            checks[last].append((lit, positive))
        return checks

    def _check(self, item: tuple[Any, bool], b: dict[str, str]) -> bool:
        lit, positive = item
        atom = tuple([lit[0]] + [b.get(x, x) if x.startswith("?") else x for x in lit[1:]])
        return self.static_value(atom) == positive


_BAD = re.compile(r"[^A-Za-z0-9_]+")


def _names(keys: list[tuple[str, ...]]) -> list[str]:
    """World names for PDDL atoms / ground actions: letters, digits, '_'; unique; never starting
    with a digit."""
    out: list[str] = []
    seen: set[str] = set()
    for k in keys:
        base = _BAD.sub("_", "_".join(k)).strip("_") or "x"
        if base[0].isdigit():
            base = "p_" + base
        name, i = base, 2
        while name in seen:
            name, i = f"{base}_{i}", i + 1
        seen.add(name)
        out.append(name)
    return out


def _pddl_text(k: tuple[str, ...]) -> str:
    return "(" + " ".join(k) + ")"


def ground_problem(
    dom: Domain,
    prob: Problem,
    *,
    noise: dict[str, Any] | None = None,
    episode_factor: float = EPISODE_FACTOR,
    action_predicates: str = "auto",
    name: str | None = None,
    max_expansions: int | None = None,
) -> dict[str, Any]:
    """The world file (as a mapping) of ``prob`` under ``dom``; ``max_expansions=0`` skips the
    shortest plan (the episode length is then a placeholder: the caller filters by size before
    paying for a search).

    Raises:
        PddlError: a construct no world can hold, or a goal no plan reaches; naming the file.
    """
    if (
        isinstance(episode_factor, bool)
        or not isinstance(episode_factor, (int, float))
        or not 1.0 <= episode_factor <= 100.0
    ):
        raise PddlError(f"episode_factor: expected a number in [1, 100], got {episode_factor!r}")
    g = _Grounder(dom, prob, action_predicates)
    goal = g.ground(prob.goal, {}, f"{prob.source}: :goal")
    if goal is False:
        raise PddlError(
            f"{prob.source}: no plan reaches the goal: it contradicts atoms no action changes"
        )
    lits = (
        [goal] if goal is not True and goal[0] == "lit" else (goal[1] if goal is not True else [])
    )
    if goal is not True and (goal[0] == "or" or any(x[0] != "lit" for x in lits)):
        raise PddlError(
            f"{prob.source}: a disjunctive goal (or, exists, imply) cannot be a world's goal"
        )
    acts, changeable = reachable_and_folded(g.ground_actions(), g.init)
    goal_lits: list[tuple[Atom, int]] = []
    for _, atom, v in lits:
        if atom not in changeable:
            if int(atom in g.init) != v:
                raise PddlError(
                    f"{prob.source}: no plan reaches the goal: {_pddl_text(atom)} can never be "
                    f"{'true' if v else 'false'}"
                )
            continue
        goal_lits.append((atom, v))
    if not goal_lits:
        raise PddlError(
            f"{prob.source}: the goal already holds in the initial state (nothing to learn)"
        )
    if not acts:
        raise PddlError(f"{prob.source}: no ground action can ever change anything")
    order = {p: i for i, p in enumerate(dom.predicates)}
    atoms = sorted(changeable, key=lambda x: (order.get(x[0], len(order)), x))
    fnames = _names(atoms)
    fname = dict(zip(atoms, fnames))
    anames = _names([(a.schema,) + a.args for a in acts])

    def cond_node(c: Cond) -> Any:
        if c[0] == "lit":
            return f"{fname[c[1]]} == {c[2]}"
        return {"all" if c[0] == "and" else "any": [cond_node(x) for x in c[1]]}

    actions = []
    for a, an in zip(acts, anames):
        effects: dict[str, int] = {fname[x]: 1 for x in a.add}
        effects.update({fname[x]: 0 for x in a.delete})
        entry: dict[str, Any] = {"name": an, "effects": effects}
        if a.cond is not True:
            entry["condition"] = cond_node(a.cond)
        actions.append(entry)
    world_name = name or _names([(dom.name, prob.name)])[0]
    data: dict[str, Any] = {
        "version": 1,
        "name": world_name,
        "description": f"PDDL domain {dom.name!r}, problem {prob.name!r}, grounded by mep worlds "
        "import",
        "features": fnames,
        "initial_state": {fname[x]: 1 for x in atoms if x in g.init},
        "actions": actions,
        "noise": dict(noise) if noise else {"model": "none"},
        "episode_length": 1,
        "goal": {fname[x]: v for x, v in goal_lits},
        "pddl": {
            "domain": dom.name,
            "problem": prob.name,
            "features": {fname[x]: _pddl_text(x) for x in atoms},
            "actions": {an: _pddl_text((a.schema,) + a.args) for a, an in zip(acts, anames)},
        },
    }
    if max_expansions != 0:
        plan_len = _plan_length(data, prob.source, max_expansions)
        data["episode_length"] = max(10, math.ceil(episode_factor * plan_len))
    return data


def _plan_length(data: dict[str, Any], source: str, max_expansions: int | None) -> int:
    from ..errors import PlanningError
    from ..oracle import shortest_plan
    from ..world_file import world_from_dict

    world = world_from_dict({**data, "noise": {"model": "none"}}, source)
    try:
        return len(
            shortest_plan(world)
            if max_expansions is None
            else shortest_plan(world, max_expansions=max_expansions)
        )
    except PlanningError as err:
        raise PddlError(f"{source}: no plan reaches the goal ({err})") from None
