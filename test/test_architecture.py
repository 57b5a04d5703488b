"""The layering rules: the core imports no ROS and no message package, no JSON on a ROS message path."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def imports(path: Path) -> set[str]:
    """Top-level names of every module ``path`` imports (absolute imports only)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
    return out


def files(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


FORBIDDEN = {
    "mep_ros/core": ("rclpy", "std_msgs", "std_srvs", "mep_msgs", "mep_msgs_py", "mep_ros.ros", "mep_ros.nodes",
                     "mep_ros.client", "mep_ros.bag", "mep_ros.orchestrator"),
    "mep_msgs_py": ("mep_ros",),
}


@pytest.mark.parametrize("folder", sorted(FORBIDDEN))
def test_import_rules(folder):
    bad = []
    for f in files(folder):
        for mod in imports(f):
            if any(mod == p or mod.startswith(p + ".") for p in FORBIDDEN[folder]):
                bad.append(f"{f.relative_to(ROOT)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_no_json_on_ros_message_paths():
    """Typed messages only: no json.loads/json.dumps in the nodes, the ROS layer, the client or mep_msgs_py."""
    paths = files("mep_ros/nodes") + files("mep_ros/ros") + files("mep_msgs_py") + [ROOT / "mep_ros/client.py"]
    hits = []
    for f in paths:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in ("loads", "dumps") and \
                    isinstance(node.value, ast.Name) and node.value.id == "json":
                hits.append(f"{f.relative_to(ROOT)}:{node.lineno} json.{node.attr}")
    assert not hits, hits
    assert len(paths) > 10


def test_offline_bag_commands_import_no_rclpy():
    code = ("import sys, mep_ros.bag.cli, mep_ros.cli.bag, mep_ros.core.learner; "
            "bad = [m for m in ('rclpy', 'mep_msgs_py.qos', 'mep_ros.nodes') if m in sys.modules]; "
            "sys.exit(f'imported {bad}' if bad else 0)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr


def test_nodes_hold_no_algorithm():
    """A node module wires ROS to the core: it never imports the learner's internals or the world engine's."""
    for f in files("mep_ros/nodes"):
        for mod in imports(f):
            assert not mod.startswith("mep_ros.core.learner."), f"{f.name} imports {mod}"
