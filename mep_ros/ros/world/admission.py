"""What a learner takes of a world's transitions: the one home of the rules the live intake and
offline learning share.

A transition is learned only if it is the world's own record of a step (its ``world/history``, which
the live intake fetches and the recorder copies into a bag as ``<world>/world/record``), of the
world's own session, each ``(session, seq)`` once, within the size a transition of that world can
have and valid for its signature (feature count, action names). A copy on the topic
``world/transitions`` is a hint only: one whose content differs from the record of its seq, of a
session the record does not have, or of a seq the record does not hold, is refused.
:class:`~mep_ros.ros.world.intake.TransitionIntake` applies these rules live; :class:`OfflineIntake`
applies them to a recording. Imports no rclpy.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import MAX_TEXT
from mep_ros.core.port import WorldInterface

from .messages import read_transition

#: features assumed before the world is known (the most a library may have)
MAX_FEATURES = 1 << 16


def max_transition_bytes(n_features: int) -> int:
    """The longest serialized ``Transition`` that can be valid for a world of ``n_features``
    features.

    CDR: header, stamp, seq, three strings of at most MAX_TEXT characters (4 bytes each in UTF-8),
    the uint32s and two bool arrays of ``n_features``; rounded up generously (1 KiB slack).
    """
    return 1024 + 64 + 3 * (8 + 4 * MAX_TEXT) + 2 * (8 + int(n_features))


def read_step(msg: Any, iface: WorldInterface) -> Any:
    """The validated step of a decoded ``Transition`` (any object with its fields); MessageError if
    it does not fit the world (a value of the wrong type, too long, another world's action or
    features)."""
    try:
        return read_transition(msg, iface)
    except MessageError:
        raise
    except (ValueError, TypeError, AttributeError, OverflowError) as e:
        raise MessageError(f"transition: {type(e).__name__}: {str(e)[:200]}") from None


def content(step: Any) -> tuple[int, int, int]:
    """What two copies of one ``(session, seq)`` must agree on."""
    return (int(step.action), int(step.before), int(step.after))


class OfflineIntake:
    """A recording's transitions of one world, taken by the live intake's rules.

    :meth:`record` is given the world's record (``world/record`` of a bag: the world's history as
    the recorder fetched it), :meth:`copy` the topic copies (``world/transitions``); :meth:`steps`
    is what a learner learns, in seq order per session. Refusals are counted by reason in
    :attr:`refused`.
    """

    def __init__(self, iface: WorldInterface) -> None:
        self.iface = iface
        self.max_bytes = max_transition_bytes(iface.n_features)
        self.learned: dict[tuple[str, int], Any] = {}  # (session, seq) -> step, from the record
        # seqs the record itself holds twice, differently
        self.conflicts: set[tuple[str, int]] = set()
        self.copies: list[tuple[tuple[str, int], tuple[int, int, int]]] = []
        self.refused: Counter[str] = Counter()
        self.confirmed = 0  # topic copies the record has, the same

    def _step(self, msg: Any, size: int) -> Any:
        if size > self.max_bytes:
            self.refused["oversized"] += 1
            return None
        try:
            return read_step(msg, self.iface)
        except MessageError:
            self.refused["invalid"] += 1
            return None

    def record(self, msg: Any, size: int) -> None:
        """One transition of the world's record."""
        step = self._step(msg, size)
        if step is None:
            return
        key = (step.session, int(step.seq))
        have = self.learned.get(key)
        if have is None:
            if key not in self.conflicts:
                self.learned[key] = step
            else:
                self.refused["conflicting"] += 1
        elif content(have) != content(step):  # one world's record never says two things of one seq
            del self.learned[key]
            self.conflicts.add(key)
            self.refused["conflicting"] += 2

    def copy(self, msg: Any, size: int) -> None:
        """One copy of the topic (judged against the record once all of it is read:
        :meth:`steps`)."""
        step = self._step(msg, size)
        if step is not None:
            self.copies.append(((step.session, int(step.seq)), content(step)))

    def steps(self) -> list[Any]:
        """What is learned: the record's steps, in seq order per session (sessions in order of first
        seq seen); the topic copies are judged here: the same as the record (confirmed), or
        refused."""
        sessions = set(self.sessions())
        for key, c in self.copies:
            have = self.learned.get(key)
            if have is not None and content(have) == c:
                self.confirmed += 1
            elif have is not None:
                self.refused["forged (not what the world recorded for its seq)"] += 1
            elif key[0] not in sessions:
                self.refused["another session than the world's"] += 1
            else:
                self.refused["not in the world's record"] += 1
        self.copies.clear()
        order = {s: i for i, s in enumerate(self.sessions())}
        return [self.learned[k] for k in sorted(self.learned, key=lambda k: (order[k[0]], k[1]))]

    def sessions(self) -> list[str]:
        """The world's sessions in its record, in order of appearance."""
        return list(dict.fromkeys(k[0] for k in self.learned))


def refusal_text(refused: Counter[str] | dict[str, int]) -> str:
    """``'3 oversized, 1 invalid'`` (most first)."""
    return ", ".join(f"{n} {why}" for why, n in sorted(refused.items(), key=lambda kv: -kv[1]))
