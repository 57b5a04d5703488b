"""QoS profiles of the mep topics, each with its reason below (docs/ros.md says which topic has
which)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Current values (``world/state``, ``skill_server/library``, ``world/description``):
#: late joiners get the last one. Latch state, never commands.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: Streams that must not be dropped (``world/transitions``): reliable with a very deep queue, and
#: transient local, so a late joiner (a recorder restarted after a crash) receives the last 10,000
#: transitions it missed (the writer keeps that history for reliability anyway). A learner
#: subscribes with :data:`HINTS` instead (what it learns comes from the world's history). Not
#: KEEP_ALL: with KEEP_ALL a subscriber that is killed (kill -9) leaves its unacknowledged samples
#: in the writer's history until its lease expires; the history fills, ``publish`` blocks and then
#: fails ("cannot publish data") and took world_sim down in a fault-injection run. The publishing
#: rate is bounded by the act service round trip (~2k/s), so 10,000 samples absorb a 5 s stall of a
#: live subscriber (measured: KEEP_LAST(10) lost 6 % at 5k msg/s).
LOSSLESS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: A live subscriber of ``world/transitions`` that wants every message from now on (no history on
#: join).
LOSSLESS_LIVE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: A learner's subscriptions to ``world/transitions`` (its own world's and its peers'): hints only,
#: since what it learns is fetched from the world's ``world/history`` (a hint DDS drops is made up
#: for from there). Shallow on purpose: a DDS reader keeps the buffers it grew for the samples
#: waiting in it, so its depth times the biggest sample is what a flood can leave in the node
#: (10,000 deep: +315 to +400 MB after 600-1,000 unpaced 1 MiB messages; 100 deep: +102 MB;
#: scripts/bench_flood.py, docs/reliability.md).
HINTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=250,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Event and feedback streams: reliable with a deep queue.
EVENTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Publisher QoS of the service-introspection event topics (``<service>/_service_event``).
SERVICE_EVENTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
