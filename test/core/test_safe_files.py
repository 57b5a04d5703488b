"""The race-free file layer: no symlink followed at any component, odd files refused without
blocking, cancellable reads."""

from __future__ import annotations

import os
import threading

import pytest

from mep_ros.core.errors import CancelledError, PathError
from mep_ros.core.safe_files import open_dir, open_root, read_regular, write_atomic


def test_an_opened_folder_keeps_writes_inside_when_its_path_is_swapped(tmp_path):
    (tmp_path / "a" / "libs").mkdir(parents=True)
    (tmp_path / "out").mkdir()
    root = open_root(str(tmp_path / "a"))
    fd = open_dir(root, ["libs"], "x")
    os.rename(
        tmp_path / "a" / "libs", tmp_path / "a" / "parked"
    )  # the path now names a symlink to outside
    (tmp_path / "a" / "libs").symlink_to(tmp_path / "out")
    write_atomic(fd, "lib.json", b"{}", "x")
    assert (tmp_path / "a" / "parked" / "lib.json").read_bytes() == b"{}" and list(
        (tmp_path / "out").iterdir()
    ) == []
    with pytest.raises(PathError, match=r"'libs' is a symbolic link \(not followed\)"):
        open_dir(root, ["libs"], "x")
    with pytest.raises(PathError, match="a/libs' is a symbolic link"):
        open_root(str(tmp_path / "a" / "libs"))
    os.close(fd)
    os.close(root)


def test_odd_files_are_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "dir").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "dir")
    (tmp_path / "big").write_bytes(b"x" * 1000)
    fd = open_root(str(tmp_path))
    dev = open_root("/dev")
    try:
        for name, why in (
            ("fifo", "a FIFO"),
            ("dir", "a folder"),
            ("link", "symbolic link"),
            ("big", "1000 bytes"),
        ):
            with pytest.raises(PathError, match=why):
                read_regular(fd, name, 100, name)
        with pytest.raises(PathError, match="a character device"):
            read_regular(dev, "zero", 100, "/dev/zero")
        assert read_regular(fd, "big", 1000, "big") == b"x" * 1000
        assert read_regular(fd, "big", 1000, "big", prefix=10) == b"x" * 10
    finally:
        os.close(fd)
        os.close(dev)


def test_a_read_is_cancelled_between_chunks(tmp_path, monkeypatch):
    from mep_ros.core import safe_files

    monkeypatch.setattr(safe_files, "CHUNK", 1024)
    (tmp_path / "f").write_bytes(os.urandom(64 * 1024))
    fd = open_root(str(tmp_path))
    stop, calls = threading.Event(), []

    def cancelled() -> bool:
        calls.append(1)
        if len(calls) == 3:
            stop.set()
        return stop.is_set()

    try:
        with pytest.raises(CancelledError, match="reading cancelled"):
            read_regular(fd, "f", 1 << 20, "f", cancelled=cancelled)
        assert len(calls) == 3
    finally:
        os.close(fd)


def test_the_path_forms_of_the_atomic_write_leave_the_old_file_or_the_new_one(tmp_path):
    from mep_ros.core.safe_files import atomic_file, atomic_write, atomic_write_all

    target = tmp_path / "r.json"
    atomic_write(target, "old")
    with pytest.raises(RuntimeError), atomic_file(target) as f:
        f.write("half")
        raise RuntimeError("the writer failed")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r.json"]
    with atomic_file(target, newline="") as f:
        f.write("new\r\n")
    assert target.read_bytes() == b"new\r\n"
    written = atomic_write_all({tmp_path / "d" / "a.txt": "a", tmp_path / "d" / "b.txt": "b"})
    assert [p.read_text() for p in written] == ["a", "b"]
    with pytest.raises(OSError):
        atomic_write_all({tmp_path / "d" / "a.txt": "A", tmp_path / "d" / "b.txt" / "x": "B"})
    assert (tmp_path / "d" / "a.txt").read_text() == "a" and sorted(os.listdir(tmp_path / "d")) == [
        "a.txt",
        "b.txt",
    ]
