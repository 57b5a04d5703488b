"""Fixtures of the experiment tests: ``tiny_file``, the tiny world (test/kit/worlds.py) with
single-flip noise as a world file."""

from __future__ import annotations

import pytest

from mep_ros.core.world_file import dump_world, world_from_dict

from ..kit.worlds import tiny_dict


@pytest.fixture()
def tiny_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(dump_world(world_from_dict(tiny_dict(noise="single_flip"))), encoding="utf-8")
    return str(path)
