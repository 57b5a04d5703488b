"""What a world server publishes and keeps (world_sim, robot_bridge): description, state and
transitions with their QoS, and the bounded history of its transitions behind ``world/history``."""

from __future__ import annotations

import collections
import itertools
from typing import Any

from mep_msgs.msg import Reply, State, Transition, WorldDescription
from mep_msgs.srv import History
from mep_msgs_py import names
from mep_msgs_py.qos import LATCHED, LOSSLESS
from mep_msgs_py.values import reply
from mep_ros.client import SERVICE_QOS
from mep_ros.core.params import integer
from mep_ros.ros.process.params import Param

HISTORY_DEPTH = Param(
    "history_depth",
    integer(
        10000,
        "transitions the world keeps for world/history (a learner "
        "fetches what the topic lost from there; ~1 KB each at 22 "
        "features)",
        min=1,
        max=1_000_000,
    ),
)


class WorldTopics:
    """``world/description`` and ``world/state`` latched, ``world/transitions`` lossless (see
    mep_msgs_py.qos), and ``world/history``: the last ``history_depth`` transitions, served by
    seq."""

    def __init__(
        self,
        node: Any,
        log: Any,
        session: str,
        history_depth: int = HISTORY_DEPTH.default,
        callback_group: Any = None,
    ) -> None:
        self.description = node.create_publisher(WorldDescription, names.WORLD_DESCRIPTION, LATCHED)
        self.state = node.create_publisher(State, names.WORLD_STATE, LATCHED)
        self.transitions = node.create_publisher(Transition, names.WORLD_TRANSITIONS, LOSSLESS)
        self.history: collections.deque[Any] = collections.deque(maxlen=int(history_depth))
        self.session = session
        self.history_service = node.create_service(
            History,
            names.WORLD_HISTORY,
            self.on_history,
            qos_profile=SERVICE_QOS,
            callback_group=callback_group,
        )
        self.log = log

    def step(self, transition: Any, state: Any) -> None:
        """One step: kept in the history, then its transition and the new state published. A failed
        publish is logged (rate-limited), not raised: a stuck or vanished subscriber must not take
        the world down."""
        self.history.append(transition)
        try:
            self.transitions.publish(transition)
            self.state.publish(state)
        except Exception as e:
            self.log.warn(f"publish failed (a subscriber went away?): {e}")

    def on_history(self, request: Any, response: Any) -> Any:
        """``world/history``: the kept transitions with seq >= ``from_seq``, at most ``max_count``
        (<= MAX_COUNT)."""
        h = self.history
        response.session = self.session
        response.first_seq = int(h[0].seq) if h else 0
        response.last_seq = int(h[-1].seq) if h else 0
        count = min(int(request.max_count) or History.Request.MAX_COUNT, History.Request.MAX_COUNT)
        if h:
            # seqs are consecutive
            start = max(int(request.from_seq), response.first_seq) - response.first_seq
            if start < len(h):
                response.transitions = list(itertools.islice(h, start, start + count))
        response.reply = reply(Reply.OK, "")
        return response
