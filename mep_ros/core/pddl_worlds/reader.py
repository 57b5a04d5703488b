"""Reading PDDL domain and problem files (the STRIPS subset a world can hold) into plain structures.

A small reader of our own, because the packages measured refuse files of the benchmark suite:
``pddl`` 0.5.1 refuses most PDDLGym files, unified-planning 1.3 refuses ``:goal`` before
``:init`` (elevator, travel) and a problem named by a number (spannerlearning) (docs/pddl.md).
It reads ``:strips``, ``:typing``, ``:negative-preconditions``, ``:equality``, constants, and
disjunctive, implied and quantified preconditions (``or``, ``imply``, ``exists``, ``forall``);
``forall`` in effects is grounded too. It refuses, with one line naming the file, the line and
the construct: conditional effects (``when``), numeric fluents (``:functions``, ``increase`` ...),
derived predicates (``:derived``), probabilistic effects, durative actions, disjunctive goals.
Sections may come in any order, ``:requirements`` may be missing, names may start with a digit
(PDDLGym's files do all three). Names are case-insensitive (lower-cased here).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import WorldFileError, clip

#: Largest PDDL file read, in bytes.
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Deepest nesting of parentheses read.
MAX_DEPTH = 200


class PddlError(WorldFileError):
    """A PDDL file is malformed or uses a construct a world cannot hold."""


class SList(list):
    """A parenthesised list of the file, with the line it opens on."""

    line: int = 0


@dataclass(frozen=True)
class Schema:
    """One action schema: name, typed parameters, precondition and effect expressions."""

    name: str
    params: tuple[tuple[str, str], ...]
    precondition: object
    effect: object
    line: int


@dataclass
class Domain:
    """A PDDL domain: types (child -> parent), constants, predicates (name -> parameter types),
    action schemas."""

    name: str
    source: str
    types: dict[str, str] = field(default_factory=dict)
    constants: dict[str, str] = field(default_factory=dict)
    predicates: dict[str, tuple[str, ...]] = field(default_factory=dict)
    schemas: list[Schema] = field(default_factory=list)
    #: PDDLGym's ``; (:actions a b ...)`` comment: predicates that mean "the agent chose this
    #: action"
    action_predicates: tuple[str, ...] = ()


@dataclass
class Problem:
    """A PDDL problem: objects (name -> type), initial atoms, goal expression."""

    name: str
    source: str
    domain: str
    objects: dict[str, str] = field(default_factory=dict)
    init: set[tuple[str, ...]] = field(default_factory=set)
    goal: object = None


_TOKEN = re.compile(r"\(|\)|[^\s()]+")
_ACTIONS_COMMENT = re.compile(r";\s*\(:actions\s+([^)]*)\)", re.IGNORECASE)
_REFUSED_KEYS = {
    ":functions": "numeric fluents (:functions)",
    ":derived": "derived predicates (:derived)",
    ":durative-action": "durative actions (:durative-action)",
    ":process": "processes (:process)",
    ":event": "events (:event)",
    ":constraints": "constraints (:constraints)",
    ":metric": None,  # a metric is harmless: every world action costs one step
}
_NUMERIC = {"increase", "decrease", "assign", "scale-up", "scale-down"}


def _read(path: str | Path) -> tuple[str, str]:
    p = Path(path)
    try:
        if not p.is_file():
            raise PddlError(f"{p}: not a regular file" if p.exists() else f"{p}: no such file")
        if p.stat().st_size > MAX_FILE_BYTES:
            raise PddlError(f"{p}: larger than {MAX_FILE_BYTES} bytes")
        return p.read_text(encoding="utf-8", errors="strict"), str(p)
    except UnicodeDecodeError as err:
        raise PddlError(f"{p}: not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise PddlError(f"{p}: cannot read: {err.strerror}") from None


def parse_sexpr(text: str, source: str) -> SList:
    """The one top-level ``( ... )`` of a PDDL file as nested lists (comments dropped)."""
    stack: list[SList] = []
    top: list[SList] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        for tok in _TOKEN.findall(line.split(";", 1)[0]):
            if tok == "(":
                if len(stack) >= MAX_DEPTH:
                    raise PddlError(
                        f"{source}:{lineno}: nested deeper than {MAX_DEPTH} parentheses"
                    )
                lst = SList()
                lst.line = lineno
                (stack[-1] if stack else top).append(lst)
                stack.append(lst)
            elif tok == ")":
                if not stack:
                    raise PddlError(f"{source}:{lineno}: a ')' closes nothing")
                stack.pop()
            elif not stack:
                raise PddlError(f"{source}:{lineno}: text {clip(tok)} outside the (define ...)")
            else:
                stack[-1].append(tok.lower())
    if stack:
        raise PddlError(f"{source}:{stack[-1].line}: this '(' is never closed")
    if len(top) != 1:
        raise PddlError(f"{source}: expected one (define ...), found {len(top)} top-level lists")
    return top[0]


def _line(x: object) -> int:
    return getattr(x, "line", 0)


def _typed_list(items: list, where: str) -> list[tuple[str, str]]:
    """``a b - t c`` -> [(a, t), (b, t), (c, object)]; ``(either t1 t2)`` types read as their
    first."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    # '?x -ball' (no space after the dash) is read as '?x - ball', as planners do
    items = [
        y
        for x in items
        for y in (["-", x[1:]] if isinstance(x, str) and len(x) > 1 and x[0] == "-" else [x])
    ]
    i = 0
    while i < len(items):
        tok = items[i]
        if tok == "-":
            if i + 1 >= len(items):
                raise PddlError(f"{where}: a '-' without a type")
            t = items[i + 1]
            if isinstance(t, list):
                if not t or t[0] != "either" or len(t) < 2:
                    raise PddlError(f"{where}: unreadable type {clip(str(t))}")
                t = ("either",) + tuple(t[1:])
            out.extend((n, t) for n in pending)
            pending = []
            i += 2
            continue
        if isinstance(tok, list):
            raise PddlError(f"{where}: expected a name, got a list")
        pending.append(tok)
        i += 1
    out.extend((n, "object") for n in pending)
    return out


