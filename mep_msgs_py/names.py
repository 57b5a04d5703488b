"""ROS names for mep: the sanitizer for generated tokens and the topic/service name builders.

Every name is relative (no leading '/') so that ``-r __ns:=/robot1`` moves the whole system.
A valid ROS name token has only alphanumerics and '_' and does not start with a digit.
"""

from __future__ import annotations

import re

#: Default namespace the orchestrator and the docs use.
DEFAULT_NAMESPACE = "/mep"

_BAD = re.compile(r"[^A-Za-z0-9_]+")


def sanitize_token(text: str) -> str:
    """Turn arbitrary text into a valid ROS name token (``pick-up`` -> ``pick_up``, ``2x`` -> ``n_2x``)."""
    s = _BAD.sub("_", str(text)).strip("_")
    s = re.sub(r"__+", "_", s)
    if not s:
        return "unnamed"
    if s[0].isdigit():
        s = "n_" + s
    return s


def skill_name(feature: str, value: int) -> str:
    """The skill of unit effect ``feature := value``, e.g. ``necklace_to_1``."""
    return f"{sanitize_token(feature)}_to_{int(value)}"


# topics and services of world_sim
WORLD_STATE = "world/state"
WORLD_TRANSITIONS = "world/transitions"
WORLD_RESET = "world/reset"
WORLD_DESCRIBE = "world/describe"
#: current State (cheaper than describe; used before each skill execution)
WORLD_OBSERVE = "world/observe"


def world_act(action: str) -> str:
    """Service of one primitive action."""
    return f"world/act/{sanitize_token(action)}"


# skill_server
def skill_execute(skill: str) -> str:
    """Service that executes a skill."""
    return f"skills/{sanitize_token(skill)}/execute"


def skill_propose(skill: str) -> str:
    """Service that proposes an arm without acting."""
    return f"skills/{sanitize_token(skill)}/propose"


SKILL_SERVER_TRAIN = "skill_server/train"
SKILL_SERVER_LIST = "skill_server/list"
SKILL_SERVER_SAVE = "skill_server/save"
SKILL_SERVER_LOAD = "skill_server/load"
SKILL_SERVER_CANCEL = "skill_server/cancel"
SKILL_SERVER_EVENTS = "skill_server/events"
SKILL_SERVER_LIBRARY = "skill_server/library"
SKILL_SERVER_FEEDBACK = "skill_server/feedback"

# goal_executor
GOAL_EXECUTOR_RUN = "goal_executor/run"
GOAL_EXECUTOR_CANCEL = "goal_executor/cancel"
GOAL_EXECUTOR_FEEDBACK = "goal_executor/feedback"
GOAL_EXECUTOR_RESULT = "goal_executor/result"

#: latched WorldDescription (so bags and late joiners know the world)
WORLD_DESCRIPTION = "world/description"

#: suffix of the service-introspection event topic of every service
SERVICE_EVENT_SUFFIX = "/_service_event"


def service_event(service: str) -> str:
    """The introspection event topic of ``service``."""
    return service.rstrip("/") + SERVICE_EVENT_SUFFIX
