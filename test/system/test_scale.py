"""A 300-feature generated world through the whole system: trains, evaluates, records every
transition."""

from __future__ import annotations

import json
import os
import subprocess

import pytest
import yaml

from ..conftest import domain_id
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]


@pytest.mark.long
def test_300_feature_world_trains_evaluates_and_records_everything(tmp_path):
    from mep_ros.bag.reader import Bag
    from mep_ros.core.generator import random_world_dict

    world = tmp_path / "gen300.yaml"
    world.write_text(yaml.safe_dump(random_world_dict(300, 4242)), encoding="utf-8")
    out = tmp_path / "run"
    env = dict(
        os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id())
    )
    p = subprocess.run(
        [
            *MEP,
            "run",
            "--world",
            str(world),
            "--train-steps",
            "800",
            "--episodes",
            "3",
            "--out",
            str(out),
            "--namespace",
            "/scale300",
            "--ready-timeout",
            "120",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=540,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    res = json.loads((out / "results.json").read_text())
    steps = res["train"]["steps"] + sum(e["steps"] for e in res["episodes"])
    assert res["train"]["steps"] == 800 and len(res["episodes"]) == 3
    with Bag(out / "bag") as b:
        seqs = [m.seq for _, m in b.mep("world/transitions")]
        desc = [m for _, m in b.mep("world/description")][0]
    assert len(desc.features) == 300
    assert sorted(seqs) == list(range(1, steps + 1))  # every transition in the bag, once
