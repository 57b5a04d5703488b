"""Learning from a bag: its world (the recorded description), the transitions a learner takes of
it by the live intake's rules, and the library ``mep bag learn`` rebuilds from them.

Reads with rosbags; imports no rclpy.
"""

from __future__ import annotations

import time
from typing import Any

from mep_msgs_py import names
from mep_msgs_py.errors import MessageError
from mep_ros.core.errors import BagError

from .types import WORLD_RECORD, suffix_of


def world_of(b: Any) -> tuple[Any, Any]:
    """``(WorldInterface, message)`` of the recorded ``world/description`` (the last one;
    validated)."""
    from mep_ros.ros.world.messages import interface_of

    last = None
    for _t, msg in b.mep(names.WORLD_DESCRIPTION):
        last = msg
    if last is None:
        raise BagError(
            f"{b.path}: no world/description message recorded; cannot tell which world it is"
        )
    try:
        return interface_of(last), last
    except MessageError as e:
        raise BagError(f"{b.path}: the recorded world/description is not valid: {e}") from e


def has_record(b: Any) -> bool:
    """Whether bag ``b`` holds a world's record (``world/record`` with at least one message)."""
    return any(suffix_of(c.topic) == WORLD_RECORD and c.msgcount for c in b.connections)


def transitions_of(b: Any, iface: Any, unconfirmed: bool = False) -> tuple[list[Any], Any]:
    """What a learner takes of the recorded transitions of world ``iface``, by the live intake's
    rules (:mod:`mep_ros.ros.world.admission`): the world's record (``world/record``, its history as
    the recorder copied it), each (session, seq) once, in seq order; the topic copies
    (``world/transitions``) only judged against it. Returns the steps and the
    :class:`~mep_ros.ros.world.admission.OfflineIntake` (its counts).

    A bag without a world record (recorded before the recorder copied it, with
    ``world_record:=false``, or of a world whose history never answered) is refused unless
    ``unconfirmed``: then its topic copies stand for the record, the copies of a (session, seq) that
    disagree refused."""
    from mep_ros.ros.world.admission import OfflineIntake

    intake = OfflineIntake(iface)
    if has_record(b):
        for _t, (msg, data) in b.mep(WORLD_RECORD, raw=True):
            intake.record(msg, len(data))
        for _t, (msg, data) in b.mep(names.WORLD_TRANSITIONS, raw=True):
            intake.copy(msg, len(data))
    elif unconfirmed:
        for _t, (msg, data) in b.mep(names.WORLD_TRANSITIONS, raw=True):
            intake.record(msg, len(data))
    else:
        raise BagError(
            f"{b.path}: no {WORLD_RECORD} in the bag (the world's own record, which the recorder "
            f"copies "
            f"from its world/history): its {names.WORLD_TRANSITIONS} copies are hints nobody "
            f"confirmed; "
            "pass --unconfirmed to learn them anyway (copies of one seq that disagree are refused)"
        )
    return intake.steps(), intake


def learn_from_bag(
    path: str,
    out: str,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    unconfirmed: bool = False,
) -> dict[str, Any]:
    """Rebuild a library from a bag's transitions (learning from someone else's log); save it to
    ``out``."""
    from mep_ros.core.learner import MepAgent, MepConfig, save_library

    from .reader import Bag

    with Bag(path) as b:
        iface, _desc = world_of(b)
        steps, intake = transitions_of(b, iface, unconfirmed)
        skips = b.skips()
        confirmed = has_record(b)
    agent = MepAgent(iface, MepConfig.from_dict(config or {}), seed=seed)
    t0 = time.perf_counter()
    for st in steps:
        agent.observe(st.before, st.action, st.after)
    save_library(agent, out)
    snap = agent.snapshot()
    return {
        "world": iface.name,
        "transitions": len(steps),
        "refused": sum(intake.refused.values()),
        "refused_by_reason": dict(intake.refused),
        "confirmed_copies": intake.confirmed,
        "from_record": confirmed,
        "undecodable": skips,
        "skills": len(agent.skill_names()),
        "arms": snap.get("totals", {}).get("arms"),
        "seconds": round(time.perf_counter() - t0, 3),
        "out": out,
    }
