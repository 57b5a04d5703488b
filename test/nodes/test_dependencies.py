"""A node started without one of its Python modules exits 1 with one line naming it and its install
command.

Real processes: a ``sitecustomize`` on PYTHONPATH makes ``import <module>`` raise
ModuleNotFoundError, as when the module is not installed; the node is started as ``ros2 run`` starts
it (its module with ``--ros-args``).
"""

from __future__ import annotations

import subprocess

import pytest

from mep_ros.ros.process.requirements import NEEDS, refusal

from ..conftest import domain_id
from ..kit.procs import node_cmd, ros_env

pytestmark = pytest.mark.timeout(120)

#: a sitecustomize that hides one module (its name replaces MODULE)
HIDE = """import sys


class Hidden:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "MODULE":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, Hidden())
"""

CASES = [
    ("skill_server", "sklearn"),
    ("recorder", "mcap"),
    ("world_sim", "yaml"),
    ("goal_executor", "numpy"),
    ("robot_bridge", "rclpy"),
]


def test_every_node_lists_what_it_needs():
    assert set(NEEDS) == {"world_sim", "skill_server", "goal_executor", "recorder", "robot_bridge"}
    assert all(module in NEEDS[node] for node, module in CASES)


@pytest.mark.parametrize(("node", "module"), CASES)
def test_a_node_without_a_module_it_needs_exits_1_with_one_line(tmp_path, node, module):
    (tmp_path / "sitecustomize.py").write_text(HIDE.replace("MODULE", module))
    env = ros_env(domain_id())
    env["PYTHONPATH"] = f"{tmp_path}:{env['PYTHONPATH']}"
    r = subprocess.run(node_cmd(node, "/deps"), env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert r.stdout == ""
    assert r.stderr.splitlines() == [refusal(node, module)]
    assert f"missing Python module {module!r}" in r.stderr and "Traceback" not in r.stderr
    if module == "sklearn":
        assert r.stderr.strip() == (
            "skill_server: missing Python module 'sklearn': pip install scikit-learn "
            "(a colcon workspace: rosdep install --from-paths src --ignore-src -y)"
        )
