"""The skill-library file format: an agent as versioned, checked JSON data (never pickle), and back.

A library holds the world signature (name, features, actions, known effects), the learner
config, the agent's seed and generator state, and per skill its arms with N_t, N_s, datasets and
fitted success models, so that a loaded library selects the same arms as the saved agent would.
:func:`library_to_dict` writes the learner's parts (named inputs, not the agent); reading it back,
every field checked first: :mod:`.library_read`. :meth:`MepAgent.to_dict` and
:meth:`MepAgent.from_dict` use them.

Reading and writing the files: :mod:`.library_files`; trees and pictures of a library:
:mod:`.library_views`.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..port import WorldInterface
from .config import MepConfig
from .preconditions import Preconditions
from .skills import Arm, Effect, Skill

FORMAT = "mep_ros.skill_library"
#: Version of the library file format; files of any other version are refused.
VERSION = 1


def world_signature(interface: WorldInterface) -> dict[str, Any]:
    """What a library must agree on with the world it is loaded for."""
    return {
        "name": interface.name,
        "features": list(interface.features),
        "actions": list(interface.actions),
        "effects": [[list(e) for e in effs] for effs in interface.effects],
    }


def library_to_dict(
    *,
    interface: WorldInterface,
    config: MepConfig,
    seed: int,
    rng: random.Random,
    recent: Sequence[int],
    recent_pos: int,
    total_steps: int,
    skills: Mapping[Effect, Skill],
    conditions: Preconditions,
    noisy: int,
    arm_names: Callable[[Arm], list[str]],
) -> dict[str, Any]:
    """A JSON-able dict of a whole learner (see module docstring): its world, settings, seed and
    generator state, remembered states, step count, skills, learned conditions and noisy
    features."""
    out = []
    for sk in skills.values():
        arms = []
        for st in sk.arms.values():
            arms.append(
                {
                    "elements": arm_names(st.arm),
                    "initial": st.initial,
                    "n_t": st.n_t,
                    "n_s": st.n_s,
                    "states": [str(s) for s in st.states],
                    "labels": list(st.labels),
                    "seen": st.seen,
                    "fit_seen": st.fit_seen,
                    "model": st.model.to_dict() if st.model is not None else None,
                    "n_exec": st.n_exec,
                    "cost": st.cost,
                    "built": None
                    if st.built is None
                    else [st.built[0], st.built[1], [list(x) for x in st.built[2]]],
                }
            )
        out.append(
            {
                "skill": sk.name,
                "feature": interface.features[sk.effect[0]],
                "value": sk.effect[1],
                "attempts": sk.attempts,
                "successes": sk.successes,
                "retired": [arm_names(a) for a in sk.retired],
                "arms": arms,
            }
        )
    conditions.refresh()  # the loaded agent fits on the same samples: make this one's fits current
    version, internal, gauss = rng.getstate()
    return {
        "format": FORMAT,
        "version": VERSION,
        "world": world_signature(interface),
        "config": config.to_dict(),
        "seed": seed,
        "rng_state": {"version": version, "internal": list(internal), "gauss": gauss},
        "recent_states": [str(s) for s in recent],
        "recent_pos": recent_pos,
        "total_steps": total_steps,
        "skills": out,
        "conditions": conditions.to_list(),
        "noisy": str(noisy),
    }


@dataclass(frozen=True)
class Library:
    """A checked library's content, ready to be taken by a new learner (see
    :meth:`MepAgent.from_dict`)."""

    config: MepConfig
    seed: int
    rng_state: tuple
    recent: list[int]
    recent_pos: int
    total_steps: int
    noisy: int
    skills: list[Skill]
    #: per action, its evidence rows ``[state as str, successes, failures]``; ``None``: the file has
    #: none
    conditions: list[list[list]] | None
