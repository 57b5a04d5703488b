#!/usr/bin/env python3
"""Load benchmark: N foreign transitions into a running skill server (real processes).

Starts world_sim and skill_server (own ROS_DOMAIN_ID, LOCALHOST discovery), makes ``--transitions``
random-policy steps of the world through ``world/act`` as a third party (bursts of 500 in flight,
one episode each: the server did not cause them, so it learns them from the world's record,
``world/history``), in blocks, and after each block waits until the server has learned all of them
(``observations`` of its latched ``skill_server/library`` snapshot; a shortfall is reported as
lost), then prints its RSS (``/proc/<pid>/status``), its arm count, and round-trip medians of
``skill_server/propose`` (the decision: arm choice by UCB over the skill's arms, plus a
``world/observe``), with two controls: ``skill_server/list`` (no learner, no worker thread) and
``world/observe`` straight to world_sim. Ends with the ratios last/first block: memory bounded and
decisions flat mean ratios near 1.

    python scripts/bench_load.py --transitions 50000 --block 5000 --json load.json

``decision_biggest_ms`` is the same for the skill with the most arms at that point (the cost
of a decision grows with a skill's arm count, which ``max_arms`` caps).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchkit import node_command, rss_mb, stop, wait_for_skill_server

#: world/act calls in flight at a time (an episode: reset, then this many random steps)
BURST = 500

#: the printed columns: key, width, decimals
COLS = [
    ("transitions", 11, 0),
    ("observed", 9, 0),
    ("arms", 5, 0),
    ("rss_mb", 7, 1),
    ("skill_arms", 10, 0),
    ("decision_ms", 11, 2),
    ("biggest_arms", 12, 0),
    ("decision_biggest_ms", 19, 2),
    ("list_ms", 8, 2),
    ("observe_ms", 10, 2),
    ("steps_s", 9, 1),
    ("drain_s", 7, 1),
]


def parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--transitions", type=int, default=50000)
    p.add_argument("--block", type=int, default=5000)
    p.add_argument("--world", default="mining")
    p.add_argument("--skill", default="necklace_to_1")
    p.add_argument(
        "--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0) or 88
    )
    p.add_argument("--json", help="also write the rows to this file")
    p.add_argument(
        "--drain-timeout",
        type=float,
        default=120.0,
        help="most seconds the server may take to learn a block",
    )
    p.add_argument("--server-log", help="write the skill server's output to this file")
    p.add_argument("--verbose", action="store_true")
    return p.parse_args(argv)


class Load:
    """The third party's side: its world/act steps, and what it measures of the skill server."""

    def __init__(self, c, a: argparse.Namespace, server: subprocess.Popen) -> None:
        from mep_msgs.msg import LibrarySnapshot
        from mep_msgs_py import names
        from mep_msgs_py.qos import LATCHED
        from mep_ros.core.port import WorldInterface
        from mep_ros.core.world_file import load_world

        self.c, self.a, self.server = c, a, server
        self.snap: dict = {}
        self.rows: list[dict] = []
        self.seq = 0
        self.rng = random.Random(1)
        self.actions = WorldInterface.of(load_world(a.world)).actions
        c.node.create_subscription(
            LibrarySnapshot, names.SKILL_SERVER_LIBRARY, self.on_library, LATCHED
        )
        c.spin(1.5)  # match

    def on_library(self, m) -> None:
        per = {sk.name: len(sk.arms) for sk in m.skills}
        big = max(per, key=per.get) if per else self.a.skill
        self.snap.update(
            observations=int(m.observations),
            arms=int(m.n_arms),
            skill_arms=per.get(self.a.skill, 0),
            biggest=big,
            biggest_arms=per.get(big, 0),
        )

    def median_ms(self, srv: type, service: str, request: object = None, n: int = 21) -> float:
        self.c.call(srv, service, request, timeout=30)
        ts = []
        for _ in range(n):
            t0 = time.perf_counter()
            self.c.call(srv, service, request, timeout=30)
            ts.append((time.perf_counter() - t0) * 1000)
        return statistics.median(ts)

    def drained(self, target: int, timeout: float = 120.0) -> float:
        """Seconds until the server's snapshot counts ``target`` observations (or the timeout)."""
        from mep_msgs.srv import ListSkills
        from mep_msgs_py import names

        t0 = time.monotonic()
        while self.snap.get("observations", -1) < target and time.monotonic() - t0 < timeout:
            self.c.call(ListSkills, names.SKILL_SERVER_LIST, timeout=30)
            self.c.spin(0.25)
            if self.a.verbose:
                print(
                    f"  {time.monotonic() - t0:6.2f} s: observed {self.snap.get('observations')}",
                    flush=True,
                )
        return time.monotonic() - t0

    def measure(self, pub_s: float) -> dict:
        from mep_msgs.srv import ListSkills, Observe, Propose
        from mep_msgs_py import names

        drain_s = self.drained(self.seq, self.a.drain_timeout)
        snap, skill = self.snap, self.a.skill
        row = {
            "transitions": self.seq,
            "observed": snap.get("observations", 0),
            "arms": snap.get("arms", 0),
            "skill_arms": snap.get("skill_arms", 0),
            "rss_mb": rss_mb(self.server.pid),
            "decision_ms": self.median_ms(
                Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill=skill)
            ),
            "biggest": snap.get("biggest", ""),
            "biggest_arms": snap.get("biggest_arms", 0),
            "decision_biggest_ms": self.median_ms(
                Propose,
                names.SKILL_SERVER_PROPOSE,
                Propose.Request(skill=snap.get("biggest") or skill),
            ),
            "list_ms": self.median_ms(ListSkills, names.SKILL_SERVER_LIST),
            "observe_ms": self.median_ms(Observe, names.WORLD_OBSERVE),
            "steps_s": pub_s,
            "drain_s": drain_s,
        }
        self.rows.append(row)
        print(
            " ".join(
                f"{row[k]:>{w}.{d}f}" if isinstance(row[k], float) else f"{row[k]:>{w}}"
                for k, w, d in COLS
            ),
            flush=True,
        )
        return row

    def block(self, n: int) -> None:
        """``n`` random-policy steps, BURST in flight at a time, an episode each."""
        from mep_msgs.srv import Act, Reset
        from mep_msgs_py import names

        c, rng, actions = self.c, self.rng, self.actions
        left = n
        while left > 0:
            c.call(Reset, names.WORLD_RESET, Reset.Request(seed=rng.randrange(10**6)), timeout=30)
            futs = [
                c.call_async(
                    Act, names.WORLD_ACT, Act.Request(action=actions[rng.randrange(len(actions))])
                )
                for _ in range(min(BURST, left))
            ]
            end = time.monotonic() + 60
            while not all(f.done() for f in futs) and time.monotonic() < end:
                c.poll(futs[-1], 0.05)
            self.seq += sum(1 for f in futs if f.done() and f.result().reply.code == 0)
            left -= len(futs)


