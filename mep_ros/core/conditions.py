"""Conditions over binary features: a tiny grammar of our own and a fast compiled form.

A condition is a tree of :class:`Unit` (``wood == 1``), :class:`AllOf` and
:class:`AnyOf` nodes. It is written in world files either as an expression
string::

    "stone == 1 and (stick == 1 or wood >= 1)"

or as nested YAML mappings ``{all: [...]}`` / ``{any: [...]}`` whose items are
strings or mappings again. Parsing uses a hand-written tokenizer and recursive
descent parser; nothing is ever evaluated as Python.

For speed, every condition is compiled to disjunctive normal form over
bitmasks: a list of ``(mask, want)`` pairs, and the condition holds in the
integer-bitset state ``s`` iff ``(s & mask) == want`` for some pair.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Mapping, Sequence, Union

from .errors import ConditionSyntaxError, WorldFileError, clip

#: deepest nesting of parentheses or all/any mappings a condition may have (deeper: a one-line
#: error, never a RecursionError)
MAX_DEPTH = 64
#: longest quote of a condition's text in an error
QUOTE = 120

#: Comparison operators understood in unit conditions.
OPERATORS = ("==", "!=", "<=", ">=", "<", ">")

#: The most DNF terms a compiled condition may have before it is refused.
MAX_DNF_TERMS = 4096


@dataclass(frozen=True)
class Unit:
    """A unit condition ``feature op value`` on one feature."""

    feature: str
    op: str
    value: int

    def holds_for(self, bit: int) -> bool:
        """Whether the condition holds when the feature has value ``bit``."""
        v = self.value
        return {
            "==": bit == v,
            "!=": bit != v,
            "<": bit < v,
            "<=": bit <= v,
            ">": bit > v,
            ">=": bit >= v,
        }[self.op]

    def __str__(self) -> str:
        return f"{self.feature} {self.op} {self.value}"


@dataclass(frozen=True)
class AllOf:
    """Conjunction: every child must hold (an empty AllOf always holds)."""

    children: tuple["Condition", ...]

    def __str__(self) -> str:
        if not self.children:
            return "true"
        return " and ".join(_paren(c, AnyOf) for c in self.children)


@dataclass(frozen=True)
class AnyOf:
    """Disjunction: at least one child must hold (an empty AnyOf never holds)."""

    children: tuple["Condition", ...]

    def __str__(self) -> str:
        if not self.children:
            return "false"
        return " or ".join(_paren(c, AllOf) for c in self.children)


Condition = Union[Unit, AllOf, AnyOf]

#: The condition that always holds.
TRUE: Condition = AllOf(())


def _paren(c: Condition, kind: type) -> str:
    s = str(c)
    return f"({s})" if isinstance(c, kind) and len(c.children) > 1 else s


# ----------------------------------------------------------------------------------------
# Parsing
_TOKEN = re.compile(r"\s*(?:(==|!=|<=|>=|<|>|\(|\))|(-?\d+)|([A-Za-z_][A-Za-z0-9_]*))")


def _tokenize(text: str, where: str) -> list[str]:
    tokens: list[str] = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise ConditionSyntaxError(
                f"{where}: unexpected character {text[pos:].strip()[:1]!r} at position {pos} "
                f"in {clip(text, QUOTE)}"
            )
        tokens.append(m.group(1) or m.group(2) or m.group(3))
        pos = m.end()
    return tokens


class _Parser:
    """Recursive descent over: or_expr := and_expr ('or' and_expr)*;
    and_expr := atom ('and' atom)*; atom := '(' or_expr ')' | NAME OP INT | 'true' | 'false'."""

    def __init__(self, tokens: list[str], text: str, where: str) -> None:
        self.t, self.i, self.text, self.where, self.depth = tokens, 0, text, where, 0

    def fail(self, msg: str) -> ConditionSyntaxError:
        return ConditionSyntaxError(f"{self.where}: {msg} in {clip(self.text, QUOTE)}")

    def peek(self) -> str | None:
        return self.t[self.i] if self.i < len(self.t) else None

    def take(self) -> str:
        tok = self.peek()
        if tok is None:
            raise self.fail("unexpected end of expression")
        self.i += 1
        return tok

    def parse(self) -> Condition:
        c = self.or_expr()
        if self.peek() is not None:
            raise self.fail(f"unexpected {self.peek()!r}")
        return c

    def or_expr(self) -> Condition:
        parts = [self.and_expr()]
        while self.peek() == "or":
            self.take()
            parts.append(self.and_expr())
        return parts[0] if len(parts) == 1 else AnyOf(tuple(parts))

    def and_expr(self) -> Condition:
        parts = [self.atom()]
        while self.peek() == "and":
            self.take()
            parts.append(self.atom())
        return parts[0] if len(parts) == 1 else AllOf(tuple(parts))

    def atom(self) -> Condition:
        tok = self.take()
        if tok == "(":
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise self.fail(f"parentheses nested more than {MAX_DEPTH} deep")
            c = self.or_expr()
            self.depth -= 1
            if self.peek() != ")":
                raise self.fail("missing ')'")
            self.take()
            return c
        if tok == "true":
            return TRUE
        if tok == "false":
            return AnyOf(())
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", tok) or tok in ("and", "or"):
            raise self.fail(f"expected a feature name, got {clip(tok)}")
        op = self.take()
        if op not in OPERATORS:
            raise self.fail(
                f"expected one of {', '.join(OPERATORS)} after {clip(tok)}, got {clip(op)}"
            )
        val = self.take()
        if not re.fullmatch(r"-?\d+", val):
            raise self.fail(f"expected an integer after '{tok} {op}', got {clip(val)}")
        return Unit(tok, op, int(val))


def parse_expression(text: str, where: str = "condition") -> Condition:
    """Parse a condition expression string such as ``"a == 1 and (b == 1 or c == 0)"``."""
    if not isinstance(text, str):
        raise ConditionSyntaxError(f"{where}: expected a string, got {type(text).__name__}")
    if not text.strip():
        return TRUE
    return _Parser(_tokenize(text, where), text, where).parse()


def parse_condition(node: object, where: str = "condition", depth: int = 0) -> Condition:
    """Parse a condition from its YAML form: None, a string, a list (all-of) or {all|any: [...]}.

    Raises:
        ConditionSyntaxError: naming ``where`` and what is wrong (nested more than :data:`MAX_DEPTH`
        deep, too).
    """
    if depth > MAX_DEPTH:
        raise ConditionSyntaxError(
            f"{clip(where, QUOTE)}: lists or all/any mappings nested more than {MAX_DEPTH} deep"
        )
    if node is None:
        return TRUE
    if isinstance(node, str):
        return parse_expression(node, where)
    if isinstance(node, bool) or not isinstance(node, (list, tuple, Mapping)):
        raise ConditionSyntaxError(
            f"{where}: a condition must be a string, a list or a mapping with 'all' or 'any', "
            f"got {type(node).__name__} {clip(node)}"
        )
    if isinstance(node, (list, tuple)):
        return AllOf(
            tuple(parse_condition(c, f"{where}[{i}]", depth + 1) for i, c in enumerate(node))
        )
    keys = set(node)
    if len(keys) != 1 or not keys <= {"all", "any"}:
        raise ConditionSyntaxError(
            f"{where}: a condition mapping needs exactly one key, 'all' or 'any'; "
            f"got {clip(', '.join(sorted(map(str, keys))), QUOTE)}"
        )
    key = next(iter(keys))
    items = node[key]
    if not isinstance(items, (list, tuple)):
        raise ConditionSyntaxError(f"{where}.{key}: expected a list, got {type(items).__name__}")
    children = tuple(
        parse_condition(c, f"{where}.{key}[{i}]", depth + 1) for i, c in enumerate(items)
    )
    return AllOf(children) if key == "all" else AnyOf(children)


def features_of(c: Condition) -> set[str]:
    """Every feature a condition mentions."""
    if isinstance(c, Unit):
        return {c.feature}
    out: set[str] = set()
    for ch in c.children:
        out |= features_of(ch)
    return out


def required_features(c: Condition) -> set[str]:
    """Features constrained in every way of satisfying ``c`` (used by Table 1's edge count).

    A unit requires its feature; a conjunction requires the union of its children's; a
    disjunction only what all its alternatives require (one alternative: all of it).
    """
    if isinstance(c, Unit):
        return {c.feature}
    if isinstance(c, AllOf):
        out: set[str] = set()
        for ch in c.children:
            out |= required_features(ch)
        return out
    if not c.children:
        return set()
    sets = [required_features(ch) for ch in c.children]
    return set.intersection(*sets)


# ----------------------------------------------------------------------------------------
# Compilation to bitmask DNF
Dnf = tuple[tuple[int, int], ...]


def compile_dnf(c: Condition, index: Mapping[str, int], where: str = "condition") -> Dnf:
    """Compile a condition over binary features to DNF bitmask pairs ``(mask, want)``.

    Raises:
        WorldFileError: an unknown feature, or a unit that no binary value can meet in a
            way that matters (reported only when it mentions an unknown feature), or a
            DNF larger than :data:`MAX_DNF_TERMS`.
    """
    if isinstance(c, Unit):
        if c.feature not in index:
            raise WorldFileError(f"{where}: unknown feature {c.feature!r} in '{c}'")
        bit = 1 << index[c.feature]
        ok0, ok1 = c.holds_for(0), c.holds_for(1)
        if ok0 and ok1:
            return ((0, 0),)
        if ok1:
            return ((bit, bit),)
        if ok0:
            return ((bit, 0),)
        return ()
    if isinstance(c, AnyOf):
        terms: list[tuple[int, int]] = []
        for ch in c.children:
            terms.extend(compile_dnf(ch, index, where))
        return _simplify(terms, where)
    terms = [(0, 0)]
    for ch in c.children:
        sub = compile_dnf(ch, index, where)
        new = []
        for m1, w1 in terms:
            for m2, w2 in sub:
                common = m1 & m2
                if (w1 & common) != (w2 & common):
                    continue  # contradictory
                new.append((m1 | m2, w1 | w2))
        terms = _simplify(new, where)
    return tuple(terms)


def _simplify(terms: Sequence[tuple[int, int]], where: str) -> Dnf:
    uniq = list(dict.fromkeys(terms))
    if len(uniq) > MAX_DNF_TERMS:
        raise WorldFileError(
            f"{where}: condition too complex (more than {MAX_DNF_TERMS} DNF terms)"
        )
    # drop terms subsumed by a more general one: (m1,w1) subsumes (m2,w2) if m1 ⊆ m2 and w2&m1 == w1
    if len(uniq) <= 64:
        keep = []
        for i, (m2, w2) in enumerate(uniq):
            if not any(
                j != i and (m1 & m2) == m1 and (w2 & m1) == w1 and (m1, w1) != (m2, w2)
                for j, (m1, w1) in enumerate(uniq)
            ):
                keep.append((m2, w2))
        uniq = keep
    return tuple(uniq)


def dnf_holds(dnf: Dnf, state: int) -> bool:
    """Whether the compiled condition holds in the bitset ``state``."""
    for mask, want in dnf:
        if state & mask == want:
            return True
    return False
