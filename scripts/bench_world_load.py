#!/usr/bin/env python3
"""World-file load benchmark: time to load generated chain worlds of 1k to 100k features, and time
per byte.

Each world is a chain: feature ``fi`` is made by action ``ai`` whose condition is ``f(i-1) == 1``
(so under ``dag: true`` the condition graph is one path as long as the world). The file is written
to a temporary folder and read with :func:`mep_ros.core.world_file.load_world` (size cap, UTF-8
check, YAML, validation, the DAG check), so the figure is what ``world_sim`` and ``mep run`` pay.

    python scripts/bench_world_load.py                 # 1k, 10k, 40k, 100k features, dag: false and
    true python scripts/bench_world_load.py --sizes 1000 10000 --no-dag

``cpu s`` is this process's CPU time for the same load (steadier than the wall clock on a shared
machine); ``us/KB`` is time per kilobyte of file (wall, CPU): a flat column means loading is linear
in the file size.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mep_ros.core.world_file import load_world


def chain_world_text(n: int, dag: bool) -> str:
    """The YAML text of an ``n``-feature chain world (one action per feature)."""
    lines = ["version: 1", f"name: chain{n}", f"dag: {'true' if dag else 'false'}", "features:"]
    lines += [f"  - f{i}" for i in range(n)]
    lines.append("actions:")
    lines.append("  - {name: a0, effects: {f0: 1}}")
    lines += [
        f"  - {{name: a{i}, effects: {{f{i}: 1}}, condition: f{i - 1} == 1}}" for i in range(1, n)
    ]
    lines += ["noise: {model: none, p: 0.0}", "episode_length: 10", f"goal: {{f{n - 1}: 1}}", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--sizes", type=int, nargs="+", default=[1000, 10000, 40000, 100000], help="feature counts"
    )
    ap.add_argument(
        "--no-dag", action="store_true", help="only dag: false (the DAG check is skipped)"
    )
    ap.add_argument(
        "--repeat", type=int, default=1, help="loads per size; the best time is shown (default 1)"
    )
    a = ap.parse_args(argv)
    print(
        f"{'features':>9} {'dag':>5} {'KB':>8} {'load s':>8} {'cpu s':>8} {'us/KB':>8} "
        f"{'cpu us/KB':>10}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for dag in (False,) if a.no_dag else (False, True):
            for n in a.sizes:
                path = Path(tmp) / f"chain{n}_{dag}.yaml"
                path.write_text(chain_world_text(n, dag), encoding="utf-8")
                kb = path.stat().st_size / 1024
                best = cpu = float("inf")
                for _ in range(a.repeat):
                    t0, c0 = time.perf_counter(), time.process_time()
                    world = load_world(path)
                    best, cpu = (
                        min(best, time.perf_counter() - t0),
                        min(cpu, time.process_time() - c0),
                    )
                assert world.n_features == n
                print(
                    f"{n:>9} {str(dag).lower():>5} {kb:>8.0f} {best:>8.2f} {cpu:>8.2f} "
                    f"{best / kb * 1e6:>8.0f} "
                    f"{cpu / kb * 1e6:>10.0f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
