"""The orchestrator behind ``mep run`` and ``mep serve``: the ROS 2 system as processes, no launch
files.

Files, one concern each:

- :mod:`.options`: :class:`Options`, what a run is asked to do (plain data; the command line
  that builds it is :mod:`mep_ros.cli.options`);
- :mod:`.plan`: the checked run and every node's command line (:func:`node_commands`);
- :mod:`.supervision`: the node processes: start, watch, stop in order, name the dead;
- :mod:`.link`: the orchestrator's own ROS side: service calls, progress, readiness;
- :mod:`.session`: one run (start or attach, ready, the phases, stop, results);
- :mod:`.phases`: the phases of a run: train, reset, evaluate, serve;
- :mod:`.fleet`: N robots that train in parallel and learn from each other (``--robots N``);
- :mod:`.report`: the rows and lines of a run, results.json and the picture.
"""

from __future__ import annotations

from mep_ros.ros.process.domain import MAX_DOMAIN_ID

from .fleet import Fleet, fleet_node_commands
from .options import DEFAULT_TRAIN_CAP, Options
from .plan import Plan, make_plan, node_commands
from .session import Hook, Session
from .supervision import ChildDied, pick_domain_id

__all__ = [
    "DEFAULT_TRAIN_CAP",
    "MAX_DOMAIN_ID",
    "ChildDied",
    "Fleet",
    "Hook",
    "Options",
    "Plan",
    "Session",
    "fleet_node_commands",
    "make_plan",
    "node_commands",
    "pick_domain_id",
]
