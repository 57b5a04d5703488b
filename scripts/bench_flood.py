#!/usr/bin/env python3
"""Memory under an unpaced flood of big transitions: RSS of every node before, at its peak and after (real processes).

Starts world_sim, skill_server, goal_executor and recorder (own ROS_DOMAIN_ID, LOCALHOST discovery, a temp
folder), waits until they are up, then publishes ``--count`` ``Transition`` messages carrying ``--mib`` MiB
of random text each on ``world/transitions`` as fast as ``publish`` returns (no pacing: a reliable KEEP_LAST
writer ``--depth`` deep, as a peer would), and samples each node's RSS (``/proc/<pid>/status``) every 50 ms
until ``--settle`` s after the last message. Prints one row per node: before, peak, after, growth.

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

NODES = ("world_sim", "skill_server", "goal_executor", "recorder")


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def rss_parts(pid: int) -> dict[str, float]:
    """RssAnon, RssFile and RssShmem of ``pid`` in MB (what the RSS is made of)."""
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(("RssAnon:", "RssFile:", "RssShmem:")):
                out[line.split(":")[0]] = round(int(line.split()[1]) / 1024.0, 1)
    return out


def flood(domain: int, count: int = 1000, mib: float = 1.0, depth: int = 1000, settle: float = 5.0,
          ns: str | None = None, log_dir: str | None = None) -> dict:
    """Start the four nodes, flood, measure; returns ``{"nodes": {name: {...}}, "seconds": s, ...}``."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    ns = ns or f"/flood{uuid.uuid4().hex[:6]}"
    tmp = log_dir or tempfile.mkdtemp(prefix="mep_flood_")
    params = {"world_sim": ["world:=mining"], "skill_server": ["autosave_period:=0.0", "autosave_observations:=0"],
              "goal_executor": [], "recorder": [f"bag_path:={tmp}/bag"]}
    procs = {}
    for name in NODES:
        cmd = [sys.executable, "-m", f"mep_ros.nodes.{name}", "--ros-args", "-r", f"__ns:={ns}"]
        for p in params[name]:
            cmd += ["-p", p]
        procs[name] = subprocess.Popen(cmd, env=env, cwd=tmp, stdout=open(f"{tmp}/{name}.log", "wb"),
                                       stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from mep_msgs.msg import Transition
    from mep_msgs.srv import ListSkills
    from mep_msgs_py import names
    from mep_ros.client import ServiceCaller

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    c = ServiceCaller(context=ctx, namespace=ns, name="bench_flood")
    peak = {n: 0.0 for n in NODES}
    stop = threading.Event()
    try:
        end = time.monotonic() + 90
        while True:
            try:
                if c.call(ListSkills, names.SKILL_SERVER_LIST, timeout=2, discovery_timeout=2).list.world:
                    break
            except Exception:  # noqa: BLE001 - not up yet
                pass
            if time.monotonic() > end:
                raise SystemExit("skill_server did not come up within 90 s")
        pub = c.node.create_publisher(Transition, names.WORLD_TRANSITIONS, QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))  # as the world: the recorder takes it too
        end = time.monotonic() + 30
        while pub.get_subscription_count() < 2 and time.monotonic() < end:  # the skill server and the recorder
            c.spin(0.05)
        c.spin(2.0)
        before = {n: rss_mb(p.pid) for n, p in procs.items()}

        def sample() -> None:
            while not stop.wait(0.05):
                for n, p in procs.items():
                    try:
                        peak[n] = max(peak[n], rss_mb(p.pid))
                    except OSError:
                        pass
        th = threading.Thread(target=sample, daemon=True)
        th.start()
        noise = os.urandom(int(mib * 2 ** 20) // 2).hex()
        t0 = time.monotonic()
        for i in range(count):
            pub.publish(Transition(seq=10 ** 9 + i, session=noise[i:] + noise[:i], world="mining", action="get_wood",
                                   action_index=0, before=[False] * 22, after=[True] + [False] * 21))
        seconds = time.monotonic() - t0
        c.spin(settle)
        stop.set()
        th.join(5)
        after = {n: rss_mb(p.pid) for n, p in procs.items()}
        parts = {n: rss_parts(p.pid) for n, p in procs.items()}
        alive = {n: p.poll() is None for n, p in procs.items()}
        lst = c.call(ListSkills, names.SKILL_SERVER_LIST, timeout=10).list
        c.node.destroy_publisher(pub)
    finally:
        stop.set()
        c.close()
        rclpy.try_shutdown(context=ctx)
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(2)
        for p in procs.values():
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
    return {"count": count, "mib": mib, "depth": depth, "seconds": round(seconds, 2), "rejected": int(lst.rejected),
            "nodes": {n: {"before_mb": round(before[n], 1), "peak_mb": round(peak[n], 1), "after_mb": round(after[n], 1),
                          "growth_mb": round(after[n] - before[n], 1), "peak_growth_mb": round(peak[n] - before[n], 1),
                          "after_parts_mb": parts[n], "alive": alive[n]} for n in NODES}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=1000, help="messages (default 1000)")
    p.add_argument("--mib", type=float, default=1.0, help="MiB of text per message (default 1)")
    p.add_argument("--depth", type=int, default=1000, help="the flooding writer's KEEP_LAST depth (default 1000)")
    p.add_argument("--settle", type=float, default=5.0, help="seconds measured after the last message (default 5)")
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0) or 89)
    p.add_argument("--json", help="also write the result to this file")
    a = p.parse_args(argv)
    r = flood(a.domain_id, a.count, a.mib, a.depth, a.settle)
    print(f"{r['count']} x {r['mib']:g} MiB transitions published in {r['seconds']:.1f} s (writer depth {r['depth']}); "
          f"skill server rejected {r['rejected']}")
    print(f"{'node':<14} {'before':>8} {'peak':>8} {'after':>8} {'growth':>8}  (MB RSS)")
    for n, d in r["nodes"].items():
        print(f"{n:<14} {d['before_mb']:>8.0f} {d['peak_mb']:>8.0f} {d['after_mb']:>8.0f} {d['growth_mb']:>+8.0f}"
              + f"  {d['after_parts_mb']}" + ("" if d["alive"] else "  (died)"))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(r, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
