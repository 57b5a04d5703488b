"""Conversion between mep messages and ``std_msgs/msg/String`` (the only ROS-facing part of mep_msgs_py)."""

from __future__ import annotations

from typing import TypeVar

from std_msgs.msg import String

from .messages import Message, decode, encode

M = TypeVar("M", bound=Message)


def to_string_msg(msg: Message) -> String:
    """A ``std_msgs/msg/String`` holding the JSON of ``msg``."""
    return String(data=encode(msg))


def from_string_msg(msg: String, expected: type[M] | None = None) -> M:
    """Decode the JSON in a ``std_msgs/msg/String`` (raises MessageError naming the bad field)."""
    return decode(msg.data, expected)
