#!/usr/bin/env python3
"""Cost through ROS as the world grows: readiness, primitive step, training per step, RSS, bag size,
endpoints.

For worlds of 22 (mining), 100, 300 and 1,000 (and 3,000 with ``--big``) features (generated with
``mep worlds generate --nodes N --seed 4242``), in one run: world_sim + skill_server (+ recorder)
as processes; readiness = start until skill_server/list names the world; primitive step =
``world/act`` median and p90 over ``--calls``; training = ``skill_server/train`` of ``--steps``
through ROS, against the same training in process (a MepAgent on a LocalPort); RSS of each node
after training; bag bytes per 1,000 steps; endpoints = services and topics of each node in the
ROS graph. Ratios are to the Mining row of the same run.

Usage: scripts/bench_scale.py [--calls 500] [--steps 1000] [--big] [--no-record]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchkit import node_command, pct, rss_mb, stop

NODES = ("world_sim", "skill_server", "recorder")


def in_process_ms(world_file: str, steps: int) -> float:
    from mep_ros.core.learner import VARIANTS, MepAgent
    from mep_ros.core.port import LocalPort
    from mep_ros.core.world_file import load_world

    w = load_world(world_file)
    w.reset(seed=1)
    port = LocalPort(w)
    agent = MepAgent(port.interface, VARIANTS["mep_plus"], seed=1)
    t0 = time.perf_counter()
    agent.train(port, steps)
    return (time.perf_counter() - t0) / steps * 1e3


def one(label: str, world_file: str, a: argparse.Namespace, domain: int, tmp: Path) -> dict:
    import rclpy

    from mep_msgs.srv import Act, Describe, ListSkills, Train
    from mep_ros.client import ServiceCaller
    from mep_ros.core.world_file import load_world

    w = load_world(world_file)
    ns = f"/scale_{label}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    bag = tmp / f"bag_{label}"
    procs = {}
    t0 = time.monotonic()
    for n in NODES:
        if n == "recorder" and a.no_record:
            continue
        p = [f"world:={world_file}"] if n == "world_sim" else []
        if n == "recorder":
            p = [f"bag_path:={bag}", f"allowed_dirs:={tmp}"]
        procs[n] = subprocess.Popen(
            node_command(n, ns, p),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            cwd=tmp,
        )
    out: dict = {"label": label, "features": w.n_features}
    try:
        os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        c = ServiceCaller(context=ctx, namespace=ns, name="bench_scale")
        c.wait_for(ListSkills, "skill_server/list", 120)
        while not c.call(ListSkills, "skill_server/list", timeout=30).list.world:
            c.spin(0.05)
        out["ready_s"] = time.monotonic() - t0
        names = c.call(Describe, "world/describe", timeout=30).description.actions
        reqs = [Act.Request(action=x.name) for x in names]
        for i in range(20):
            c.call(Act, "world/act", reqs[i % len(reqs)])
        lat = []
        for i in range(a.calls):
            t = time.perf_counter()
            c.call(Act, "world/act", reqs[i % len(reqs)])
            lat.append(time.perf_counter() - t)
        out["act_median_ms"] = statistics.median(lat) * 1e3
        out["act_p90_ms"] = pct(lat, 0.9) * 1e3
        t = time.perf_counter()
        c.call(Train, "skill_server/train", Train.Request(steps=a.steps), timeout=3600)
        out["train_ros_ms"] = (time.perf_counter() - t) / a.steps * 1e3
        out["rss_mb"] = {n: rss_mb(p.pid) for n, p in procs.items()}
        g = c.node
        c.spin(0.5)
        out["endpoints"] = {}
        for n in ("world_sim", "skill_server"):
            srv = g.get_service_names_and_types_by_node(n, ns)
            pubs = g.get_publisher_names_and_types_by_node(n, ns)
            subs = g.get_subscriber_names_and_types_by_node(n, ns)
            out["endpoints"][n] = len(srv) + len(pubs) + len(subs)
        c.close()
        rclpy.try_shutdown(context=ctx)
    finally:
        stop(procs.values())
    total_steps = 20 + a.calls + a.steps
    if not a.no_record:
        size = sum(f.stat().st_size for f in bag.glob("*.mcap"))
        out["bag_kb_per_1000"] = size / 1024 / total_steps * 1000
    out["train_inproc_ms"] = in_process_ms(world_file, a.steps)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--calls", type=int, default=500, help="world/act calls per world (default 500)"
    )
    ap.add_argument(
        "--steps", type=int, default=1000, help="training steps per world (default 1000)"
    )
    ap.add_argument("--big", action="store_true", help="also 3,000 features")
    ap.add_argument("--no-record", action="store_true", help="without the recorder")
    ap.add_argument(
        "--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0) or 77
    )
    a = ap.parse_args()
    import yaml

    from mep_ros.core.generator import random_world_dict

    tmp = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    worlds = [("mining", "mining")]
    for n in (100, 300, 1000) + ((3000,) if a.big else ()):
        f = tmp / f"gen{n}.yaml"
        f.write_text(yaml.safe_dump(random_world_dict(n, 4242)), encoding="utf-8")
        worlds.append((f"gen{n}", str(f)))
    rows = []
    for label, wf in worlds:
        r = one(label, wf, a, a.domain_id, tmp)
        rows.append(r)
        print(
            f"  {label}: ready {r['ready_s']:.1f} s, act {r['act_median_ms']:.2f} ms, "
            f"train {r['train_ros_ms']:.2f} ms/step",
            flush=True,
        )
    base = rows[0]
    print(
        f"\nbench_scale ({a.calls} world/act calls, {a.steps} training steps per world; ratios to "
        f"mining)"
    )
    print(
        "| world | features | readiness s | act median ms | act p90 ms | train ROS ms/step | "
        "train in-process "
        "ms/step | RSS world / server / recorder MB | bag KB per 1k steps | endpoints world / "
        "server |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        rss = r["rss_mb"]
        rr = " / ".join(f"{rss.get(n, float('nan')):.0f}" for n in NODES)

        def ratio(k: str) -> str:
            return "" if r is base else f" ({r[k] / base[k]:.2f}x)"

        bag = f"{r['bag_kb_per_1000']:.0f}" if "bag_kb_per_1000" in r else "-"
        print(
            f"| {r['label']} | {r['features']} | {r['ready_s']:.1f}{ratio('ready_s')} | "
            f"{r['act_median_ms']:.2f}{ratio('act_median_ms')} | {r['act_p90_ms']:.2f} | "
            f"{r['train_ros_ms']:.2f}{ratio('train_ros_ms')} | {r['train_inproc_ms']:.2f} | {rr} "
            f"| {bag} | "
            f"{r['endpoints']['world_sim']} / {r['endpoints']['skill_server']} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
