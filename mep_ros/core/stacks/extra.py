"""The optional ``stacks`` extra: a one-line error naming it when one of its packages is not
installed."""

from __future__ import annotations

import importlib

from ..errors import ConfigError

EXTRA = "stacks"


def require(*modules: str) -> None:
    """Raise :class:`ConfigError` naming ``pip install 'mep_ros[stacks]'`` when one of ``modules``
    is missing."""
    for mod in modules:
        try:
            importlib.import_module(mod)
        except ImportError:
            raise ConfigError(
                f"this needs the optional package {mod.split('.')[0]!r}: "
                f"pip install 'mep_ros[{EXTRA}]'"
            ) from None
