"""The calls tests make to a skill server and a world through a ``ServiceCaller`` (in process or to
processes): list, wait until the server has a world, act, execute."""

from __future__ import annotations

from typing import Any

from ..conftest import wait_until


def skill_list(c: Any, timeout: float = 5.0, discovery_timeout: float | None = None) -> Any:
    """The skill server's ``SkillList`` (``mep_msgs/msg/SkillList``) through
    ``skill_server/list``."""
    from mep_msgs.srv import ListSkills
    from mep_msgs_py import names

    return c.call(
        ListSkills, names.SKILL_SERVER_LIST, timeout=timeout, discovery_timeout=discovery_timeout
    ).list


def wait_server(c: Any, timeout: float = 60.0) -> Any:
    """Wait until the skill server answers list with a connected world; returns the SkillList."""
    from mep_ros.core.errors import CommunicationError

    def ready() -> Any:
        try:
            m = skill_list(c, timeout=2.0, discovery_timeout=1.0)
        except CommunicationError:
            return None
        return m if m.world else None

    return wait_until(ready, timeout, "skill_server connected to the world", step=0.1)


def act(c: Any, action: str, timeout: float = 5.0) -> Any:
    """``world/act`` with ``action``; the Act response (``reply`` and ``transition``)."""
    from mep_msgs.srv import Act
    from mep_msgs_py import names

    return c.call(Act, names.WORLD_ACT, Act.Request(action=action), timeout=timeout)


def execute(c: Any, skill: str, budget: int = 0, timeout: float = 30.0) -> Any:
    """``skill_server/execute`` of ``skill``; the typed SkillResult."""
    from mep_msgs.srv import Execute
    from mep_msgs_py import names

    return c.call(
        Execute,
        names.SKILL_SERVER_EXECUTE,
        Execute.Request(skill=skill, budget=budget),
        timeout=timeout,
    ).result