def ratios(rows: list[dict]) -> dict[str, float]:
    """Last block over first (medians of 3 blocks where one noisy block on a shared machine is not a
    trend)."""
    first, second, last = rows[0], rows[1], rows[-1]
    head, tail = rows[1:4], rows[-3:]

    def med(rs: list, k: str) -> float:
        return statistics.median(r[k] for r in rs)

    return {
        "rss_last_over_first_block": last["rss_mb"] / second["rss_mb"],
        "rss_last_over_start": last["rss_mb"] / first["rss_mb"],
        "decision_last_over_first_block": last["decision_ms"] / second["decision_ms"],
        "decision_last3_over_first3": med(tail, "decision_ms") / med(head, "decision_ms"),
        "decision_biggest_last3_over_first3": (
            med(tail, "decision_biggest_ms") / med(head, "decision_biggest_ms")
        ),
        "list_last_over_first_block": last["list_ms"] / second["list_ms"],
        "arms_last_over_first_block": last["arms"] / max(1, second["arms"]),
        "observed_over_made": last["observed"] / max(1, last["transitions"]),
    }


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    os.environ.update(ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ns = f"/load{uuid.uuid4().hex[:6]}"
    procs = [
        subprocess.Popen(
            node_command("world_sim", ns, [f"world:={a.world}"]),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        ),
        subprocess.Popen(
            node_command("skill_server", ns, ["events:=none"]),
            env=env,
            stdout=open(a.server_log, "w") if a.server_log else subprocess.DEVNULL,
            stderr=subprocess.STDOUT,
        ),
    ]
    import rclpy

    from mep_msgs.srv import Act
    from mep_msgs_py import names
    from mep_ros.client import ServiceCaller

    rclpy.init()
    c = ServiceCaller(namespace=ns, name="bench_load")
    try:
        wait_for_skill_server(c, 60)
        if not c.wait_for(Act, names.WORLD_ACT, 30):
            raise SystemExit("world_sim did not come up within 30 s")
        load = Load(c, a, procs[1])
        print(" ".join(f"{k:>{w}}" for k, w, _ in COLS))
        load.measure(0.0)
        while load.seq < a.transitions:
            t0 = time.monotonic()
            load.block(min(a.block, a.transitions - load.seq))
            load.measure(time.monotonic() - t0)
        r = ratios(load.rows)
        print("ratios: " + ", ".join(f"{k} {v:.2f}" for k, v in r.items()))
        if a.json:
            with open(a.json, "w") as f:
                json.dump({"rows": load.rows, "ratios": r}, f, indent=1)
    finally:
        c.close()
        rclpy.try_shutdown()
        stop(procs, 15)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
