"""The method registry: one interface for every method of the experiment table, and the names.

A :class:`Method` gets a fresh copy of a world and a seed, does whatever learning it needs
(MEP and Q-learning train; MCTS and RRT plan through the world as a simulator), then runs one
evaluation episode from the world's initial state within ``episode_length`` primitive steps
on the real (noisy) environment, and returns a :class:`RunResult`.
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Protocol

from .errors import ConfigError, UnknownNameError
from .world import World


class Status(str, enum.Enum):
    """How a run ended."""

    SUCCESS = "success"  # goal reached within the episode budget
    FAILURE = "failure"  # budget spent without reaching the goal
    GAVE_UP = "gave_up"  # the method stopped early (no plan, unreachable by its model)
    ERROR = "error"  # the method raised; message in ``RunResult.message``


@dataclass
class RunResult:
    """The outcome of one run (training if any, then one evaluation episode)."""

    method: str
    world: str
    seed: int
    status: Status
    steps: int  # primitive actions executed in the evaluation episode
    trajectory: list[str] = field(default_factory=list)  # action names of the evaluation episode
    train_steps: int = 0  # primitive steps (or episodes x length) spent learning
    train_seconds: float = 0.0
    plan_seconds: float = 0.0  # wall time of the evaluation episode, planning included
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status is Status.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["status"] = self.status.value
        return d


class Method(Protocol):
    """A method of the table: ``run(world, seed) -> RunResult``."""

    name: str

    def run(self, world: World, seed: int) -> RunResult: ...


#: method id -> factory of a configured method
REGISTRY: dict[str, Callable[[], Method]] = {}


def register(name: str) -> Callable[[Callable[[], Method]], Callable[[], Method]]:
    """Decorator: register a method factory under ``name``."""

    def deco(factory: Callable[[], Method]) -> Callable[[], Method]:
        REGISTRY[name] = factory
        return factory

    return deco


#: method id -> factory of that method given a training budget of primitive steps (method ids
#: ``<id>@<steps>``)
BUDGETED: dict[str, Callable[..., Method]] = {}
#: the budgeted ids that also train until learned (``<id>@auto``, ``<id>@auto:CAP``): ``factory(cap,
#: until_learned=True)``
UNTIL_LEARNED: set[str] = set()
BUDGET_SEP = "@"


def register_budgeted(
    name: str, until_learned: bool = False
) -> Callable[[Callable[..., Method]], Callable[..., Method]]:
    """Decorator: register ``factory(steps)`` so that method id ``name@steps`` trains for ``steps``
    primitive steps; with ``until_learned``, ``factory(cap, until_learned=True)`` makes
    ``name@auto`` (cap ``None``: the method's default) and ``name@auto:CAP``, which train until
    learned."""

    def deco(factory: Callable[..., Method]) -> Callable[..., Method]:
        BUDGETED[name] = factory
        if until_learned:
            UNTIL_LEARNED.add(name)
        return factory

    return deco


def split_budget(name: str) -> tuple[str, int | None, bool]:
    """``mep_plus@500`` -> (``mep_plus``, 500, False); ``mep_plus@auto`` -> (``mep_plus``, None,
    True) and ``mep_plus@auto:800`` -> (``mep_plus``, 800, True) (until learned, the cap); a plain
    id -> (id, None, False). Raises UnknownNameError on a bad budget."""
    from .learner.stopping import parse_budget

    base, sep, tail = name.partition(BUDGET_SEP)
    if not sep:
        return name, None, False
    try:
        steps, until = parse_budget(tail, f"method {name!r}")
    except ConfigError:
        steps, until = 0, False
    if not until and not steps:
        raise UnknownNameError(
            f"method {name!r}: the training budget after '@' must be an integer >= 1, "
            f"'auto' or 'auto:CAP'"
        )
    return base, steps, until


def budgeted_names() -> list[str]:
    """Method ids that take a training budget (``<id>@<steps>``)."""
    _load_all()
    return sorted(BUDGETED)


def until_learned_names() -> list[str]:
    """Method ids that also train until learned (``<id>@auto``, ``<id>@auto:CAP``)."""
    _load_all()
    return sorted(UNTIL_LEARNED)


def is_method(name: str) -> bool:
    """Whether ``name`` is a registered method id or ``<budgeted id>@<steps>``."""
    _load_all()
    if BUDGET_SEP not in name:
        return name in REGISTRY
    try:
        base, _, until = split_budget(name)
    except UnknownNameError:
        return False
    return base in (UNTIL_LEARNED if until else BUDGETED)


def get_method(name: str) -> Method:
    """A new method for id ``name`` or ``<id>@<steps>`` (imports the modules that register
    methods)."""
    _load_all()
    base, steps, until = split_budget(name)
    if until:
        if base not in UNTIL_LEARNED:
            raise UnknownNameError(
                f"method {name!r}: {base!r} does not train until learned; those that do: "
                f"{', '.join(sorted(UNTIL_LEARNED))}"
            )
        return BUDGETED[base](steps, until_learned=True)
    if steps is not None:
        if base not in BUDGETED:
            raise UnknownNameError(
                f"method {name!r}: {base!r} takes no training budget; those that do: "
                f"{', '.join(sorted(BUDGETED))}"
            )
        return BUDGETED[base](steps)
    try:
        return REGISTRY[name]()
    except KeyError:
        raise UnknownNameError(
            f"unknown method {name!r}; methods: {', '.join(sorted(REGISTRY))}"
        ) from None


def method_names() -> list[str]:
    """Every registered method id."""
    _load_all()
    return sorted(REGISTRY)


def _load_all() -> None:
    import importlib

    for mod in METHOD_MODULES:
        importlib.import_module(mod)


#: Modules whose import registers methods (baselines, oracle, MEP variants).
METHOD_MODULES: list[str] = [
    "mep_ros.core.learner.method",
    "mep_ros.core.baselines",
    "mep_ros.core.stacks.method",
]
