"""Names the learner gives to what it learns: one skill per unit effect,
``<feature>_to_<value>``."""

from __future__ import annotations

import re

_BAD = re.compile(r"[^A-Za-z0-9_]+")


def sanitize_token(text: str) -> str:
    """Turn arbitrary text into a name token of letters, digits and '_' (``pick-up`` -> ``pick_up``,
    ``2x`` -> ``n_2x``)."""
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
