"""BehaviorTree.CPP v4 trees (through ``behaviortreepy``) whose actions run learned skills, ticked
and halted from any thread.

:class:`SkillNodes` registers one stateful action node type per skill on a
``behaviortreepy.BehaviorTreeFactory``: ``on_start`` sends the ``ExecuteSkill`` goal and returns
RUNNING, ``on_running`` polls it (never blocking longer than ``tick_wait``) and returns SUCCESS or
FAILURE from the typed result, ``on_halted`` cancels it from whichever thread halts the node (the
skill server stops the skill at its next step boundary). :class:`TreeRunner` ticks one tree and
lets any thread (a supervisor, a signal handler) halt it. :func:`load_tree` builds a tree, exported
by ``mep library export --bt`` or written by hand. Needs the ``stacks`` extra.

Why the runner ticks some trees with the GIL released: BehaviorTree.CPP's ``Timeout`` halts its
child from its own timer thread while holding the node's mutex, and the halt runs the Python
``on_halted``, which needs the GIL; the binding's ``Tree.tick_once`` keeps the GIL while it waits
for that mutex, so the two threads wait for each other forever. A tree with a ``Timeout`` is
therefore ticked (and halted) by calling the binding's own ``BT::Tree::tickOnce`` /
``BT::Tree::haltTree`` through ctypes, which releases the GIL for the call; the binding's
callbacks take the GIL back for each Python node.
"""

from __future__ import annotations

import ctypes
import re
import threading
import time
import xml.etree.ElementTree as ET
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

from mep_ros.core.errors import ConfigError
from mep_ros.core.stacks.extra import require

from .skills import SkillCall, SkillClient

#: BehaviorTree.CPP nodes whose timer thread halts a child (and so calls Python): trees with one
# tick GIL-free
TIMER_HALTS = frozenset({"Timeout"})


@dataclass
class NodeRun:
    """One run of a skill node: its call, and how it ended (``succeeded``, ``failed``, ``timed
    out``, ``halted``)."""

    skill: str
    call: SkillCall
    started: float
    outcome: str = ""
    result: Any = None


@dataclass
class SkillNodes:
    """Skill node types for BehaviorTree.CPP: each ``execute_skill`` goal started, polled, and
    cancelled on halt.

    Args:
        client: the skill client (its node's namespace is the system's).
        budget: step budget of each skill (0 = the server's default).
        tick_wait: seconds one tick may wait for the result (0 = never blocks).
        timeout: seconds a skill may run before its node fails (and cancels it).
        keep: how many runs :attr:`runs` keeps (the latest; a tree ticked for days starts skills
        without end).
    """

    client: SkillClient
    budget: int = 0
    tick_wait: float = 0.0
    timeout: float = 120.0
    keep: int = 1000
    runs: deque[NodeRun] = field(init=False)  # the latest ``keep`` runs, in start order
    _active: dict[int, NodeRun] = field(default_factory=dict)
    _stopped: list[NodeRun] = field(default_factory=list)  # halted or timed out, result not yet in
    # kept alive as long as their trees call back
    _factories: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.runs = deque(maxlen=self.keep)

    def register(self, factory: Any, skills: Iterable[str]) -> list[str]:
        """Register one stateful action type per skill (named as the skill) on ``factory``; returns
        the names."""
        require("behaviortreepy")
        names = list(dict.fromkeys(skills))
        for s in names:
            factory.register_simple_stateful_action(
                s, self._on_start(s), self._on_running, self._on_halted
            )
        return names

    def _on_start(self, skill: str) -> Any:
        import behaviortreepy as bt

        def start(node: Any) -> Any:
            call = self.client.execute_async(skill, budget=self.budget)
            run = NodeRun(skill, call, time.monotonic())
            self._active[node.uid()] = run
            self.runs.append(run)
            return bt.NodeStatus.RUNNING

        return start

    def _on_running(self, node: Any) -> Any:
        import behaviortreepy as bt

        run = self._active.get(node.uid())
        if run is None:
            return bt.NodeStatus.FAILURE
        if not run.call.poll(self.tick_wait):
            if time.monotonic() - run.started <= self.timeout:
                return bt.NodeStatus.RUNNING
            del self._active[node.uid()]
            self._stop(run, "timed out")
            return bt.NodeStatus.FAILURE
        run.result = run.call.result(0.0)
        run.outcome = "succeeded" if run.result.success else "failed"
        del self._active[node.uid()]
        return bt.NodeStatus.SUCCESS if run.result.success else bt.NodeStatus.FAILURE

    def _on_halted(self, node: Any) -> None:
        """Called on whichever thread halts the node: the ticking one, BehaviorTree.CPP's timer
        thread, a supervisor."""
        run = self._active.pop(node.uid(), None)
        if run is not None:
            self._stop(run, "halted")

    def _stop(self, run: NodeRun, outcome: str) -> None:
        run.outcome = outcome
        self._stopped.append(run)
        # any thread; a goal not yet accepted is cancelled once a poll sees it accepted
        run.call.cancel()

    def chase(self) -> None:
        """Poll the halted and timed-out skills: a cancel still owed goes out, results that came are
        kept."""
        for run in list(self._stopped):
            if run.call.poll(0.0):
                run.result = run.call.result(0.0)
                self._stopped.remove(run)

    def settle(self, timeout: float = 10.0) -> bool:
        """Wait up to ``timeout`` s until every halted or timed-out skill's result is in; whether
        all are."""
        end = time.monotonic() + timeout
        self.chase()
        while self._stopped and time.monotonic() < end:
            self._stopped[0].call.poll(min(0.05, max(0.0, end - time.monotonic())))
            self.chase()
        return not self._stopped


