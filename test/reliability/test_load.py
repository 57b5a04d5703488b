"""Load: concurrent clients and a burst of calls (every call answered once), and the bench of
foreign transitions into a running skill server (memory bounded; decision time reported)."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mep_msgs_py import names
from mep_msgs_py.messages import Reply, SkillList, SkillResult

from .conftest import domain_id, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]
REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.xfail(reason="OPEN: with 4 ServiceCallers on 4 threads of one test process only 6 of 100 calls "
                          "came back (the rest timed out); not yet known whether responses are lost by the server "
                          "or by several executors in one context. See docs/reliability.md.", strict=False)
def test_four_clients_and_a_burst_of_1000(procs):
    procs.start("world_sim", world="mining", seed=1)
    procs.start("skill_server", seed=1)
    c0 = procs.caller()
    wait_server(c0)
    callers = [procs.caller() for _ in range(4)]
    answers: list[list[str]] = [[] for _ in range(4)]
    skills = ["wood_to_1", "stone_to_1", "stick_to_1", "wood_to_0"]

    def client(i: int) -> None:
        for k in range(25):
            ok, m = callers[i].call_json(names.skill_execute(skills[(i + k) % 4]), timeout=60)
            answers[i].append("served" if isinstance(m, SkillResult) else
                              "busy" if isinstance(m, Reply) and m.data.get("code") == "busy" else f"other {m}")
    ths = [threading.Thread(target=client, args=(i,)) for i in range(4)]
    for t in ths:
        t.start()
    for t in ths:
        t.join(120)
    flat = [a for x in answers for a in x]
    assert len(flat) == 100 and all(a in ("served", "busy") for a in flat), flat
    assert flat.count("served") >= 4
    # a burst: 1,000 calls in flight at once; each future gets exactly one answer
    c = callers[0]
    assert c.wait_for(names.skill_execute("wood_to_1"), 10)
    futs = [c.call_async(names.skill_execute("wood_to_1")) for _ in range(1000)]
    end = time.monotonic() + 120
    while not all(f.done() for f in futs) and time.monotonic() < end:
        c.poll(futs[0], 0.05)
    done = [f for f in futs if f.done()]
    assert len(done) == 1000, f"{1000 - len(done)} calls never answered"
    kinds = {"served": 0, "busy": 0}
    for f in done:
        kinds["served" if f.result().success or "SkillResult" in f.result().message else "busy"] += 1
    t0 = time.monotonic()
    ok, m = c0.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=5)  # still responsive
    assert ok and time.monotonic() - t0 < 2.0
    print(f"4 clients x 25 calls: {flat.count('served')} served, {flat.count('busy')} busy; "
          f"burst of 1000: {kinds}")


@pytest.mark.slow
def test_bench_load_memory_bounded(tmp_path):
    out = tmp_path / "load.json"
    p = subprocess.run([sys.executable, str(REPO / "scripts" / "bench_load.py"), "--transitions", "20000", "--block",
                        "5000", "--domain-id", str(domain_id()), "--json", str(out)], capture_output=True, text=True,
                       timeout=360)
    assert p.returncode == 0, p.stdout + p.stderr
    print(p.stdout)
    r = json.loads(out.read_text())["ratios"]
    assert r["rss_last_over_start"] < 1.6, r  # bounded: caps and reservoirs, no per-transition growth
    assert r["decision_last_over_first_block"] < 10.0, r  # loose: see docs/reliability.md for the figure
