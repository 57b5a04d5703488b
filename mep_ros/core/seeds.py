"""Seeds derived from a run's seed, one for each random stream of the run (a world's noise, a
planner's search, the learner), the same in every process and on every host."""

from __future__ import annotations

import hashlib


def derive_seed(seed: int, *tags: object) -> int:
    """A 63-bit seed derived from ``seed`` and ``tags`` (sha256 of their text: stable across
    processes and runs)."""
    text = ":".join([str(int(seed))] + [str(t) for t in tags])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") >> 1


#: The purposes of an MEP run's seeds (:func:`mep_seed`) and their salts.
_MEP_SALTS = {"agent": 1, "train": 2, "eval": 3}


def mep_seed(seed: int, purpose: str) -> int:
    """The seed of one purpose of an MEP run (``agent``, ``train`` or ``eval``): an affine map of
    the run seed.

    Not :func:`derive_seed`, for one reason: every MEP figure in docs/ (learner.md, results.md,
    experiment.md) and the learner tests' measured rates were made with these seeds; moving to
    :func:`derive_seed` would change every MEP run's numbers (a change of its own, with the figures
    measured again).
    """
    return (int(seed) * 1_000_003 + _MEP_SALTS[purpose] * 7_919) % (2**31 - 1)