def _define(tree: SList, kind: str, source: str) -> tuple[str, list]:
    if (
        len(tree) < 2
        or tree[0] != "define"
        or not isinstance(tree[1], list)
        or len(tree[1]) != 2
        or tree[1][0] != kind
    ):
        raise PddlError(f"{source}:{_line(tree)}: expected (define ({kind} NAME) ...)")
    return str(tree[1][1]), tree[2:]


def read_domain(path: str | Path) -> Domain:
    """Parse a domain file (see the module docstring for what is read and refused)."""
    text, source = _read(path)
    name, sections = _define(parse_sexpr(text, source), "domain", source)
    dom = Domain(name, source)
    m = _ACTIONS_COMMENT.search(text)
    if m:
        dom.action_predicates = tuple(m.group(1).lower().split())
    for sec in sections:
        if not isinstance(sec, list) or not sec or not isinstance(sec[0], str):
            raise PddlError(f"{source}:{_line(sec)}: expected a (:section ...)")
        key, where = sec[0], f"{source}:{_line(sec)}"
        if key in _REFUSED_KEYS:
            what = _REFUSED_KEYS[key]
            if what:
                raise PddlError(
                    f"{where}: {what} cannot be a world (binary features, deterministic effects "
                    "only)"
                )
        elif key == ":requirements":
            continue
        elif key == ":types":
            for child, parent in _typed_list(sec[1:], where):
                dom.types[child] = parent if isinstance(parent, str) else parent[1]
        elif key == ":constants":
            dom.constants.update(_typed_list(sec[1:], where))
        elif key == ":predicates":
            _predicates(sec, dom, source, where)
        elif key == ":action":
            dom.schemas.append(_schema(sec, where))
        else:
            raise PddlError(f"{where}: unknown domain section {clip(key)}")
    if not dom.schemas:
        raise PddlError(f"{source}: the domain has no (:action ...)")
    for s in dom.schemas:
        _check_effect(s.effect, f"{source}:{s.line}: action {s.name!r}")
    return dom


