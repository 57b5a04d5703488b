"""Paths from parameters cannot leave the configured directories; DDS stays on loopback by default.

(The services take no paths: Trigger requests are empty, so save/load go to ``library_path`` only.)"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]


def test_confine_unit(tmp_path, monkeypatch):
    from mep_ros.core.errors import ConfigError
    from mep_ros.nodes._common import allowed_dirs, confine

    monkeypatch.chdir(tmp_path)
    (tmp_path / "ok").mkdir()
    allowed = allowed_dirs(str(tmp_path / "ok"))
    assert confine("ok/lib.json", allowed, "library_path") == tmp_path / "ok" / "lib.json"
    assert confine(str(tmp_path / "ok" / "a" / ".." / "b.json"), allowed, "x") == tmp_path / "ok" / "b.json"
    for bad in ("../../etc/x", "ok/../../x", "/etc/passwd", "ok/../elsewhere.json", "~/x.json"):
        with pytest.raises(ConfigError, match="outside the allowed directories"):
            confine(bad, allowed, "library_path")
    (tmp_path / "ok" / "link").symlink_to("/etc")  # a symlink out of the allowed directory
    with pytest.raises(ConfigError, match="resolves to /etc/x"):
        confine("ok/link/x", allowed, "library_path")
    assert allowed_dirs("") == [Path(os.getcwd()).resolve(), Path(__import__("tempfile").gettempdir()).resolve()]


@pytest.mark.parametrize("node,param", [("skill_server", "library_path"), ("recorder", "bag_path")])
def test_traversal_path_refused_by_the_node(procs, node, param):
    p = procs.start(node, **{param: "../../../../../../etc/mep_x", "allowed_dirs": str(procs.tmp)})
    p.wait(30)
    log = procs.log(node)
    assert p.returncode == 1, log
    assert f"{param} '../../../../../../etc/mep_x' resolves to /etc/mep_x, outside the allowed directories" in log
    assert "Traceback" not in log and not Path("/etc/mep_x").exists()


def test_orchestrator_children_on_loopback_with_own_domain(tmp_path, monkeypatch):
    from mep_ros.orchestrator import Options, Orchestrator

    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    o = Orchestrator(Options(out=str(tmp_path / "a"), domain_id=71))
    assert o.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and o.env["ROS_DOMAIN_ID"] == "71"
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    o2 = Orchestrator(Options(out=str(tmp_path / "b")))
    assert o2.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and 10 <= int(o2.env["ROS_DOMAIN_ID"]) <= 99
    assert any(f"allowed_dirs:={(tmp_path / 'b').resolve()}" in a for a in o2._cmd("skill_server"))
    wide = Orchestrator(Options(out=str(tmp_path / "c"), discovery="SUBNET"))
    assert wide.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"  # only when asked (--subnet)
    # the real children's environment is checked in test_processes (read from /proc/<pid>/environ)
