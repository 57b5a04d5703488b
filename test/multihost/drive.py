"""Drive a mep session whose nodes run on other (simulated) hosts: the orchestrator's train and evaluate, no children.

``drive.py [--robots N] OPTIONS_JSON``: the fields of :class:`mep_ros.orchestrator.session.Options` as JSON. The
session's domain and discovery come from the environment (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``) like any node's; results go to
``OUT/results.json`` exactly as ``mep run`` writes them. The nodes' command lines come from
:func:`node_commands`, so they get the same parameters ``mep run`` gives them.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError
from mep_ros.orchestrator.fleet import Fleet, RobotSession
from mep_ros.orchestrator.session import Options, Session


class RemoteSession(Session):
    """A session that starts and stops no node: they run elsewhere."""

    def start_children(self) -> None:
        return None

    def stop_children(self) -> None:
        return None

    def _experiment(self) -> int:
        """The run, then what the checks need: transitions the server learned from the topic, the world's seq."""
        from mep_msgs.srv import ListSkills, Observe

        code = super()._experiment()
        self.results["observations"] = int(self._again(ListSkills, names.SKILL_SERVER_LIST).list.observations)
        self.results["world_seq"] = int(self._again(Observe, names.WORLD_OBSERVE).state.seq)
        return code

    def _again(self, srv: type, service: str, tries: int = 3) -> object:
        """An idempotent call, tried again when its reply is lost (a lossy link)."""
        for i in range(tries):
            try:
                return self.call(srv, service, timeout=10.0)
            except CommunicationError:
                if i == tries - 1:
                    raise
        raise AssertionError("unreachable")


class RemoteRobotSession(RobotSession):
    """One robot of a fleet whose nodes run elsewhere."""

    def start_children(self) -> None:
        return None

    def stop_children(self) -> None:
        return None


def fleet_node_commands(opts: Options, robots: int, directory: Path) -> list[dict[str, list[str]]]:
    """The command lines ``mep run --robots N`` would use, robot by robot (namespace, seed, peers)."""
    fleet = Fleet(Options(**{**opts.__dict__, "out": str(directory)}), robots)
    return [{name: s._cmd(name) for name in ("recorder", "world_sim", "skill_server", "goal_executor")}
            for s in fleet.sessions]


def node_commands(opts: Options, directory: Path) -> dict[str, list[str]]:
    """The command line ``mep run`` would use for every node (their library, bag and logs under ``directory``)."""
    planner = Session(Options(**{**opts.__dict__, "out": str(directory)}))
    return {name: planner._cmd(name) for name in ("recorder", "world_sim", "skill_server", "goal_executor")}


def main(argv: list[str]) -> int:
    """``drive.py OPTIONS_JSON`` (one robot) or ``drive.py --robots N OPTIONS_JSON`` (a fleet)."""
    robots = int(argv[1]) if argv[0] == "--robots" else 0
    fields = json.loads(argv[-1])
    fields.setdefault("discovery", os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    fields.setdefault("domain_id", int(os.environ["ROS_DOMAIN_ID"]))
    if robots:
        return Fleet(Options(**fields), robots, session_cls=RemoteRobotSession).run()
    return RemoteSession(Options(**fields)).run()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
