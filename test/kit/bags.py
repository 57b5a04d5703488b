"""Bags for tests: the typed mep messages of a short session of a real world, and a finished bag of
messages written by BagWriter (offline, no node); ``recorder_cmd``: the recorder node's command
line."""

from __future__ import annotations

import random
import time
from pathlib import Path
from typing import Any

from .procs import node_cmd


def world_session(
    n: int, world: str = "mining", seed: int = 1, session: str = "s1"
) -> tuple[Any, Any, list[Any]]:
    """``(iface, WorldDescription, [Transition])`` of ``n`` random primitive steps in a built-in
    world."""
    from mep_ros.core.port import WorldInterface
    from mep_ros.core.world_file import load_world
    from mep_ros.ros.world.messages import description_msg, transition_msg

    w = load_world(world)
    iface = WorldInterface.of(w)
    rng = random.Random(seed)
    s = w.reset(seed=seed)
    out = []
    episode, step = 0, 0
    for seq in range(1, n + 1):
        a = rng.randrange(iface.n_actions)
        s2, _ = w.step(a)
        out.append(transition_msg(iface, session, seq, a, s, s2, episode, step))
        s, step = s2, step + 1
        if step >= iface.episode_length:
            s, step, episode = w.reset(seed=seed + episode + 1), 0, episode + 1
    return iface, description_msg(iface, s, session), out


def write_bag(path: Path, messages: list[tuple[str, Any]], ns: str = "/mep") -> Path:
    """A finished bag with ``(relative topic, rclpy message)`` pairs, serialized by rclpy, written
    by BagWriter."""
    from rclpy.serialization import serialize_message

    from mep_ros.bag.writer import BagWriter, qos_dict

    w = BagWriter(path)
    t = time.time_ns()
    for i, (rel, msg) in enumerate(messages):
        topic = f"{ns}/{rel}"
        if topic not in w.topics:
            mod = type(msg).__module__.split(".")
            msgtype = f"{mod[0]}/{mod[1]}/{type(msg).__name__}"
            latched = rel in ("world/description", "world/state", "skill_server/library")
            w.add_topic(
                topic,
                msgtype,
                [
                    qos_dict(
                        depth=1 if latched else 10000,
                        durability="transient_local" if latched else "volatile",
                    )
                ],
            )
        w.write(topic, t + i * 1000, serialize_message(msg))
    w.close()
    return path


def recorder_cmd(ns: str, **params: Any) -> list[str]:
    """The recorder node's command line in namespace ``ns`` with ROS parameters ``params``."""
    return node_cmd("recorder", ns, **params)
