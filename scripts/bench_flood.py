#!/usr/bin/env python3
"""Memory under an unpaced flood of big transitions: RSS of every node before, at its peak and after
(real processes).

Starts world_sim, skill_server, goal_executor and recorder (own ROS_DOMAIN_ID, LOCALHOST discovery,
a temp folder), waits until they are up, then publishes ``--count`` ``Transition`` messages carrying
``--mib`` MiB of random text each on ``world/transitions`` as fast as ``publish`` returns (no
pacing: a reliable KEEP_LAST writer ``--depth`` deep, as a peer would), and samples each node's RSS
(``/proc/<pid>/status``) every 50 ms until ``--settle`` s after the last message. Prints one row per
node: before, peak, after, growth.

    python scripts/bench_flood.py --count 1000 --mib 1 --json flood.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchkit import node_command, rss_mb, stop, wait_for_skill_server

NODES = ("world_sim", "skill_server", "goal_executor", "recorder")


def rss_parts(pid: int) -> dict[str, float]:
    """RssAnon, RssFile and RssShmem of ``pid`` in MB (what the RSS is made of)."""
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(("RssAnon:", "RssFile:", "RssShmem:")):
                out[line.split(":")[0]] = round(int(line.split()[1]) / 1024.0, 1)
    return out


def start_nodes(env: dict[str, str], ns: str, tmp: str) -> dict[str, subprocess.Popen]:
    """The four nodes as processes in folder ``tmp`` (their logs there), no autosave."""
    params = {
        "world_sim": ["world:=mining"],
        "skill_server": ["autosave_period:=0.0", "autosave_observations:=0"],
        "goal_executor": [],
        "recorder": [f"bag_path:={tmp}/bag"],
    }
    return {
        name: subprocess.Popen(
            node_command(name, ns, params[name]),
            env=env,
            cwd=tmp,
            stdout=open(f"{tmp}/{name}.log", "wb"),
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        for name in NODES
    }


class PeakSampler:
    """Each process's highest RSS, sampled every 50 ms on a thread between ``start`` and
    ``stop``."""

    def __init__(self, procs: dict[str, subprocess.Popen]) -> None:
        self.procs = procs
        self.peak = {n: 0.0 for n in procs}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            for n, p in self.procs.items():
                self.peak[n] = max(self.peak[n], rss_mb(p.pid))

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)


def flood_publisher(c, depth: int):
    """A ``world/transitions`` writer ``depth`` deep, once the skill server and the recorder read
    it."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from mep_msgs.msg import Transition
    from mep_msgs_py import names

    pub = c.node.create_publisher(
        Transition,
        names.WORLD_TRANSITIONS,
        QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        ),
    )  # as the world: the recorder takes it too
    end = time.monotonic() + 30
    while (
        pub.get_subscription_count() < 2 and time.monotonic() < end
    ):  # the skill server and the recorder
        c.spin(0.05)
    c.spin(2.0)
    return pub


def publish_flood(pub, count: int, mib: float) -> float:
    """Publish ``count`` transitions of ``mib`` MiB each as fast as ``publish`` returns; their
    seconds."""
    from mep_msgs.msg import Transition

    noise = os.urandom(int(mib * 2**20) // 2).hex()
    t0 = time.monotonic()
    for i in range(count):
        pub.publish(
            Transition(
                seq=10**9 + i,
                session=noise[i:] + noise[:i],
                world="mining",
                action="get_wood",
                action_index=0,
                before=[False] * 22,
                after=[True] + [False] * 21,
            )
        )
    return time.monotonic() - t0


def flood(
    domain: int,
    count: int = 1000,
    mib: float = 1.0,
    depth: int = 1000,
    settle: float = 5.0,
    ns: str | None = None,
    log_dir: str | None = None,
) -> dict:
    """Start the four nodes, flood, measure; returns ``{"nodes": {name: {...}}, "seconds": s,
    ...}``."""
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
    )
    ns = ns or f"/flood{uuid.uuid4().hex[:6]}"
    procs = start_nodes(env, ns, log_dir or tempfile.mkdtemp(prefix="mep_flood_"))
    import rclpy

    from mep_msgs.srv import ListSkills
    from mep_msgs_py import names
    from mep_ros.client import ServiceCaller

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    c = ServiceCaller(context=ctx, namespace=ns, name="bench_flood")
    sampler = PeakSampler(procs)
    try:
        wait_for_skill_server(c, 90)
        pub = flood_publisher(c, depth)
        before = {n: rss_mb(p.pid) for n, p in procs.items()}
        sampler.start()
        seconds = publish_flood(pub, count, mib)
        c.spin(settle)
        sampler.stop()
        after = {n: rss_mb(p.pid) for n, p in procs.items()}
        parts = {n: rss_parts(p.pid) for n, p in procs.items()}
        alive = {n: p.poll() is None for n, p in procs.items()}
        lst = c.call(ListSkills, names.SKILL_SERVER_LIST, timeout=10).list
        c.node.destroy_publisher(pub)
    finally:
        sampler.stop()
        c.close()
        rclpy.try_shutdown(context=ctx)
        stop(procs.values())
    peak = sampler.peak
    return {
        "count": count,
        "mib": mib,
        "depth": depth,
        "seconds": round(seconds, 2),
        "rejected": int(lst.rejected),
        "nodes": {
            n: {
                "before_mb": round(before[n], 1),
                "peak_mb": round(peak[n], 1),
                "after_mb": round(after[n], 1),
                "growth_mb": round(after[n] - before[n], 1),
                "peak_growth_mb": round(peak[n] - before[n], 1),
                "after_parts_mb": parts[n],
                "alive": alive[n],
            }
            for n in NODES
        },
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=1000, help="messages (default 1000)")
    p.add_argument("--mib", type=float, default=1.0, help="MiB of text per message (default 1)")
    p.add_argument(
        "--depth",
        type=int,
        default=1000,
        help="the flooding writer's KEEP_LAST depth (default 1000)",
    )
    p.add_argument(
        "--settle",
        type=float,
        default=5.0,
        help="seconds measured after the last message (default 5)",
    )
    p.add_argument(
        "--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0) or 89
    )
    p.add_argument("--json", help="also write the result to this file")
    a = p.parse_args(argv)
    r = flood(a.domain_id, a.count, a.mib, a.depth, a.settle)
    print(
        f"{r['count']} x {r['mib']:g} MiB transitions published in {r['seconds']:.1f} s (writer "
        f"depth {r['depth']}); "
        f"skill server rejected {r['rejected']}"
    )
    print(f"{'node':<14} {'before':>8} {'peak':>8} {'after':>8} {'growth':>8}  (MB RSS)")
    for n, d in r["nodes"].items():
        print(
            f"{n:<14} {d['before_mb']:>8.0f} {d['peak_mb']:>8.0f} {d['after_mb']:>8.0f} "
            f"{d['growth_mb']:>+8.0f}"
            + f"  {d['after_parts_mb']}"
            + ("" if d["alive"] else "  (died)")
        )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(r, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
