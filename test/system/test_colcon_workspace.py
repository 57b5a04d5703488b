"""A ROS user's colcon workspace, as README and docs/ros.md give it: clone into src/, build, source,
run.

Done here with colcon from the package index (colcon-core, colcon-ros, colcon-cmake, ...: the dev
extra) over this venv's ROS wheels. Stand-ins, because the ros2 CLI is not on the package index:
- `source /opt/ros/jazzy/setup.bash`: AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH are this venv
  (its ROS wheels), LD_LIBRARY_PATH its library folders, PATH has its colcon and cmake.
- `git clone <this repository> src/mep_ros`: the checkout's files (tracked and not ignored) copied.
- `ros2 interface list` / `ros2 interface show`: the ament index (`rosidl_interfaces` resource and
  share/mep_msgs) read with ament_index_python, which is what those commands read.
- `ros2 run mep_ros <node>`: `<prefix of mep_ros>/lib/mep_ros/<node>` started, the file ros2 run
  execs.
- `ros2 service call` / `ros2 action send_goal --feedback`: a client script with rclpy in the
  sourced environment (the colcon-built mep_msgs types), the same requests.
A recorder of the venv install (the venv's own mep_msgs build, not the workspace's) records the
run; the bag then reads with the colcon-built types and back (the same messages), same type hashes.
"""

from __future__ import annotations

import json
import os
import re
import resource
import shutil
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest
import yaml

from mep_ros.nodes import NODES

from ..conftest import domain_id
from ..kit.paths import REPO
from ..kit.procs import Proc

# The long tier: a colcon build of every rosidl generator (C++ too) takes minutes of CPU.
pytestmark = [pytest.mark.slow, pytest.mark.long, pytest.mark.ros, pytest.mark.timeout(1800)]

VENV = Path(sys.prefix)
# The README's workspace lines, run as written (test_workspace_lines.py keeps them in step).
CLONE_LINE = "mkdir -p ~/ws/src && cd ~/ws/src && git clone <this repository> mep_ros && cd ~/ws"
# Stood in for, not run: rosdep's database is not reachable from here; the venv holds what its keys
# name.
ROSDEP_LINE = "rosdep install --from-paths src --ignore-src -y"
BUILD_LINES = ["colcon build", "colcon build --packages-up-to mep_ros"]
SOURCE_LINE = "source install/setup.bash"
NS = f"/mep_ws{uuid.uuid4().hex[:6]}"
DOMAIN = str(domain_id())


