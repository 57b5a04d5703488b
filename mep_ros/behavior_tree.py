"""BehaviorTree.CPP v4 action nodes (through ``behaviortreepy``) that run learned skills over the ExecuteSkill action.

:class:`SkillNodes` registers one stateful action node type per skill on a
``behaviortreepy.BehaviorTreeFactory``: ``on_start`` sends the ``ExecuteSkill`` goal and returns
RUNNING, ``on_running`` polls it (never blocking longer than ``tick_wait``) and returns SUCCESS or
FAILURE from the typed result, ``on_halted`` cancels it (the skill server stops the skill at its
next step boundary). :func:`load_tree` builds a tree exported by ``mep library export --bt``,
registering the skills its TreeNodesModel lists. Needs the ``stacks`` extra.
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from .client import SkillCall, SkillClient
from .core.errors import ConfigError
from .core.stacks.extra import require


@dataclass
class NodeRun:
    """One run of a skill node: its call, and how it ended (``succeeded``, ``failed``, ``timed out``, ``halted``)."""

    skill: str
    call: SkillCall
    started: float
    outcome: str = ""
    result: Any = None


@dataclass
class SkillNodes:
    """Skill node types for BehaviorTree.CPP: each ``execute_skill`` goal started, polled, and cancelled on halt.

    Args:
        client: the skill client (its node's namespace is the system's).
        budget: step budget of each skill (0 = the server's default).
        tick_wait: seconds one tick may wait for the result (0 = never blocks).
        timeout: seconds a skill may run before its node fails (and cancels it).
    """

    client: SkillClient
    budget: int = 0
    tick_wait: float = 0.0
    timeout: float = 120.0
    runs: list[NodeRun] = field(default_factory=list)  # every run, in start order
    _active: dict[int, NodeRun] = field(default_factory=dict)
    _factories: list[Any] = field(default_factory=list)  # kept alive as long as their trees call back

    def register(self, factory: Any, skills: Iterable[str]) -> list[str]:
        """Register one stateful action type per skill (named as the skill) on ``factory``; returns the names."""
        require("behaviortreepy")
        names = list(dict.fromkeys(skills))
        for s in names:
            factory.register_simple_stateful_action(s, self._on_start(s), self._on_running, self._on_halted)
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
            run.call.cancel()
            run.outcome = "timed out"
            del self._active[node.uid()]
            return bt.NodeStatus.FAILURE
        run.result = run.call.result(0.0)
        run.outcome = "succeeded" if run.result.success else "failed"
        del self._active[node.uid()]
        return bt.NodeStatus.SUCCESS if run.result.success else bt.NodeStatus.FAILURE

    def _on_halted(self, node: Any) -> None:
        run = self._active.pop(node.uid(), None)
        if run is not None:
            run.call.cancel()
            run.outcome = "halted"


def palette(xml: str) -> list[str]:
    """The action node IDs of a tree's ``TreeNodesModel`` (the learned skills it was exported with)."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as e:
        raise ConfigError(f"behavior tree: not valid XML: {e}") from None
    model = root.find("TreeNodesModel")
    if root.get("BTCPP_format") != "4" or model is None:
        raise ConfigError("behavior tree: expected BTCPP_format=\"4\" with a TreeNodesModel (mep library export --bt)")
    return [a.get("ID", "") for a in model.findall("Action")]


def load_tree(xml: str, nodes: SkillNodes, factory: Any = None) -> Any:
    """A ticking tree of the exported ``xml``, its skill nodes registered on ``factory`` (a new one by default)."""
    require("behaviortreepy")
    import behaviortreepy as bt

    factory = factory if factory is not None else bt.BehaviorTreeFactory()
    nodes.register(factory, palette(xml))
    nodes._factories.append(factory)  # noqa: SLF001 - the tree's nodes call back through the factory's builders
    try:
        return factory.create_tree_from_text(xml)
    except Exception as e:  # noqa: BLE001 - the bindings raise RuntimeError subclasses of many kinds
        raise ConfigError(f"behavior tree: BehaviorTree.CPP refused the tree: {str(e)[:200]}") from None
