"""Saves and loads cannot be raced out of the allowed folders, never overwrite a recording, never
block on a FIFO."""

from __future__ import annotations

import os
import shutil
import threading
import time
from pathlib import Path

import pytest

from mep_msgs_py import names

from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]


class Swapper:
    """Swap ``folder`` between a real folder and a symlink to ``outside`` until stopped."""

    def __init__(self, folder: Path, outside: Path) -> None:
        self.folder, self.outside, self.parked = (
            folder,
            outside,
            folder.with_name(folder.name + ".parked"),
        )
        self.stop = threading.Event()
        self.swaps = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.stop.is_set():
            os.rename(self.folder, self.parked)
            self._retry(lambda: os.symlink(self.outside, self.folder))
            time.sleep(0.0005)
            os.unlink(self.folder)
            self._retry(lambda: os.rename(self.parked, self.folder))
            self.swaps += 1
            time.sleep(0.0005)

    def _retry(self, step) -> None:
        """``step``, again after removing a folder a saver made meanwhile where the swapped one was
        missing."""
        while True:
            try:
                return step()
            except OSError:
                shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self) -> Swapper:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join()


def _agent():
    from mep_ros.core.learner import MepAgent, MepConfig
    from mep_ros.core.port import WorldInterface
    from mep_ros.core.world_file import load_world

    return MepAgent(WorldInterface.of(load_world("mining")), MepConfig(), seed=1)


