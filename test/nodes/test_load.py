"""Load through real processes: every typed call of concurrent clients answered once; foreign
transitions bounded."""

from __future__ import annotations

import collections
import json
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from mep_msgs_py import names

from ..conftest import domain_id, wait_until
from ..kit.calls import skill_list, wait_server
from ..kit.paths import REPO
from ..kit.procs import Procs

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]
CLIENT = Path(__file__).resolve().parent / "load_client.py"


@pytest.fixture
def load_procs(tmp_path):
    p = Procs(tmp_path)  # a domain of its own (domain_id)
    try:
        yield p
    finally:
        p.close()


class ServerSide:
    """What the skill server itself says it did: service-introspection events and feedback.

    Counts the RESPONSE_SENT / REQUEST_RECEIVED events of ``skill_server/execute`` by request id
    ``(client gid, sequence number)`` and the executions the server started (Feedback
    ``execute`` with ``done == 0`` and the bare skill name), on a node spun in a thread.
    """

    def __init__(self, procs: Procs) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from service_msgs.msg import ServiceEventInfo

        from mep_msgs.msg import Feedback
        from mep_msgs.srv import Execute

        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE
        )
        self.node = procs.node("load_watch")
        self.responses: collections.Counter = collections.Counter()
        self.requests: collections.Counter = collections.Counter()
        self.started: collections.Counter = collections.Counter()
        self.lock = threading.Lock()

        def on_event(ev: Any) -> None:
            key = (bytes(ev.info.client_gid), ev.info.sequence_number)
            with self.lock:
                if ev.info.event_type == ServiceEventInfo.RESPONSE_SENT:
                    self.responses[key] += 1
                elif ev.info.event_type == ServiceEventInfo.REQUEST_RECEIVED:
                    self.requests[key] += 1

        self.node.create_subscription(
            Execute.Event, names.service_event(names.SKILL_SERVER_EXECUTE), on_event, qos
        )

        def on_feedback(fb: Any) -> None:
            if fb.kind == "execute" and fb.done == 0 and fb.message and ":" not in fb.message:
                with self.lock:
                    self.started[fb.message] += 1

        self.node.create_subscription(Feedback, names.SKILL_SERVER_FEEDBACK, on_feedback, qos)
        self.executor = SingleThreadedExecutor(context=procs.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self.stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def totals(self) -> tuple[int, int, int, int]:
        """(requests received, responses sent, request ids answered more than once, executions
        started)."""
        with self.lock:
            return (
                sum(self.requests.values()),
                sum(self.responses.values()),
                sum(1 for v in self.responses.values() if v > 1),
                sum(self.started.values()),
            )

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def _run_clients(
    procs: Procs, tmp: Path, jobs: list[list[str]], timeout: float
) -> list[dict[str, Any]]:
    """Run one load_client.py process per job (started together); their JSON outputs."""
    outs, ps = [], []
    start_at = time.time() + 4.0  # after every client discovered the services
    for i, args in enumerate(jobs):
        out = tmp / f"client{i}.json"
        outs.append(out)
        ps.append(
            subprocess.Popen(
                [
                    sys.executable,
                    str(CLIENT),
                    "--ns",
                    procs.ns,
                    "--start-at",
                    str(start_at),
                    "--out",
                    str(out),
                    *args,
                ],
                env=procs.env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
        )
    logs = []
    for p in ps:
        try:
            logs.append(p.communicate(timeout=timeout)[0])
        except subprocess.TimeoutExpired:
            p.kill()
            logs.append(p.communicate()[0])
    for p, log in zip(ps, logs):
        assert p.returncode == 0, log
    return [json.loads(o.read_text()) for o in outs]


def _kinds(recs: list[dict[str, Any]]) -> collections.Counter:
    return collections.Counter(r["kind"].split(":")[0] for r in recs)


@pytest.mark.slow
@pytest.mark.long
def test_four_client_processes_and_a_burst_of_1000(load_procs, tmp_path):
    """4 client processes x 25 execute calls at once, then a burst of 1,000 calls in flight from one
    client: every call is answered once (served, or refused as busy), the server sent exactly one
    response per request id and ran exactly one execution per served call, and
    ``skill_server/list`` answers within 2 s right after."""
    procs = load_procs
    procs.start("world_sim", world="mining", seed=1)
    procs.start("skill_server", seed=1, autosave_period=0.0, autosave_observations=0)
    c0 = procs.caller()
    wait_server(c0)
    # necklace_to_1 (untrained: runs its whole step budget) makes the calls overlap
    skills = ["wood_to_1", "necklace_to_1", "stone_to_1", "stick_to_1"]
    watch = ServerSide(procs)
    try:
        wait_until(
            lambda: all(s.get_publisher_count() >= 1 for s in watch.node.subscriptions),
            20,
            what="the watch node matched the event and feedback publishers",
        )
        jobs = [
            [
                "--mode",
                "seq",
                "--calls",
                "25",
                "--timeout",
                "30",
                "--skills",
                ",".join(skills[i:] + skills[:i]),
            ]
            for i in range(4)
        ]
        res = _run_clients(procs, tmp_path, jobs, timeout=120)
        recs = [r for d in res for r in d["records"]]
        k4 = _kinds(recs)
        odd = [r for r in recs if r["kind"].split(":")[0] not in ("served", "busy")]
        assert len(recs) == 100 and set(k4) <= {"served", "busy"}, (k4, odd[:5])
        assert k4["served"] >= 4 and k4["busy"] >= 1, (
            k4
        )  # both outcomes happened: the calls did overlap
        assert all(r["answers"] == 1 for r in recs)
        wait_until(lambda: watch.totals()[1] >= 100, 10, what="100 responses seen by introspection")
        received, sent, dup, started = watch.totals()
        assert (received, sent, dup) == (100, 100, 0), watch.totals()
        four = (k4, received, sent, started)

        # the burst: 1,000 call_async at once from one client process
        (tmp_path / "burst").mkdir()
        burst = ["--mode", "burst", "--calls", "1000", "--timeout", "60", "--skills", "wood_to_1"]
        (b,) = _run_clients(procs, tmp_path / "burst", [burst], timeout=120)
        kb = _kinds(b["records"])
        assert len(b["records"]) == 1000 and set(kb) <= {"served", "busy"}, kb
        assert all(r["answers"] == 1 for r in b["records"]), "a call was answered twice or never"
        t0 = time.monotonic()
        m = skill_list(c0)  # still responsive
        list_s = time.monotonic() - t0
        assert m.world == "mining" and list_s < 2.0, (m, list_s)
        wait_until(
            lambda: watch.totals()[1] >= 1100, 15, what="1,100 responses seen by introspection"
        )
        time.sleep(
            0.5
        )  # a duplicate would show up here: the absence of an event, nothing to wait for
        received, sent, dup, started = watch.totals()
        assert (received, sent, dup) == (1100, 1100, 0), watch.totals()
        served = k4["served"] + kb["served"]
        # every served call (and only those) ran one execution on the server
        held = sum(
            1
            for r in recs + b["records"]
            if r["kind"] == "served" and r.get("message") == "effect already holds"
        )
        assert started == served, (started, served)
        print(
            f"4 processes x 25: {dict(four[0])}; burst of 1000: {dict(kb)} in {b['seconds']:.2f} "
            "s; "
            f"server: {received} requests, {sent} responses, {dup} duplicated, {started} "
            "executions started "
            f"({held} of them 'effect already holds'); list after the burst {list_s * 1000:.0f} ms"
        )
    finally:
        watch.close()


@pytest.mark.bench  # figures and ratios of a timing benchmark: not in CI (-m bench runs it)
@pytest.mark.slow
def test_bench_load_50000_transitions_bounded_and_flat(tmp_path):
    """50,000 foreign world steps (a third party's world/act) into a running skill server
    (scripts/bench_load.py): every one learned, RSS bounded, decision time flat (medians of 3
    blocks, so one noisy block on a shared machine is not a trend). ~25 s here."""
    out = tmp_path / "load.json"
    p = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "bench_load.py"),
            "--transitions",
            "50000",
            "--block",
            "5000",
            "--domain-id",
            str(domain_id()),
            "--drain-timeout",
            "60",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=360,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    print(p.stdout)
    rows = json.loads(out.read_text())["rows"]
    r = json.loads(out.read_text())["ratios"]
    assert [x["observed"] for x in rows] == [x["transitions"] for x in rows], (
        "the server did not learn them all"
    )
    assert r["rss_last_over_start"] < 1.3, (
        r
    )  # bounded: caps and reservoirs, no per-transition growth
    assert r["decision_last3_over_first3"] < 2.0, (
        r
    )  # flat (was 4.1x from 2.5k to 10k before the drain fix)
    # the skill with the most arms: a decision scores every arm (capped by max_arms) -> may grow a
    # little
    assert r["decision_biggest_last3_over_first3"] < 3.0, r
