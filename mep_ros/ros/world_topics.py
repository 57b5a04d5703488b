"""The topics a world server publishes (world_sim, robot_bridge): description, state and transitions, with their QoS."""

from __future__ import annotations

from typing import Any

from mep_msgs.msg import State, Transition, WorldDescription
from mep_msgs_py import names
from mep_msgs_py.qos import LATCHED, LOSSLESS


class WorldTopics:
    """``world/description`` and ``world/state`` latched, ``world/transitions`` lossless (see mep_msgs_py.qos)."""

    def __init__(self, node: Any, log: Any) -> None:
        self.description = node.create_publisher(WorldDescription, names.WORLD_DESCRIPTION, LATCHED)
        self.state = node.create_publisher(State, names.WORLD_STATE, LATCHED)
        self.transitions = node.create_publisher(Transition, names.WORLD_TRANSITIONS, LOSSLESS)
        self.log = log

    def step(self, transition: Any, state: Any) -> None:
        """One step: its transition, then the new state. A failed publish is logged (rate-limited), not
        raised: a stuck or vanished subscriber must not take the world down."""
        try:
            self.transitions.publish(transition)
            self.state.publish(state)
        except Exception as e:  # noqa: BLE001
            self.log.warn(f"publish failed (a subscriber went away?): {e}")