def test_racing_saves_in_process_stay_inside(tmp_path):
    """Four threads save 300 times through the path layer while a sub-folder is swapped: nothing
    outside."""
    from mep_ros.core.errors import PathError
    from mep_ros.core.learner import save_library
    from mep_ros.ros.process.paths import allowed_dirs, open_place

    allowed, outside = tmp_path / "allowed", tmp_path / "outside"
    (allowed / "libs").mkdir(parents=True)
    outside.mkdir()
    agent, roots = _agent(), allowed_dirs(str(allowed))
    outcomes: list[str] = []

    def saver(k: int) -> None:
        for i in range(75):
            try:
                with open_place(
                    str(allowed / "libs" / f"lib{k}.json"),
                    roots,
                    "library path",
                    create=True,
                    not_in_recording=True,
                ) as place:
                    save_library(agent, place)
                outcomes.append("ok")
            except PathError as e:
                assert str(allowed / "libs") in str(e) or "libs" in str(e), e
                outcomes.append("refused")

    with Swapper(allowed / "libs", outside) as sw:
        threads = [threading.Thread(target=saver, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert len(outcomes) == 300 and sw.swaps >= 2, (len(outcomes), sw.swaps)
    assert list(outside.iterdir()) == [], sorted(
        p.name for p in outside.iterdir()
    )  # not even a temp file
    assert "refused" in outcomes and "ok" in outcomes, outcomes.count("ok")


def test_300_racing_saves_through_the_node(procs):
    """F5: 300 skill_server/save calls while a sub-folder is swapped dir <-> symlink to outside:
    nothing is written outside and no reply is INTERNAL; refusals are FILE_ERROR naming the path."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import SaveLibrary

    allowed, outside = procs.tmp / "allowed", procs.tmp / "outside"
    (allowed / "libs").mkdir(parents=True)
    outside.mkdir()
    procs.start("world_sim", world="mining", seed=1)
    procs.start(
        "skill_server",
        seed=1,
        allowed_dirs=str(allowed),
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = procs.caller()
    wait_server(c)
    target = str(allowed / "libs" / "lib.json")
    codes: dict[int, int] = {}
    replies = []
    with Swapper(allowed / "libs", outside):
        for _ in range(300):
            r = c.call(
                SaveLibrary, names.SKILL_SERVER_SAVE, SaveLibrary.Request(path=target), timeout=30
            ).reply
            codes[r.code] = codes.get(r.code, 0) + 1
            replies.append(r)
    assert sorted(p.name for p in outside.iterdir()) == [], (
        codes
    )  # no library, no temp file outside
    assert Reply.INTERNAL not in codes, (
        codes,
        [r.message for r in replies if r.code == Reply.INTERNAL][:3],
    )
    assert set(codes) <= {Reply.OK, Reply.FILE_ERROR}, (
        codes,
        [r.message for r in replies if r.code][:3],
    )
    assert all(r.code == Reply.OK or "libs" in r.message for r in replies), [
        r.message for r in replies if r.code
    ][:3]
    assert codes.get(Reply.OK, 0) > 0 and sum(codes.values()) == 300, codes
    assert (allowed / "libs" / "lib.json").exists()


def test_save_never_overwrites_a_recording_or_a_foreign_file_and_load_refuses_odd_files(procs):
    """F6: save refuses a bag part, a file in a recording's folder and a non-library file; load
    refuses a FIFO, a folder and an oversized file at once (the server stays free: the next request
    is not BUSY)."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import ListSkills, LoadLibrary, SaveLibrary

    allowed = procs.tmp / "allowed"
    bag = allowed / "bags" / "run1"
    bag.mkdir(parents=True)
    (bag / "run1_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"x" * 1000)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (allowed / "notes.txt").write_text("my notes\n")
    os.mkfifo(allowed / "pipe.json")
    (allowed / "folder.json").mkdir()
    with open(allowed / "huge.json", "wb") as f:
        f.truncate(65 * 2**20)  # sparse: over the 64 MiB a library may have
    procs.start("world_sim", world="mining", seed=1)
    procs.start(
        "skill_server",
        seed=1,
        allowed_dirs=str(allowed),
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = procs.caller()
    wait_server(c)

    def save(path: Path):
        return c.call(
            SaveLibrary, names.SKILL_SERVER_SAVE, SaveLibrary.Request(path=str(path)), timeout=30
        ).reply

    def load(path: Path):
        return c.call(
            LoadLibrary, names.SKILL_SERVER_LOAD, LoadLibrary.Request(path=str(path)), timeout=30
        ).reply

    for target in (
        bag / "run1_0.mcap",
        bag / "lib.json",
        bag / "sub" / "lib.json",
        allowed / "notes.txt",
    ):
        r = save(target)
        assert r.code == Reply.FILE_ERROR and target.name in r.message, (target, r)
        assert "library path '" in r.message and "library library" not in r.message, (
            r
        )  # said once (issue 31)
    assert (bag / "run1_0.mcap").read_bytes().startswith(b"\x89MCAP0") and (
        allowed / "notes.txt"
    ).read_text() == "my notes\n"
    assert not (bag / "lib.json").exists() and not (bag / "sub").exists()
    for target, why in (
        (allowed / "pipe.json", "FIFO"),
        (allowed / "folder.json", "folder"),
        (allowed / "huge.json", "more than"),
    ):
        t0 = time.monotonic()
        r = load(target)
        assert (
            r.code in (Reply.FILE_ERROR, Reply.LIBRARY_ERROR)
            and why in r.message
            and target.name in r.message
        ), r
        assert "library path '" in r.message and "library library" not in r.message, r
        assert time.monotonic() - t0 < 10, r
        lst = c.call(ListSkills, names.SKILL_SERVER_LIST, ListSkills.Request(), timeout=30)
        assert not lst.list.busy, lst
    # a library is replaced, a new file is made
    assert save(allowed / "lib.json").code == Reply.OK
    assert save(allowed / "lib.json").code == Reply.OK
    assert load(allowed / "lib.json").code == Reply.OK
    shutil.rmtree(bag)


def test_a_symlink_above_the_allowed_folder_is_the_operators_choice(tmp_path):
    """A path through a symlink above the allowed folder is placed (resolved); below it, a symlink
    is refused."""
    from mep_ros.core.errors import ConfigError, PathError
    from mep_ros.ros.process.paths import allowed_dirs, open_place

    (tmp_path / "real" / "runs" / "sub").mkdir(parents=True)
    (tmp_path / "outside").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    (tmp_path / "real" / "runs" / "out").symlink_to(tmp_path / "outside")
    roots = allowed_dirs(str(tmp_path / "real" / "runs"))
    with open_place(
        str(tmp_path / "link" / "runs" / "sub" / "lib.json"), roots, "library path"
    ) as place:
        assert place.path == str(tmp_path / "real" / "runs" / "sub" / "lib.json")
    with pytest.raises(PathError, match="'out' is a symbolic link"):
        open_place(str(tmp_path / "real" / "runs" / "out" / "lib.json"), roots, "library path")
    with pytest.raises(ConfigError, match="outside the allowed directories"):
        open_place(str(tmp_path / "link" / "runs" / "out" / "lib.json"), roots, "library path")
