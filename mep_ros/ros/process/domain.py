"""The one rule for a DDS domain id (``ROS_DOMAIN_ID``): an integer 0..232, checked by every node
and by ``mep run``.

RTPS (Fast DDS defaults) puts a participant on UDP ports 7400 + 250 * domain + d (d = 0, 1, 10 or
11)
+ 2 * participant_id, at most 65535: domain 232 still has room for participant ids 0..62
(7400 + 58000 + 11 + 124 = 65535; a run has about 6), 233 has none (Fast DDS then fails with
"Calculated port number is too high"). On Linux, domains 102..214 reach into the ephemeral port
range (32768-60999 by default), where another program's outgoing port can occasionally clash;
ROS 2 recommends 0..101, but every id up to 232 works. No ROS import here.
"""

from __future__ import annotations

import os

from mep_ros.core.errors import ConfigError

#: The highest DDS domain id (see the module doc).
MAX_DOMAIN_ID = 232


def valid_domain(text: str) -> bool:
    """Whether ``text`` is a domain id 0..232 written in decimal digits."""
    return text.isascii() and text.isdigit() and int(text) <= MAX_DOMAIN_ID


def check_domain_id(value: int, what: str = "--domain-id") -> int:
    """``value`` if in 0..232, else :class:`ConfigError` naming ``what``."""
    if not 0 <= int(value) <= MAX_DOMAIN_ID:
        raise ConfigError(
            f"{what} {value}: expected 0..{MAX_DOMAIN_ID} (a higher domain's DDS ports would "
            "exceed 65535)"
        )
    return int(value)


def env_domain_id(hint: str = "") -> int | None:
    """``$ROS_DOMAIN_ID`` as an int (``None`` when unset or empty).

    Raises:
        ConfigError: set but not an integer 0..232 (``hint`` is appended to the message).
    """
    env = os.environ.get("ROS_DOMAIN_ID", "")
    if not env:
        return None
    if not valid_domain(env):
        raise ConfigError(
            f"ROS_DOMAIN_ID={env[:40]!r}: expected an integer 0..{MAX_DOMAIN_ID} "
            f"(a higher domain's DDS ports would exceed 65535){hint}"
        )
    return int(env)
