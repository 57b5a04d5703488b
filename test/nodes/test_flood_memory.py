"""What an unpaced flood of 1 MiB transitions leaves in each node (real processes; benchmark: ``-m
bench``).

``scripts/bench_flood.py`` starts the four nodes and publishes 1,000 transitions of 1 MiB each as
fast as ``publish`` returns. Every node must end within the documented bound (docs/reliability.md):
the skill server's and the recorder's ``world/transitions`` readers are 250 deep (``HINTS``), so at
most ~250 MiB stays; the others take no transitions. The paced version runs in CI:
``test_big_messages.py``.
"""

from __future__ import annotations

import pytest

from ..conftest import domain_id
from ..kit.paths import SCRIPTS, load_file

pytestmark = [pytest.mark.ros, pytest.mark.bench, pytest.mark.timeout(900)]

#: MB of RSS a node may keep after the flood (250 samples of 1 MiB, plus what a node's own work
#: grows)
BOUND_MB = 300


def test_an_unpaced_flood_of_1_mib_transitions_stays_under_the_bound(tmp_path):
    bench = load_file(SCRIPTS / "bench_flood.py")
    r = bench.flood(domain_id(), count=1000, mib=1.0, log_dir=str(tmp_path))
    for name, d in r["nodes"].items():
        print(f"{name}: {d['before_mb']} -> peak {d['peak_mb']} -> {d['after_mb']} MB")
    for name, d in r["nodes"].items():
        assert d["alive"], name
        assert d["growth_mb"] < BOUND_MB and d["peak_growth_mb"] < BOUND_MB, (name, d)
