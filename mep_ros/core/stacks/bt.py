"""A goal as a BehaviorTree.CPP v4 tree of learned-skill nodes, with the TreeNodesModel Groot2 reads
as its palette.

The tree (``BTCPP_format="4"``) is ``RetryUntilSuccessful(Sequence(skill, skill, ...))``: one
action node per goal feature whose value the goal sets, in goal order; a skill whose effect already
holds succeeds at once, so when a later skill fails (or noise undid an earlier feature) the retry
runs the sequence again from the first unmet feature. Each skill is its own node type, named as
the skill (``necklace_to_1``): registrations without ports, one per skill (BehaviorTree.CPP's
Python bindings cannot declare ports on simple nodes), which is also the palette Groot2 shows.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

from ..errors import ConfigError, UnknownNameError
from ..naming import skill_name
from ..params import integer

#: The tree's ID (``main_tree_to_execute``).
TREE_ID = "reach_goal"
_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def goal_skills(features: Sequence[str], goal: Mapping[str, int]) -> list[str]:
    """The skill names of ``goal``'s features, in goal order (one-line errors for unknown features
    and values)."""
    if not isinstance(goal, Mapping) or not goal:
        raise ConfigError(f"goal: expected feature=0|1[,feature=0|1], got {goal!r}")
    out = []
    for f, v in goal.items():
        if f not in features:
            raise UnknownNameError(f"goal: the library has no feature {f!r}")
        if isinstance(v, bool) or v not in (0, 1):
            raise ConfigError(f"goal {f}={v!r}: features are binary, expected 0 or 1")
        out.append(skill_name(f, int(v)))
    return out


#: ``num_attempts`` of the retry around the goal's sequence (:func:`tree_xml`).
ATTEMPTS = integer(3, "num_attempts of the retry around the goal's sequence", min=1)


def tree_xml(
    goal: Sequence[str],
    palette: Sequence[str],
    attempts: int = ATTEMPTS.default,
    descriptions: Mapping[str, str] | None = None,
) -> str:
    """The BTCPP_format 4 XML: the goal's skills as a retried sequence, and the palette as
    TreeNodesModel.

    Args:
        goal: skill names to run in order (each must be in ``palette``).
        palette: every learned skill (one ``<Action ID=...>`` each in the TreeNodesModel).
        attempts: ``num_attempts`` of the retry around the sequence (>= 1).
        descriptions: optional ``skill -> text`` shown as the node's description in Groot2.
    """
    ATTEMPTS.check(attempts, "tree_xml.attempts")
    if not goal:
        raise ConfigError("goal: no skill to run")
    bad = [s for s in list(goal) + list(palette) if not _ID.match(s)]
    if bad:
        raise ConfigError(f"skill name {bad[0]!r} is not a valid BehaviorTree.CPP node ID")
    missing = [s for s in goal if s not in palette]
    if missing:
        raise UnknownNameError(f"goal skill {missing[0]!r} is not a learned skill (no arm yet)")
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": TREE_ID})
    tree = ET.SubElement(root, "BehaviorTree", {"ID": TREE_ID})
    retry = ET.SubElement(tree, "RetryUntilSuccessful", {"num_attempts": str(attempts)})
    seq = ET.SubElement(retry, "Sequence", {"name": "goal"})
    for s in goal:
        ET.SubElement(seq, s)
    model = ET.SubElement(root, "TreeNodesModel")
    for s in dict.fromkeys(palette):
        node = ET.SubElement(model, "Action", {"ID": s})
        text = (descriptions or {}).get(s)
        if text:
            ET.SubElement(node, "description").text = text
    ET.indent(root, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
