"""Round trips of a typed service across two simulated hosts under loss, with/without the DDS
profile.

The profile is config/dds/lossy_links.xml (Fast DDS: data writers' heartbeat period 100 ms).

Needs root (network namespaces, nftables): the server runs on host B, the client on host A
(test/system/multihost/netns.py builds them on a private bridge; nothing leaves the machine), the
loss is an nftables rule dropping LOSS % of the packets each host sends (both directions lossy).
Each configuration makes CALLS calls one after another (10 s timeout each, longer than Fast DDS's
3 s default heartbeat period; a call that times out counts as a failure and as the timeout in the
percentiles). Prints a markdown table and writes JSON with --json.

    sudo .venv/bin/python scripts/bench_network.py --calls 300 --loss 5
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test" / "system" / "multihost"))

from netns import Hosts, nft_reason  # noqa: E402

PROFILE = REPO / "config" / "dds" / "lossy_links.xml"
PEER = REPO / "test" / "system" / "multihost" / "peer.py"


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def measure(
    loss: int, profile: bool, calls: int, timeout: float, domain: int, logdir: Path
) -> dict:
    """One configuration on fresh hosts: server on B, client on A, ``loss`` % dropped by each
    host."""
    env = dict(
        os.environ,
        PYTHONPATH=str(REPO),
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
        PYTHONUNBUFFERED="1",
        MEP_PEER_DEADLINE=str(60 + calls * timeout),
    )
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    if profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    tag = f"loss{loss}_{'profile' if profile else 'default'}"
    with Hosts(("A", "B")) as net:
        net.spawn(
            "B", [sys.executable, str(PEER), "serve"], env=env, log=logdir / f"{tag}_serve.log"
        )
        if loss:
            net.loss("A", loss)
            net.loss("B", loss)
        t0 = time.monotonic()
        client = net.spawn(
            "A",
            [sys.executable, str(PEER), "call", str(calls), str(timeout)],
            env=env,
            log=logdir / f"{tag}_call.log",
        )
        client.wait(timeout=120 + calls * timeout)
        wall = time.monotonic() - t0
    lines = [
        ln for ln in (logdir / f"{tag}_call.log").read_text().splitlines() if ln.startswith("{")
    ]
    if not lines:
        raise RuntimeError(
            f"{tag}: the client printed no result (see {logdir / f'{tag}_call.log'})"
        )
    res = json.loads(lines[-1])
    rtts = res["rtts"] + [timeout] * res["failures"]
    return {
        "loss_percent": loss,
        "profile": profile,
        "calls": calls,
        "failures": res["failures"],
        "discovery_s": res["discovery_s"],
        "median_ms": 1000 * statistics.median(rtts),
        "p99_ms": 1000 * _pct(rtts, 0.99),
        "max_ms": 1000 * max(rtts),
        "over_500ms": sum(r > 0.5 for r in rtts),
        "wall_s": wall,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument(
        "--loss", type=int, default=5, help="percent of packets each host drops (default 5)"
    )
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per call (default 10)")
    ap.add_argument("--domain", type=int, default=172)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--logdir", type=Path, default=Path("/tmp") / f"bench_network_{os.getpid()}")
    args = ap.parse_args()
    reason = nft_reason()
    if reason:
        print(f"bench_network: {reason}", file=sys.stderr)
        return 2
    args.logdir.mkdir(parents=True, exist_ok=True)
    rows = []
    for loss in (0, args.loss):
        for profile in (False, True):
            rows.append(measure(loss, profile, args.calls, args.timeout, args.domain, args.logdir))
            r = rows[-1]
            print(
                f"loss {loss}% {'profile' if profile else 'default'}: p99 {r['p99_ms']:.0f} ms",
                file=sys.stderr,
            )
    print("| loss | DDS profile | calls | timed out | median | p99 | max | > 0.5 s | discovery |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        disc = "--" if r["discovery_s"] is None else f"{r['discovery_s']:.2f} s"
        print(
            f"| {r['loss_percent']} % | {'lossy_links.xml' if r['profile'] else 'default'} | "
            f"{r['calls']} | "
            f"{r['failures']} | {r['median_ms']:.1f} ms | {r['p99_ms']:.0f} ms | "
            f"{r['max_ms']:.0f} ms | "
            f"{r['over_500ms']} | {disc} |"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
