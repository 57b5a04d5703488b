"""Persistence of the skill library with real processes: atomic saves, kill -9, restart, bad files.

``kill -9`` of the skill server at random moments during training (3 trials in the fast tier,
20 in the slow tier): the library on disk always loads, never goes back behind a save already
seen on disk, and a restarted server continues from it (its training starts at the saved
``total_steps`` and ends with more steps and at least as many arms).
"""

from __future__ import annotations

import json
import random
import threading
import time
from pathlib import Path

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import Cancel, LoadLibrary, SaveLibrary, Train
from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError, LibraryError
from mep_ros.core.learner.library_files import load_library, read_library_json
from mep_ros.core.port import WorldInterface
from mep_ros.core.world_file import load_world

from ..conftest import wait_until
from ..kit.calls import act, skill_list, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(600)]

MINING = WorldInterface.of(load_world("mining"))


def n_arms(d: dict) -> int:
    return sum(len(s["arms"]) for s in d["skills"])


def arm_stats(d: dict) -> dict[tuple, tuple[int, int]]:
    return {
        (s["skill"], tuple(a["elements"])): (a["n_t"], a["n_s"])
        for s in d["skills"]
        for a in s["arms"]
    }


class Watcher(threading.Thread):
    """Reads the library file whenever it changes; remembers the largest total_steps seen on
    disk."""

    def __init__(self, path: Path) -> None:
        super().__init__(daemon=True)
        self.path, self.stop, self.max_steps, self.versions, self.bad = (
            path,
            threading.Event(),
            -1,
            0,
            [],
        )
        self.last_key = None

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                st = self.path.stat()
                key = (st.st_ino, st.st_mtime_ns, st.st_size)
                if key != self.last_key:
                    d = read_library_json(self.path)  # must always be a complete document
                    self.last_key = key
                    self.versions += 1
                    self.max_steps = max(self.max_steps, d["total_steps"])
            except FileNotFoundError:
                pass
            except LibraryError as e:  # a half-written file visible under the real name
                self.bad.append(str(e))
            time.sleep(0.01)


def start_server(procs, lib: Path, **extra):
    params = dict(
        seed=3,
        library_path=str(lib),
        train_steps=1_000_000,
        autosave_observations=150,
        autosave_period=0.4,
        world_timeout=30.0,
    )
    params.update(extra)
    return procs.start("skill_server", **params)


def train_in_background(c, proc) -> dict:
    out: dict = {}

    def go() -> None:
        try:
            out["r"] = c.call(
                Train, names.SKILL_SERVER_TRAIN, timeout=120, cancel=lambda: proc.poll() is not None
            )
        except CommunicationError as e:
            out["err"] = str(e)

    th = threading.Thread(target=go, daemon=True)
    th.start()
    out["thread"] = th
    return out


