"""The port: what a learner or executor may see of a world, and how it acts on it.

The learner never sees conditions or noise; it sees feature and action names, each action's
known effect, the current state, and the state after each primitive action it takes. In
process, :class:`LocalPort` wraps a :class:`~mep_ros.core.world.World`; in the ROS system,
the skill server implements the same protocol by calling ``world_sim``'s services, so the
same learner code runs in both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

from .world import World


@dataclass(frozen=True)
class WorldInterface:
    """The public part of a world: names and known effects (never conditions or noise)."""

    name: str
    features: tuple[str, ...]
    actions: tuple[str, ...]
    #: per action, its known unit effects as ``(feature_index, value)``; value 0/1 (toggles
    #: excluded)
    effects: tuple[tuple[tuple[int, int], ...], ...]
    episode_length: int
    goal: tuple[tuple[str, int], ...] = ()
    curriculum: tuple[tuple[tuple[str, int], ...], ...] = ()

    @classmethod
    def of(cls, world: World) -> "WorldInterface":
        """The public interface of an in-process world."""
        effects = tuple(
            tuple((world.feature_index[f], int(v)) for f, v in a.effect.assignments if v in (0, 1))
            for a in world.actions
        )
        return cls(
            world.name,
            world.features,
            tuple(a.name for a in world.actions),
            effects,
            world.episode_length,
            world.goal,
            world.curriculum,
        )

    @property
    def n_features(self) -> int:
        return len(self.features)

    @property
    def n_actions(self) -> int:
        return len(self.actions)


@runtime_checkable
class WorldPort(Protocol):
    """Observe the current state; act with a primitive action and get the next state; reset the
    world."""

    interface: WorldInterface

    def observe(self) -> int:
        """The current (noisy) state as an integer bitset."""
        ...

    def act(self, action: int) -> int:
        """Execute primitive ``action`` (an index) and return the state after it."""
        ...

    def reset(self) -> int:
        """Put the world back in its initial state and return that state (training's episodes)."""
        ...


class LivePort(WorldPort, Protocol):
    """A :class:`WorldPort` whose world others may move too (the skill server's port over ROS).

    ``steps`` counts the steps this port took; it raises
    :class:`~mep_ros.core.errors.CommunicationError` when the world does not answer.
    """

    steps: int

    def refresh(self) -> int:
        """Re-read the world's current state (``observe`` gives the last one known)."""
        ...


#: Called with ``(state_before, action, state_after)`` for every primitive step a port takes.
TransitionListener = Callable[[int, int, int], None]


class LocalPort:
    """A :class:`WorldPort` over an in-process :class:`World` (the world's own state and noise)."""

    def __init__(self, world: World, listener: TransitionListener | None = None) -> None:
        self.world = world
        self.interface = WorldInterface.of(world)
        self.listener = listener
        self.steps = 0

    def observe(self) -> int:
        return self.world.state

    def act(self, action: int) -> int:
        before = self.world.state
        after, _info = self.world.step(action)
        self.steps += 1
        if self.listener is not None:
            self.listener(before, action, after)
        return after

    def reset(self) -> int:
        return self.world.reset()
