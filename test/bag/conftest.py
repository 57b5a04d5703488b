"""Bag test helpers: typed mep messages of a real world, offline bags, processes by PID."""

from __future__ import annotations

import itertools
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

_n = itertools.count()


def world_session(n: int, world: str = "mining", seed: int = 1, session: str = "s1") -> tuple[Any, Any, list[Any]]:
    """``(iface, WorldDescription, [Transition])`` of ``n`` random primitive steps in a built-in world."""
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
    """A finished bag with ``(relative topic, rclpy message)`` pairs, serialized by rclpy, written by BagWriter."""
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
            w.add_topic(topic, msgtype, [qos_dict(depth=1 if latched else 10000,
                                                  durability="transient_local" if latched else "volatile")])
        w.write(topic, t + i * 1000, serialize_message(msg))
    w.close()
    return path


class Proc:
    """A child process started by a test, stopped by its PID (SIGINT, then SIGKILL)."""

    def __init__(self, cmd: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        with open(log, "wb") as fh:
            self.p = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self, timeout: float = 20.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(5)
        return int(self.p.returncode)


@pytest.fixture
def procs(tmp_path):
    """Start processes with ``procs(cmd, name)``; every one is stopped by PID at the end."""
    started: list[Proc] = []

    def start(cmd: list[str], name: str, env: dict[str, str]) -> Proc:
        p = Proc(cmd, env, tmp_path / f"{name}.{next(_n)}.log")
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop(5)


def recorder_cmd(ns: str, **params: Any) -> list[str]:
    cmd = [sys.executable, "-m", "mep_ros.nodes.recorder", "--ros-args", "-r", f"__ns:={ns}"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def ros_env(domain: int) -> dict[str, str]:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")