def crash_trials(procs, tmp_path: Path, trials: int, seed: int) -> list[dict]:
    rng = random.Random(seed)
    lib = tmp_path / "lib" / "library.json"
    procs.start("world_sim", world="mining", seed=3)
    records = []
    prev: dict | None = None
    for trial in range(trials):
        proc = start_server(procs, lib)
        c = procs.caller()
        wait_server(c)
        w = Watcher(lib)
        w.start()
        job = train_in_background(c, proc)
        # a library on disk (the first trial: its training's first autosave, by period), then a
        # random moment of the training (or of a save): the restart has a save to continue from
        wait_until(lambda: w.versions >= 1, 60, what="a library on disk")
        time.sleep(rng.uniform(0.0, 2.2))
        procs.kill9("skill_server")
        job["thread"].join(20)
        w.stop.set()
        w.join(5)
        assert not w.bad, w.bad
        rec = {"trial": trial, "versions_seen": w.versions}
        if lib.exists():
            d = read_library_json(lib)
            agent = load_library(lib, MINING)  # always loads, completely
            assert agent.total_steps == d["total_steps"]
            assert d["total_steps"] >= w.max_steps  # never behind a save already completed
            if prev is not None:  # continued from the previous trial's save, lost nothing of it
                assert d["total_steps"] >= prev["total_steps"]
                # every skill's counters kept (an arm's own n_t may restart: mep_plus retires arms
                # and re-admits condition-built ones with fresh statistics while it trains)
                attempts = {sk["skill"]: sk["attempts"] for sk in d["skills"]}
                for sk in prev["skills"]:
                    assert attempts.get(sk["skill"], 0) >= sk["attempts"], (
                        sk["skill"],
                        sk["attempts"],
                    )
                assert n_arms(d) >= 0.8 * n_arms(prev)  # arm caps may retire some, never wipe them
            rec.update(total_steps=d["total_steps"], arms=n_arms(d))
            prev = d
        records.append(rec)
        c.close()
        procs.callers.remove(c)
    stray = list(lib.parent.glob(".*.tmp"))
    assert len(stray) <= 1, stray  # a kill during a save leaves at most the one in flight
    # restarted, the server continues from the last save
    assert prev is not None, records
    proc = start_server(procs, lib, train_steps=300)
    c = procs.caller()
    wait_server(c)
    rep = c.call(Train, names.SKILL_SERVER_TRAIN, timeout=120)
    assert rep.reply.code == Reply.OK, rep.reply
    assert rep.report.total_steps - rep.report.steps == prev["total_steps"], (
        rep.report,
        prev["total_steps"],
    )
    m = c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30)
    assert m.reply.code == Reply.OK, m.reply
    d = read_library_json(lib)
    assert d["total_steps"] == prev["total_steps"] + 300 and n_arms(d) >= n_arms(prev)
    assert procs.stop("skill_server") == 0
    return records


def test_kill9_during_training_fast(procs, tmp_path):
    recs = crash_trials(procs, tmp_path, 3, seed=1)
    print("crash trials:", json.dumps(recs))


@pytest.mark.slow
@pytest.mark.long
def test_kill9_during_training_20_trials(procs, tmp_path):
    recs = crash_trials(procs, tmp_path, 20, seed=2)
    print("crash trials:", json.dumps(recs))
    assert sum(1 for r in recs if "total_steps" in r) >= 19


def test_save_on_request_period_observations_and_shutdown(procs, tmp_path):
    """save service; autosave after M observations (others' transitions); by period; on SIGINT; load
    at start."""
    lib = tmp_path / "a.json"
    procs.start("world_sim", world="mining", seed=1)
    procs.start(
        "skill_server", seed=1, library_path=str(lib), autosave_observations=40, autosave_period=0.0
    )
    c = procs.caller()
    wait_server(c)
    assert not lib.exists()  # nothing learned yet, nothing saved
    for i in range(45):  # foreign transitions: the server observes them
        assert act(c, "get_wood" if i % 2 else "get_stone").reply.code == Reply.OK
    wait_until(lib.exists, 10, what="autosave after 40 observations")
    first = read_library_json(lib)
    assert sum(n for n, _ in arm_stats(first).values()) > 0  # others' transitions were learned from
    m = c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30)
    assert m.reply.code == Reply.OK and m.path == str(lib), m
    saved = read_library_json(lib)
    n = skill_list(c).observations
    for i in range(10):
        act(c, "get_wood")
    wait_until(lambda: skill_list(c).observations >= n + 10, 10, what="10 more observations")
    time.sleep(1.0)  # the absence of a save: nothing to wait for (4 housekeeping ticks)
    assert read_library_json(lib) == saved  # 10 < M new observations, no period: not saved yet
    assert procs.stop("skill_server") == 0  # clean shutdown saves
    after = read_library_json(lib)
    assert after != saved and after["recent_states"] != saved["recent_states"]
    # period-based autosave (observations off) during training, then loaded at start
    lib2 = tmp_path / "b.json"
    proc = procs.start(
        "skill_server",
        name="s2",
        seed=1,
        library_path=str(lib2),
        autosave_observations=0,
        autosave_period=0.3,
        train_steps=100000,
    )
    c2 = procs.caller()
    wait_server(c2)
    job = train_in_background(c2, proc)
    wait_until(lib2.exists, 15, what="autosave by period during training")
    assert (
        procs.caller().call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5).cancelled == "train"
    )  # (c2 is busy)
    job["thread"].join(30)
    assert not job["thread"].is_alive() and job["r"].report.cancelled, job
    assert procs.stop("s2") == 0
    saved = read_library_json(lib2)["total_steps"]
    proc = procs.start("skill_server", name="s3", seed=1, library_path=str(lib2), train_steps=10)
    c3 = procs.caller()
    wait_server(c3)
    rep = c3.call(Train, names.SKILL_SERVER_TRAIN, timeout=60)
    assert (
        rep.reply.code == Reply.OK and rep.report.total_steps - rep.report.steps == saved
    )  # loaded at start
    assert "loaded library" in procs.log("s3")