@lru_cache(maxsize=1)
def _native() -> Any:
    """The binding's own ``BT::Tree::tickOnce`` / ``haltTree`` as ctypes functions (which release
    the GIL), or an error text saying why they cannot be had."""
    import behaviortreepy as bt

    so = bt._behaviortreepy.__file__
    try:
        lib = ctypes.CDLL(so)
        tick, halt = lib._ZN2BT4Tree8tickOnceEv, lib._ZN2BT4Tree8haltTreeEv
    except (OSError, AttributeError) as e:
        return f"BT::Tree::tickOnce/haltTree not found in {Path(so).name}: {e}"
    tick.argtypes, tick.restype = [ctypes.c_void_p], ctypes.c_int
    halt.argtypes, halt.restype = [ctypes.c_void_p], None
    # pybind11's cross-module conduit hands out the C++ pointer of a Tree, given the module's
    # platform ABI id
    found = re.search(rb"__pybind11_internals_v\d+_(\w+?)__\x00", Path(so).read_bytes())
    if found is None:
        return f"no pybind11 ABI id in {Path(so).name}"
    return lib, tick, halt, found.group(1)


def _tree_pointer(tree: Any, abi: bytes) -> int | None:
    """The ``BT::Tree*`` behind a ``behaviortreepy.Tree`` (pybind11's ``_pybind11_conduit_v1_``), or
    None."""
    # typeid(BT::Tree).name(): pybind11 finds types by name
    name = ctypes.create_string_buffer(b"N2BT4TreeE")
    # {vtable, name}
    type_info = (ctypes.c_void_p * 2)(None, ctypes.cast(name, ctypes.c_void_p).value)
    # own prototypes: setting argtypes on ctypes.pythonapi's functions would change them for
    # everyone
    new_capsule = ctypes.PYFUNCTYPE(
        ctypes.py_object, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p
    )(("PyCapsule_New", ctypes.pythonapi))
    get_pointer = ctypes.PYFUNCTYPE(ctypes.c_void_p, ctypes.py_object, ctypes.c_char_p)(
        ("PyCapsule_GetPointer", ctypes.pythonapi)
    )
    capsule = new_capsule(ctypes.addressof(type_info), b"St9type_info", None)
    try:
        out = tree._pybind11_conduit_v1_(abi, capsule, b"raw_pointer_ephemeral")
    except (AttributeError, RuntimeError, TypeError):
        return None
    return None if out is None else get_pointer(out, b"N2BT4TreeE")