def _predicates(sec: list, dom: Domain, source: str, where: str) -> None:
    """The ``(:predicates ...)`` section into ``dom.predicates`` (name -> argument types)."""
    for p in sec[1:]:
        if not isinstance(p, list) or not p or isinstance(p[0], list):
            raise PddlError(
                f"{source}:{_line(p) or _line(sec)}: expected (predicate ?x - type ...)"
            )
        dom.predicates[p[0]] = tuple(
            t if isinstance(t, str) else t[1] for _, t in _typed_list(p[1:], where)
        )


def _schema(sec: list, where: str) -> Schema:
    if len(sec) < 2 or not isinstance(sec[1], str):
        raise PddlError(f"{where}: (:action NAME ...) without a name")
    name, parts = sec[1], sec[2:]
    fields: dict[str, object] = {}
    for i in range(0, len(parts) - 1, 2):
        fields[parts[i]] = parts[i + 1]
    if len(parts) % 2:
        raise PddlError(f"{where}: action {name!r}: {clip(str(parts[-1]))} has no value")
    unknown = set(fields) - {":parameters", ":precondition", ":effect"}
    if unknown:
        raise PddlError(f"{where}: action {name!r}: unknown field {sorted(unknown)[0]}")
    params = fields.get(":parameters", [])
    if not isinstance(params, list):
        raise PddlError(f"{where}: action {name!r}: :parameters must be a list")
    typed = tuple((n, t if isinstance(t, str) else t[1]) for n, t in _typed_list(params, where))
    return Schema(
        name, typed, fields.get(":precondition", []), fields.get(":effect", []), _line(sec)
    )


def _check_effect(eff: object, where: str) -> None:
    if not isinstance(eff, list) or not eff:
        return
    head = eff[0]
    if head == "when":
        raise PddlError(f"{where}: conditional effects (when) cannot be a world")
    if head in ("probabilistic", "oneof"):
        raise PddlError(f"{where}: probabilistic effects ({head}) cannot be a world")
    if head in _NUMERIC:
        raise PddlError(f"{where}: numeric effects ({head}) cannot be a world")
    if head == "and":
        for e in eff[1:]:
            _check_effect(e, where)
    elif head == "forall":
        if len(eff) != 3:
            raise PddlError(f"{where}: (forall (vars) effect) expected")
        _check_effect(eff[2], where)
    elif head == "not":
        if len(eff) != 2 or not isinstance(eff[1], list):
            raise PddlError(f"{where}: (not (atom)) expected in an effect")


def read_problem(path: str | Path) -> Problem:
    """Parse a problem file (sections in any order; ``:requirements`` may be missing)."""
    text, source = _read(path)
    name, sections = _define(parse_sexpr(text, source), "problem", source)
    prob = Problem(name, source, "")
    for sec in sections:
        if not isinstance(sec, list) or not sec or not isinstance(sec[0], str):
            raise PddlError(f"{source}:{_line(sec)}: expected a (:section ...)")
        key, where = sec[0], f"{source}:{_line(sec)}"
        if key == ":domain":
            prob.domain = str(sec[1]) if len(sec) > 1 else ""
        elif key == ":objects":
            prob.objects.update(_typed_list(sec[1:], where))
        elif key == ":init":
            for atom in sec[1:]:
                if not isinstance(atom, list) or not atom or any(isinstance(x, list) for x in atom):
                    raise PddlError(
                        f"{source}:{_line(atom) or _line(sec)}: :init holds ground atoms only "
                        f"(numeric fluents and 'not' cannot be a world's initial state)"
                    )
                if atom[0] in ("=",) or atom[0] in _NUMERIC:
                    raise PddlError(f"{where}: numeric fluents in :init cannot be a world")
                prob.init.add(tuple(atom))
        elif key == ":goal":
            if len(sec) != 2:
                raise PddlError(f"{where}: (:goal EXPR) takes one expression")
            prob.goal = sec[1]
        elif key in (":requirements", ":metric"):
            continue
        else:
            raise PddlError(f"{where}: unknown problem section {clip(key)}")
    if prob.goal is None:
        raise PddlError(f"{source}: the problem has no (:goal ...)")
    return prob