def venv_env() -> dict[str, str]:
    """The environment of the venv install (scripts/run): its python finds its own libraries."""
    e = {
        k: v
        for k, v in os.environ.items()
        if k
        not in (
            "PYTHONPATH",
            "COLCON_PREFIX_PATH",
            "AMENT_PREFIX_PATH",
            "CMAKE_PREFIX_PATH",
            "LD_LIBRARY_PATH",
            "_ROS_WHEELS_BOOTSTRAP_COMPLETE",
        )
    }
    e.update(
        PATH=f"{VENV / 'bin'}{os.pathsep}{e.get('PATH', '')}",
        VIRTUAL_ENV=str(VENV),
        ROS_DOMAIN_ID=DOMAIN,
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    return e


def underlay_env() -> dict[str, str]:
    """The environment after `source /opt/ros/jazzy/setup.bash`: this venv is the Jazzy install.

    Its library folders are set here, in a fixed order, as Jazzy's setup sets /opt/ros/jazzy/lib,
    and the wheels' bootstrap is told it is done: it would put them in LD_LIBRARY_PATH in a random
    order (through a set), in front of the workspace's lib/ about every other start, and the venv's
    own libmep_msgs__*.so would then shadow the workspace's.
    """
    e = venv_env()
    site = (
        VENV / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    )
    libs = [str(VENV / "lib"), *sorted(str(d) for d in site.glob("ros_*.libs") if d.is_dir())]
    e.update(
        AMENT_PREFIX_PATH=str(VENV),
        CMAKE_PREFIX_PATH=str(VENV),
        LD_LIBRARY_PATH=os.pathsep.join(libs),
        _ROS_WHEELS_BOOTSTRAP_COMPLETE="1",
    )
    return e


def copy_checkout(dst: Path) -> None:
    """`git clone` of the working tree as it is: every tracked or new, not ignored, file."""
    out = subprocess.run(
        ["git", "-C", str(REPO), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        capture_output=True,
        check=True,
    ).stdout
    for rel in filter(None, out.decode().split("\0")):
        src = REPO / rel
        if src.is_file():  # a file deleted in the working tree is listed but gone
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)


def sourced(ws: Path) -> dict[str, str]:
    """The environment after the README's `source install/setup.bash`, read back from bash."""
    r = subprocess.run(
        ["bash", "-c", f"{SOURCE_LINE} && env -0"],
        cwd=ws,
        env=underlay_env(),
        capture_output=True,
        check=True,
        timeout=60,
    )
    return dict(kv.split("=", 1) for kv in r.stdout.decode().split("\0") if "=" in kv)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    copy_checkout(ws / "src" / "mep_ros")
    seconds = {}
    for line in BUILD_LINES:
        t0, c0 = time.monotonic(), resource.getrusage(resource.RUSAGE_CHILDREN)
        r = subprocess.run(
            ["bash", "-c", line],
            cwd=ws,
            env=underlay_env(),
            capture_output=True,
            text=True,
            timeout=1200,
        )
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        seconds[line] = {
            "wall_s": round(time.monotonic() - t0, 1),
            "cpu_s": round(c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime, 1),
        }
        assert r.returncode == 0, (
            f"{line}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        )
    print(
        f"\n[colcon workspace] {json.dumps(seconds)}, load {os.getloadavg()[0]:.1f}",
        file=sys.stderr,
    )
    return ws, sourced(ws)


def py(env: dict[str, str], code: str, timeout: float = 120) -> str:
    """Run ``code`` with the venv's python in ``env``; its stdout (fails with its stderr)."""
    r = subprocess.run(
        [str(VENV / "bin" / "python"), "-c", textwrap.dedent(code)],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=env.get("HOME", "/"),
    )
    assert r.returncode == 0, r.stderr[-4000:]
    return r.stdout


def test_colcon_build_installs_both_packages_and_every_interface(workspace):
    """`ros2 interface list | grep mep_msgs`, `ros2 interface show`, `ros2 pkg executables
    mep_ros`."""
    ws, env = workspace
    out = json.loads(
        py(
            env,
            """
        import json
        from ament_index_python.packages import (
            get_package_prefix, get_package_share_directory, get_resource,
        )
        content, _ = get_resource("rosidl_interfaces", "mep_msgs")
        print(json.dumps({"msgs": get_package_prefix("mep_msgs"),
                          "ros": get_package_prefix("mep_ros"),
                          "share": get_package_share_directory("mep_msgs"),
                          "index": content.split()}))
    """,
        )
    )
    install = ws / "install" / "mep_ros"
    assert (
        Path(out["msgs"]) == install and Path(out["ros"]) == install
    )  # the workspace's, not the venv's
    src = ws / "src" / "mep_ros" / "mep_msgs"
    want = sorted(
        f"{kind}/{p.name}"
        for kind in ("msg", "srv", "action")
        for p in (src / kind).glob(f"*.{kind}")
    )
    assert len(want) >= 36
    assert sorted(i for i in out["index"] if not i.endswith(".idl")) == want
    share = Path(out["share"])
    for rel in want:  # what `ros2 interface show mep_msgs/<rel>` prints
        assert (share / rel).read_text() == (src / rel).read_text(), rel
    for exe in [*NODES, "mep"]:
        assert os.access(install / "lib" / "mep_ros" / exe, os.X_OK), exe


def mapped_mep_msgs_libraries(pid: int) -> set[str]:
    maps = Path(f"/proc/{pid}/maps").read_text()
    return set(re.findall(r"(/\S*libmep_msgs__\S+\.so)", maps))


#: the client run in the sourced workspace (a ROS user's ros2 calls, as rclpy calls)
CLIENT = Path(__file__).with_name("workspace_client.py")


@pytest.fixture(scope="module")
def served(workspace, tmp_path_factory):
    """world_sim and skill_server as `ros2 run` starts them, the venv's recorder, a client's
    calls."""
    ws, env = workspace
    tmp = tmp_path_factory.mktemp("served")
    env = dict(env, ROS_DOMAIN_ID=DOMAIN, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    prefix = Path(
        py(
            env,
            "from ament_index_python.packages import get_package_prefix as p; print(p('mep_ros'))",
        ).strip()
    )
    ros_args = ["--ros-args", "-r", f"__ns:={NS}"]
    node_env = dict(
        env, PYTHONFAULTHANDLER="1"
    )  # a crash at exit leaves its Python stack in the log
    procs = {
        "world_sim": Proc(
            [str(prefix / "lib/mep_ros/world_sim"), *ros_args, "-p", "world:=mining"],
            node_env,
            tmp / "world_sim.log",
        ),
        "skill_server": Proc(
            [str(prefix / "lib/mep_ros/skill_server"), *ros_args],
            node_env,
            tmp / "skill_server.log",
        ),
    }
    # The venv install (scripts/run's), not the workspace: its own mep_msgs build, no workspace
    # sourced.
    bag = tmp / "bag"
    procs["recorder"] = Proc(
        [
            str(VENV / "bin" / "python"),
            "-m",
            "mep_ros.nodes.recorder",
            *ros_args,
            "-p",
            f"bag_path:={bag}",
            "-p",
            f"allowed_dirs:={tmp}",
        ],
        venv_env(),
        tmp / "recorder.log",
    )
    try:
        r = subprocess.run(
            [str(VENV / "bin" / "python"), str(CLIENT), NS],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        logs = "\n".join(f"--- {n}\n{p.text()[-2000:]}" for n, p in procs.items())
        assert r.returncode == 0, r.stderr[-4000:] + logs
        client = json.loads(r.stdout.strip().splitlines()[-1])
        libs = {
            n: mapped_mep_msgs_libraries(p.p.pid) for n, p in procs.items() if p.p.poll() is None
        }
    finally:
        codes = {n: p.stop(30) for n, p in reversed(list(procs.items()))}
    return {
        "ws": ws,
        "env": env,
        "client": client,
        "libs": libs,
        "codes": codes,
        "bag": bag,
        "logs": {n: p.text() for n, p in procs.items()},
    }


def test_installed_nodes_answer_a_typed_service_and_the_execute_skill_action(served):
    c = served["client"]
    assert c["reset"] == 0 and c["train"] == 0 and c["trained"] == 300
    assert "wood_to_1" in c["skills"] and len(c["skills"]) == 22
    assert c["accepted"] and c["skill"] == "wood_to_1" and c["budget"] == 30
    fb = c["feedback"]  # at most every feedback_period (50 ms), the last step's always
    assert 1 <= c["steps"] <= 30 and fb and fb == sorted(set(fb)) and fb[-1] == c["steps"]
    assert c["status"] == (
        4 if c["success"] else 6
    )  # GoalStatus SUCCEEDED / ABORTED, as send_goal prints
    assert c["code"] == (0 if c["success"] else 10)  # Reply.OK / Reply.FAILED


def test_the_workspace_types_are_the_ones_loaded(served):
    """The colcon-built mep_msgs (Python module and C type support) is what the client and the nodes
    use."""
    install = str(served["ws"] / "install" / "mep_ros")
    c = served["client"]
    assert c["module"].startswith(install), c["module"]
    assert c["libs"] and all(lib.startswith(install) for lib in c["libs"]), c["libs"]
    for n in ("world_sim", "skill_server"):
        libs = served["libs"][n]
        assert libs and all(lib.startswith(install) for lib in libs), (n, libs)
    assert served["libs"]["recorder"] and not any(
        lib.startswith(install) for lib in served["libs"]["recorder"]
    )


def test_nodes_stop_cleanly_on_ctrl_c(served):
    assert served["codes"] == {"recorder": 0, "skill_server": 0, "world_sim": 0}, served["logs"]


def test_a_bag_of_the_venv_install_reads_with_the_workspace_types_and_back(served):
    """Every message of the venv recorder's bag decodes with the colcon-built classes and encodes
    back to a message the bag's own schemas (rosbags) read as the same; the type hashes of both
    builds (and the bag's) are the same. Bytes are compared after one canonical encoding (rosbags'):
    DDS writers leave alignment padding of their own, so the recorded bytes and rclpy's differ there
    (action_msgs too)."""
    ws, env, bag = served["ws"], served["env"], served["bag"]
    out = json.loads(
        py(
            env,
            f"""
        import json
        from rclpy.serialization import deserialize_message, serialize_message
        from mep_ros.bag.reader import Bag
        from mep_ros.bag.types import message_class
        n, same, ours = 0, 0, 0
        with Bag({str(bag)!r}) as b:
            ts = b.typestore

            def canonical(data, msgtype):
                name = msgtype if msgtype in ts.fielddefs else msgtype.replace("/srv/", "/srv/msg/")
                return bytes(ts.serialize_cdr(ts.deserialize_cdr(data, name), name))

            for topic, msgtype, _t, raw in b.messages():
                cls = message_class(msgtype)
                assert cls.__module__.startswith("mep_msgs") is msgtype.startswith("mep_msgs/"), cls
                back = serialize_message(deserialize_message(bytes(raw), cls))
                n += 1
                ours += msgtype.startswith("mep_msgs/")
                same += canonical(back, msgtype) == canonical(bytes(raw), msgtype)
        print(json.dumps({{"n": n, "same": same, "mep_msgs": ours}}))
    """,
            timeout=300,
        )
    )
    assert out["mep_msgs"] > 300 and out["same"] == out["n"], out
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    mep_topics = {
        m["topic_metadata"]["name"]: (
            m["topic_metadata"]["type"],
            m["topic_metadata"].get("type_description_hash", ""),
        )
        for m in meta["topics_with_message_count"]
        if m["topic_metadata"]["type"].startswith("mep_msgs/")
    }
    assert f"{NS}/world/transitions" in mep_topics and f"{NS}/skill_server/library" in mep_topics

    def hashes(share: Path) -> dict[str, str]:
        return {
            f"mep_msgs/{p.parent.name}/{p.stem}": json.loads(p.read_text())["type_hashes"][0][
                "hash_string"
            ]
            for p in share.glob("*/*.json")
        }

    venv_h = hashes(VENV / "share" / "mep_msgs")
    ws_h = hashes(ws / "install" / "mep_ros" / "share" / "mep_msgs")
    assert len(ws_h) >= 36 and ws_h == venv_h
    for topic, (msgtype, recorded) in mep_topics.items():
        if (
            msgtype in ws_h and recorded
        ):  # the hash the publishers offered, recorded in metadata.yaml
            assert recorded == ws_h[msgtype], topic
    assert any(recorded for _, recorded in mep_topics.values())
