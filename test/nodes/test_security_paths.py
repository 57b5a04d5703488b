"""Paths of parameters and of save/load requests stay in the allowed directories at every use; DDS
stays on loopback."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from mep_msgs_py import names

from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_confine_unit(tmp_path, monkeypatch):
    from mep_ros.core.errors import ConfigError
    from mep_ros.ros.process.paths import allowed_dirs, confine

    monkeypatch.chdir(tmp_path)
    (tmp_path / "ok").mkdir()
    allowed = allowed_dirs(str(tmp_path / "ok"))
    assert confine("ok/lib.json", allowed, "library_path") == tmp_path / "ok" / "lib.json"
    assert (
        confine(str(tmp_path / "ok" / "a" / ".." / "b.json"), allowed, "x")
        == tmp_path / "ok" / "b.json"
    )
    for bad in ("../../etc/x", "ok/../../x", "/etc/passwd", "ok/../elsewhere.json", "~/x.json"):
        with pytest.raises(ConfigError, match="outside the allowed directories"):
            confine(bad, allowed, "library_path")
    (tmp_path / "ok" / "link").symlink_to(
        "/etc"
    )  # a symlink out of the allowed directory: refused where it is met
    from mep_ros.core.errors import PathError
    from mep_ros.ros.process.paths import open_place

    with pytest.raises(
        PathError, match=r"library_path 'ok/link/x': 'link' is a symbolic link \(not followed\)"
    ):
        open_place("ok/link/x", allowed, "library_path")
    with pytest.raises(PathError, match=r"'link' is a symbolic link"):
        open_place("ok/link/x", allowed, "library_path", create=True)
    assert not Path("/etc/x").exists()
    # the default is the working directory only: not the world-writable temp folder
    assert allowed_dirs("") == [Path(os.getcwd()).resolve()]
    with pytest.raises(ConfigError, match="outside the allowed directories"):
        confine(
            os.path.join(__import__("tempfile").gettempdir(), "lib.json"),
            allowed_dirs(""),
            "library_path",
        )


def test_traversal_path_refused_by_the_node(procs):
    p = procs.start(
        "skill_server", library_path="../../../../../../etc/mep_x", allowed_dirs=str(procs.tmp)
    )
    p.wait(60)
    log = procs.log("skill_server")
    assert p.returncode == 1, log
    assert "library_path '../../../../../../etc/mep_x' is outside the allowed directories" in log, (
        log
    )
    assert "Traceback" not in log and not Path("/etc/mep_x").exists()


def test_save_and_load_paths_confined_at_every_use(procs):
    """Request paths outside allowed_dirs are refused; a folder swapped for a symlink after start is
    refused (never followed) at the next save and load; a refused foreign file's content is not
    echoed."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import LoadLibrary, SaveLibrary

    allowed = procs.tmp / "allowed"
    (allowed / "libs").mkdir(parents=True)
    outside = procs.tmp / "outside"
    outside.mkdir()
    (outside / "lib.json").write_text('{"format": "SECRET-CONTENT-42"}')
    procs.start("world_sim", world="mining", seed=1)
    procs.start(
        "skill_server",
        seed=1,
        library_path=str(allowed / "libs" / "lib.json"),
        allowed_dirs=str(allowed),
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = procs.caller()
    wait_server(c)

    def save(path: str) -> Reply:
        return c.call(
            SaveLibrary, names.SKILL_SERVER_SAVE, SaveLibrary.Request(path=path), timeout=30
        ).reply

    def load(path: str) -> Reply:
        return c.call(
            LoadLibrary, names.SKILL_SERVER_LOAD, LoadLibrary.Request(path=path), timeout=30
        ).reply

    assert save("").code == Reply.OK and (allowed / "libs" / "lib.json").exists()
    assert save(str(allowed / "libs" / "b.json")).code == Reply.OK
    assert load(str(allowed / "libs" / "b.json")).code == Reply.OK
    for bad in (
        str(outside / "x.json"),
        str(allowed / ".." / "outside" / "x.json"),
        "/etc/mep_x",
        "../../x.json",
    ):
        r = save(bad)
        assert r.code == Reply.BAD_REQUEST and "outside the allowed directories" in r.message, (
            bad,
            r,
        )
        r = load(bad)
        assert r.code == Reply.BAD_REQUEST and "outside the allowed directories" in r.message, (
            bad,
            r,
        )
    # the folder is replaced by a symlink out of the allowed directory after start
    shutil.rmtree(allowed / "libs")
    (allowed / "libs").symlink_to(outside)
    for r in (
        save(""),
        load(""),
        save(str(allowed / "libs" / "c.json")),
        load(str(allowed / "libs" / "lib.json")),
    ):
        assert (
            r.code == Reply.FILE_ERROR and "'libs' is a symbolic link (not followed)" in r.message
        ), r
        assert "SECRET-CONTENT-42" not in r.message
    assert sorted(p.name for p in outside.iterdir()) == ["lib.json"]  # nothing written outside
    assert (outside / "lib.json").read_text() == '{"format": "SECRET-CONTENT-42"}'
    # a hand-made file inside: refused naming the field (its value may be quoted: the file is
    # inside)
    (allowed / "bad.json").write_text('{"format": "other"}')
    r = load(str(allowed / "bad.json"))
    assert r.code == Reply.LIBRARY_ERROR and "format" in r.message, r


def test_orchestrator_children_on_loopback_with_own_domain(tmp_path, monkeypatch):
    from mep_ros.orchestrator import Options, Session

    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    o = Session(Options(out=str(tmp_path / "a"), domain_id=181))
    assert o.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and o.env["ROS_DOMAIN_ID"] == "181"
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    o2 = Session(Options(out=str(tmp_path / "b")))
    assert (
        o2.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
        and 0 <= int(o2.env["ROS_DOMAIN_ID"]) <= 232
    )
    assert any(
        f"allowed_dirs:={(tmp_path / 'b').resolve()}" in a
        for a in o2.node_commands()["skill_server"]
    )
    wide = Session(Options(out=str(tmp_path / "c"), discovery="SUBNET"))
    assert wide.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"  # only when asked (--subnet)
    # the real children's environment is checked in test_processes (read from /proc/<pid>/environ)