class TreeRunner:
    """One BehaviorTree.CPP tree, ticked by one thread and halted from any (a supervisor, a signal
    handler).

    :meth:`halt` waits for the tick in progress (at most about ``tick_wait`` plus a node's
    callback), then halts the tree, which cancels its running skills; called on the ticking thread
    itself (a signal handler), it asks the tick to halt when it returns. A halted runner ticks no
    more (:meth:`tick` returns IDLE). ``gil_free``: tick and halt through the binding's C++ with the
    GIL released (needed for a ``Timeout``; a C++ exception in such a tick ends the process with
    BehaviorTree.CPP's message instead of raising ``RuntimeError``).
    """

    def __init__(self, tree: Any, nodes: SkillNodes | None = None, gil_free: bool = False) -> None:
        self.tree, self.nodes, self.gil_free = tree, nodes, gil_free
        self._lock = threading.RLock()
        self._owner: int | None = None  # the thread inside tick(), if any
        self._stop = threading.Event()
        self.halted = False
        self._tick: Callable[[], Any] = tree.tick_once
        self._halt: Callable[[], Any] = tree.halt_tree
        if gil_free:
            native = _native()
            pointer = None if isinstance(native, str) else _tree_pointer(tree, native[3])
            if pointer is None:
                raise ConfigError(
                    "behavior tree: a Timeout halts its child from BehaviorTree.CPP's timer "
                    "thread, which deadlocks unless the tree is ticked without the GIL, and this "
                    "behaviortreepy does not allow it "
                    f"({native if isinstance(native, str) else 'no conduit'})"
                )
            import behaviortreepy as bt

            _, tick, halt, _ = native
            self._tick = lambda: bt.NodeStatus(tick(pointer))
            self._halt = lambda: halt(pointer)

    def tick(self) -> Any:
        """Tick once (``Tree::tickOnce``); IDLE without ticking once :meth:`halt` was called."""
        import behaviortreepy as bt

        with self._lock:
            self._owner = threading.get_ident()
            try:
                status = bt.NodeStatus.IDLE
                if not self._stop.is_set():
                    status = self._tick()
                if self._stop.is_set():
                    self._halt_now()
                    status = bt.NodeStatus.IDLE
            finally:
                self._owner = None
        if self.nodes is not None:
            self.nodes.chase()
        return status

    def run(self, timeout: float | None = None, period: float = 0.01) -> Any:
        """Tick until the tree ends, is halted, or ``timeout`` s have passed (then halt it); the
        last status.

        ``period``: seconds between ticks (slept with the GIL released; a skill node's tick also
        waits up to ``tick_wait`` for its result).
        """
        import behaviortreepy as bt

        end = None if timeout is None else time.monotonic() + timeout
        status = self.tick()
        while status == bt.NodeStatus.RUNNING:
            if end is not None and time.monotonic() >= end:
                self.halt()
                return bt.NodeStatus.IDLE
            time.sleep(period)
            status = self.tick()
        return status

    def halt(self) -> None:
        """Halt the tree from any thread (running skills are cancelled); it ticks no more."""
        self._stop.set()
        if self._owner == threading.get_ident():
            return  # a signal handler inside this thread's tick(): the tick halts when it returns
        with self._lock:
            self._halt_now()

    def _halt_now(self) -> None:
        if not self.halted:
            self.halted = True
            self._halt()

    def close(self, settle: float = 10.0) -> bool:
        """Halt the tree if it still runs and wait up to ``settle`` s for the stopped skills'
        results."""
        self.halt()
        if self.gil_free:
            # a Timeout whose timer fired as the tree was halted may still be in its handler, which
            # takes the GIL: let it finish before the tree (and the timer thread it joins when
            # destroyed) goes
            time.sleep(0.02)
        return True if self.nodes is None else self.nodes.settle(settle)


def _parse(xml: str) -> ET.Element:
    try:
        return ET.fromstring(xml)
    except ET.ParseError as e:
        raise ConfigError(f"behavior tree: not valid XML: {e}") from None


def palette(xml: str) -> list[str]:
    """The action node IDs of a tree's ``TreeNodesModel`` (the learned skills it was exported
    with)."""
    root = _parse(xml)
    model = root.find("TreeNodesModel")
    if root.get("BTCPP_format") != "4" or model is None:
        raise ConfigError(
            'behavior tree: expected BTCPP_format="4" with a TreeNodesModel '
            "(mep library export --bt)"
        )
    return [a.get("ID", "") for a in model.findall("Action")]


def load_tree(
    xml: str, nodes: SkillNodes, factory: Any = None, skills: Iterable[str] | None = None
) -> TreeRunner:
    """A :class:`TreeRunner` of ``xml``, its skill nodes registered on ``factory`` (a new one by
    default).

    The skills registered: ``skills``; by default those of the file's TreeNodesModel (an exported
    tree), or, for a tree written by hand (no TreeNodesModel), every skill the server offers.
    """
    require("behaviortreepy")
    import behaviortreepy as bt

    root = _parse(xml)
    if root.get("BTCPP_format") != "4":
        raise ConfigError(
            'behavior tree: expected <root BTCPP_format="4"> (a BehaviorTree.CPP v4 file)'
        )
    if skills is None:
        skills = (
            palette(xml) if root.find("TreeNodesModel") is not None else nodes.client.list_skills()
        )
    factory = factory if factory is not None else bt.BehaviorTreeFactory()
    nodes.register(factory, skills)
    nodes._factories.append(factory)  # the tree's nodes call back through the factory's builders
    try:
        tree = factory.create_tree_from_text(xml)
    except Exception as e:  # the bindings raise RuntimeError subclasses of many kinds
        raise ConfigError(
            f"behavior tree: BehaviorTree.CPP refused the tree: {' '.join(str(e).split())[:200]}"
        ) from None
    # a tree that includes other files may have a Timeout there too
    return TreeRunner(
        tree,
        nodes,
        gil_free=any(el.tag in TIMER_HALTS or el.tag == "include" for el in root.iter()),
    )
