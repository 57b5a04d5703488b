"""The package installs the colcon way: executables under lib/mep_ros, data under share/."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mep_ros.nodes import NODES

from .kit.paths import REPO

EXECUTABLES = [*NODES, "mep"]


def test_setup_py_installs_every_node():
    """setup.py keeps its own node list (it does not import the package at build time): the same as
    the package's."""
    m = re.search(r"^NODES = \[(.*?)\]", (REPO / "setup.py").read_text(), re.M)
    assert m and [x.strip().strip('"') for x in m.group(1).split(",")] == list(NODES)


def test_versions_agree():
    setup = (REPO / "setup.py").read_text()
    xml = (REPO / "package.xml").read_text()
    v_setup = re.search(r'VERSION = "([^"]+)"', setup).group(1)
    v_xml = re.search(r"<version>([^<]+)</version>", xml).group(1)
    assert v_setup == v_xml


def test_package_xml_declares_runtime_deps():
    xml = (REPO / "package.xml").read_text()
    assert '<package format="3">' in xml and "<build_type>ament_cmake</build_type>" in xml
    for dep in [
        "rclpy",
        "std_msgs",
        "std_srvs",
        "python3-numpy",
        "python3-sklearn",
        "python3-yaml",
        "rosidl_default_runtime",
        "python3-mcap-ros2-support-pip",
        "python3-rosbags-pip",
    ]:
        assert f"<exec_depend>{dep}</exec_depend>" in xml, dep
    # CMakeLists.txt builds the nested mep_msgs/: mep_ros needs what building it needs
    for tag, dep in [
        ("buildtool_depend", "ament_cmake"),
        ("buildtool_depend", "rosidl_default_generators"),
        ("depend", "builtin_interfaces"),
        ("depend", "action_msgs"),
    ]:
        assert f"<{tag}>{dep}</{tag}>" in xml, dep
    msgs = (REPO / "mep_msgs" / "package.xml").read_text()
    for dep in ["builtin_interfaces", "action_msgs"]:
        assert f"<depend>{dep}</depend>" in msgs and f"<depend>{dep}</depend>" in xml, dep


def test_setup_cfg_uses_underscored_keys():
    cfg = (REPO / "setup.cfg").read_text()
    assert "script_dir=$base/lib/mep_ros" in cfg and "install_scripts=$base/lib/mep_ros" in cfg
    assert "script-dir" not in cfg and "install-scripts" not in cfg


@pytest.mark.slow
def test_colcon_style_install(tmp_path):
    """`setup.py install --prefix P` (what CMakeLists.txt runs in a colcon build) gives the ros2 run
    layout."""
    prefix = tmp_path / "install"
    build = tmp_path / "build"
    site = (
        prefix
        / "lib"
        / f"python{sys.version_info.major}.{sys.version_info.minor}"
        / "site-packages"
    )
    env = dict(os.environ, PYTHONPATH=str(site))
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    r = subprocess.run(
        [
            sys.executable,
            "setup.py",
            "-q",
            "build",
            "--build-base",
            str(build),
            "install",
            "--prefix",
            str(prefix),
            "--single-version-externally-managed",
            "--record",
            str(tmp_path / "record.txt"),
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    for exe in EXECUTABLES:
        assert (prefix / "lib" / "mep_ros" / exe).is_file(), f"missing lib/mep_ros/{exe}"
    for init in sorted(
        (REPO / "mep_ros").rglob("__init__.py")
    ):  # every subpackage (mep_ros/client/ ...) installed
        assert (site / init.relative_to(REPO)).is_file(), f"missing {init.relative_to(REPO)}"
    share = prefix / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "mep_ros").is_file()
    assert (share / "mep_ros" / "package.xml").is_file()
    for w in ["mining", "mining_v2", "baking", "random"]:
        assert (share / "mep_ros" / "worlds" / f"{w}.yaml").is_file()
    # the installed world finder resolves share/ data when run from the prefix
    code = (
        "from mep_ros.core.world_file import resolve_world_path; import mep_ros; "
        "print(mep_ros.__file__); print(resolve_world_path('baking'))"
    )
    site = env["PYTHONPATH"]
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=dict(env, PYTHONPATH=site),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    mod_file, world_file = out.stdout.split()
    assert mod_file.startswith(str(prefix)), "imported the source tree, not the installed package"
    assert Path(world_file) == share / "mep_ros" / "worlds" / "baking.yaml"