def _bad_files(good: dict) -> dict[str, tuple[str, str]]:
    text = json.dumps(good)
    other_world = json.loads(text)
    other_world["world"]["name"] = "baking"
    other_version = dict(good, version=99)
    edited = json.loads(text)
    edited["skills"][0]["arms"][0]["n_t"] = "lots"
    return {
        "truncated": (text[: len(text) // 2], "not valid JSON"),
        "edited": (json.dumps(edited), "n_t"),
        "version": (json.dumps(other_version), "version"),
        "world": (json.dumps(other_world), "world"),
        "code": ('{"format": "!!python/object/apply:os.system [\\"touch /tmp/pwn\\"]"}', "format"),
    }


def test_bad_library_refused_by_load_service_and_at_start(procs, tmp_path):
    lib = tmp_path / "lib.json"
    procs.start("world_sim", world="mining", seed=2)
    procs.start(
        "skill_server",
        seed=2,
        library_path=str(lib),
        train_steps=200,
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = procs.caller()
    wait_server(c)
    assert c.call(Train, names.SKILL_SERVER_TRAIN, timeout=60).reply.code == Reply.OK
    assert c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30).reply.code == Reply.OK
    good = read_library_json(lib)
    skills = list(skill_list(c).skills)
    for kind, (content, word) in _bad_files(good).items():
        lib.write_text(content)
        m = c.call(LoadLibrary, names.SKILL_SERVER_LOAD, timeout=30).reply
        assert m.code == Reply.LIBRARY_ERROR, (kind, m)
        assert word in m.message and "Traceback" not in m.message, (kind, m.message)
        assert list(skill_list(c).skills) == skills, kind  # still serving, library unchanged
    assert not Path("/tmp/pwn").exists()
    # the last file ("code") is not a library (another format field): a save never overwrites it
    # (issue 19, F6)
    m = c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30).reply
    assert m.code == Reply.FILE_ERROR and "not a mep_ros skill library" in m.message, m
    # a damaged library is one: the server kept its in-memory library, saving writes the good one
    # back, and it loads
    lib.write_text(_bad_files(good)["truncated"][0])
    assert c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30).reply.code == Reply.OK
    assert read_library_json(lib)["total_steps"] == good["total_steps"]
    m = c.call(LoadLibrary, names.SKILL_SERVER_LOAD, timeout=30)
    assert m.reply.code == Reply.OK and m.skills == len(skills), m
    # a bad file at start: the node refuses to start, naming the problem
    lib.write_text(_bad_files(good)["version"][0])
    p = procs.start(
        "skill_server", name="bad", seed=2, library_path=str(lib), allowed_dirs=str(tmp_path)
    )
    p.wait(30)
    assert p.returncode != 0 and "version" in procs.log("bad"), procs.log("bad")
