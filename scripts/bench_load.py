#!/usr/bin/env python3
"""Load benchmark: N foreign transitions into a running skill server (real processes).

Starts world_sim and skill_server (own ROS_DOMAIN_ID, LOCALHOST discovery), publishes
``--transitions`` random-policy transitions of the world on ``world/transitions`` in blocks, and
after each block prints the skill server's RSS (``/proc/<pid>/status``) and its decision time (median
of ``skills/<skill>/propose`` round trips, the arm choice by UCB over every arm). Ends with the
ratios last/first block: memory bounded and decisions flat mean ratios near 1.

    python scripts/bench_load.py --transitions 50000 --block 5000
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import subprocess
import sys
import time
import uuid


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--transitions", type=int, default=50000)
    p.add_argument("--block", type=int, default=5000)
    p.add_argument("--world", default="mining")
    p.add_argument("--skill", default="necklace_to_1")
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0) or 77)
    p.add_argument("--json", help="also write the rows to this file")
    a = p.parse_args(argv)

    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ns = f"/load{uuid.uuid4().hex[:6]}"
    base = [sys.executable, "-m"]
    procs = [subprocess.Popen(base + ["mep_ros.nodes.world_sim", "--ros-args", "-r", f"__ns:={ns}", "-p",
                                      f"world:={a.world}"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
             subprocess.Popen(base + ["mep_ros.nodes.skill_server", "--ros-args", "-r", f"__ns:={ns}", "-p",
                                      "events:=none"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    server = procs[1]
    import rclpy
    from std_msgs.msg import String

    from mep_msgs_py import names
    from mep_msgs_py.messages import SkillList, Transition, encode
    from mep_msgs_py.qos import LOSSLESS
    from mep_ros.client import ServiceCaller
    from mep_ros.core.world_file import load_world

    rows = []
    rclpy.init()
    c = ServiceCaller(namespace=ns, name="bench_load")
    try:
        end = time.monotonic() + 60
        while True:
            try:
                ok, m = c.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=2, discovery_timeout=2)
                if isinstance(m, SkillList) and m.world:
                    break
            except Exception:  # noqa: BLE001 - not up yet
                pass
            if time.monotonic() > end:
                raise SystemExit("skill_server did not come up within 60 s")
            time.sleep(0.2)
        pub = c.node.create_publisher(String, names.WORLD_TRANSITIONS, LOSSLESS)
        c.spin(1.5)  # match
        world = load_world(a.world)
        rng = random.Random(1)
        s = world.reset(1)
        seq = 0

        def decision_ms(n: int = 21) -> float:
            c.call(names.skill_propose(a.skill), timeout=120)  # first one also drains the queue
            ts = []
            for _ in range(n):
                t0 = time.perf_counter()
                c.call(names.skill_propose(a.skill), timeout=30)
                ts.append((time.perf_counter() - t0) * 1000)
            return statistics.median(ts)

        print(f"{'transitions':>11} {'rss_MB':>8} {'decision_ms':>11} {'publish_s':>9}")
        row = {"transitions": 0, "rss_mb": rss_mb(server.pid), "decision_ms": decision_ms(), "publish_s": 0.0}
        rows.append(row)
        print(f"{row['transitions']:>11} {row['rss_mb']:>8.1f} {row['decision_ms']:>11.2f} {0:>9.1f}", flush=True)
        while seq < a.transitions:
            t0 = time.monotonic()
            for i in range(min(a.block, a.transitions - seq)):
                if i % world.episode_length == 0:
                    s = world.reset(rng.randrange(10**6))
                act = rng.randrange(world.n_actions)
                before = s
                s, _ = world.step(act)
                seq += 1
                pub.publish(String(data=encode(Transition(seq=seq, world=world.name, action=world.actions[act].name,
                                                          action_index=act, before=before, after=s, session="bench"))))
                if seq % 500 == 0:
                    c.spin(0.02)
            pub_s = time.monotonic() - t0
            row = {"transitions": seq, "rss_mb": rss_mb(server.pid), "decision_ms": decision_ms(), "publish_s": pub_s}
            rows.append(row)
            print(f"{row['transitions']:>11} {row['rss_mb']:>8.1f} {row['decision_ms']:>11.2f} {pub_s:>9.1f}", flush=True)
        first, second, last = rows[0], rows[1], rows[-1]
        ratios = {"rss_last_over_first_block": last["rss_mb"] / second["rss_mb"],
                  "rss_last_over_start": last["rss_mb"] / first["rss_mb"],
                  "decision_last_over_first_block": last["decision_ms"] / second["decision_ms"]}
        print("ratios: " + ", ".join(f"{k} {v:.2f}" for k, v in ratios.items()))
        if a.json:
            with open(a.json, "w") as f:
                json.dump({"rows": rows, "ratios": ratios}, f, indent=1)
    finally:
        c.close()
        rclpy.try_shutdown()
        for q in procs:
            q.send_signal(signal.SIGINT)
        for q in procs:
            try:
                q.wait(15)
            except subprocess.TimeoutExpired:
                q.kill()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
