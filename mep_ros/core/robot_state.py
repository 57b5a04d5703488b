"""A robot's state while it runs: the latest value and arrival time of every feature, and why a
guard refuses.

Pure bookkeeping without ROS (the bridge, :mod:`mep_ros.ros.robot.link`, feeds it from the feature
topics).
"""

from __future__ import annotations

from collections.abc import Sequence

from .robot_spec import ActionSpec, FeatureSpec


class FeatureBoard:
    """The latest value of every feature and when it arrived: the robot's state, or why it is
    unknown.

    Pure bookkeeping (the ROS side feeds it): :meth:`update` stores a feature's value at a time,
    :meth:`bits` gives the bitset, :meth:`stale` the features that are stale at a time (no message
    for longer than their ``stale_after``, or none yet) and :meth:`fresh_since` whether every
    feature has a value from a time on.
    """

    def __init__(self, features: Sequence[FeatureSpec]) -> None:
        self.features = tuple(features)
        self.values = [0] * len(self.features)
        self.stamps: list[float | None] = [None] * len(self.features)
        self.updates = 0

    def update(self, i: int, value: bool, now: float) -> None:
        self.values[i] = 1 if value else 0
        self.stamps[i] = now
        self.updates += 1

    def bits(self) -> int:
        return sum(v << i for i, v in enumerate(self.values))

    def stale(self, now: float) -> list[str]:
        """Why features are unknown at ``now``: one text per stale feature (empty: all fresh)."""
        out = []
        for f, t in zip(self.features, self.stamps):
            if t is None:
                out.append(f"feature {f.name!r}: no message on {f.topic} yet")
            elif now - t > f.stale_after:
                out.append(
                    f"feature {f.name!r}: no message on {f.topic} for {now - t:.1f} s "
                    f"(stale_after {f.stale_after:g} s)"
                )
        return out

    def fresh_since(self, t: float) -> bool:
        """Whether every feature has a value that arrived at or after ``t``."""
        return all(s is not None and s >= t for s in self.stamps)


def guard_reason(action: ActionSpec, state: int, features: Sequence[str]) -> str:
    """Why ``action``'s safety guard refuses to run in ``state`` ('' when it may run)."""
    if action.guard_holds(state):
        return ""
    now = ", ".join(f"{f}={(state >> i) & 1}" for i, f in enumerate(features))
    return (
        f"guard of action {action.name!r} does not hold: allowed only when {action.allowed_text} "
        f"(now {now})"
    )


__all__ = ["FeatureBoard", "guard_reason"]
