"""Every node started directly with a ROS_DOMAIN_ID out of 0..232 (or not an integer) exits 2 with
one line."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from mep_ros.nodes import NODES

from ..kit.paths import REPO

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]


@pytest.mark.parametrize("node", NODES)
def test_node_refuses_a_domain_id_out_of_range(node, tmp_path):
    for bad in ("233", "1000", "abc", "-1"):
        env = dict(
            os.environ,
            ROS_DOMAIN_ID=bad,
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            PYTHONPATH=os.pathsep.join(
                x for x in (str(REPO), os.environ.get("PYTHONPATH", "")) if x
            ),
        )
        p = subprocess.run(
            [sys.executable, "-m", f"mep_ros.nodes.{node}"],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=120,
        )
        err = p.stderr.strip()
        assert p.returncode == 2, (bad, p.returncode, err[-2000:])
        assert (
            err == f"{node}: error: ROS_DOMAIN_ID={bad!r}: expected an integer 0..232 "
            "(a higher domain's DDS ports would exceed 65535)"
        ), (bad, err[-2000:])
        assert list(tmp_path.iterdir()) == []  # nothing created (no bag folder, no library)
