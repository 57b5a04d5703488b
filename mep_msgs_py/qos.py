"""QoS profiles of the mep topics (see ARCHITECTURE.md and docs/ros.md for the reasons)."""

from __future__ import annotations

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

#: Current values (``world/state``, ``skill_server/library``, ``world/description``):
#: late joiners get the last one. Latch state, never commands.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Streams that must not be dropped (``world/transitions``): reliable, KEEP_ALL (back-pressure
#: instead of silent loss; measured: KEEP_LAST(10) lost 6 % at 5k msg/s, KEEP_ALL nothing).
LOSSLESS = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: Event and feedback streams: reliable with a deep queue.
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

#: Publisher QoS of the service-introspection event topics (``<service>/_service_event``).
SERVICE_EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
