"""Interface classes by type name (``pkg/msg/T``, ``pkg/srv/T``, ``pkg/action/T`` and their parts),
imported from their Python modules: the one importer of the robot bridge and the bag tools (it
imports no rclpy)."""

from __future__ import annotations

import importlib
from typing import Any

#: the class of ``pkg/srv/T<suffix>``: the service's attribute
_SRV_PARTS = {"_Request": ("Request",), "_Response": ("Response",), "_Event": ("Event",)}
#: the class of ``pkg/action/T<suffix>``: the attribute path below the action (through ``Impl`` but
#: for the goal, result and feedback)
_ACTION_PARTS = {
    "_SendGoal_Request": ("SendGoalService", "Request"),
    "_SendGoal_Response": ("SendGoalService", "Response"),
    "_SendGoal_Event": ("SendGoalService", "Event"),
    "_GetResult_Request": ("GetResultService", "Request"),
    "_GetResult_Response": ("GetResultService", "Response"),
    "_GetResult_Event": ("GetResultService", "Event"),
    "_FeedbackMessage": ("FeedbackMessage",),
    "_Feedback": ("Feedback",),
    "_Result": ("Result",),
    "_Goal": ("Goal",),
}


def interface_class(pkg: str, ns: str, name: str, parts: bool = True) -> Any:
    """The Python class of interface ``pkg/ns/name`` (``ns`` is ``msg``, ``srv`` or ``action``).

    With ``parts``, ``name`` may also be a part of a service (``T_Request``, ``T_Response``,
    ``T_Event``) or of an action (``T_Goal``, ``T_Result``, ``T_Feedback``, ``T_FeedbackMessage``,
    ``T_SendGoal_Request``, ...): the class a raw subscription or a bag needs. Raises ImportError
    (no Python module ``pkg.ns``) or AttributeError (the module has no such type).
    """
    module = importlib.import_module(f"{pkg}.{ns}")
    if ns == "msg" or not parts:
        return getattr(module, name)
    table = _SRV_PARTS if ns == "srv" else _ACTION_PARTS
    for suffix, path in sorted(table.items(), key=lambda kv: -len(kv[0])):
        if name.endswith(suffix) and len(name) > len(suffix):
            obj = getattr(module, name[: -len(suffix)])
            if ns == "action" and path[0] not in ("Goal", "Result", "Feedback"):
                obj = obj.Impl  # the action's services and feedback message
            for attr in path:
                obj = getattr(obj, attr)
            return obj
    raise AttributeError(f"no part of {ns} {name} is called that")
