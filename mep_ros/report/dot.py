"""Graphviz's ``dot`` program: DOT text drawn as PNG or SVG bytes, or as an inline ``<svg>``."""

from __future__ import annotations

import shutil

from mep_ros.core.errors import ConfigError


def have_dot() -> bool:
    """Whether Graphviz's ``dot`` program is installed (PNG and SVG need it; DOT text does not)."""
    return shutil.which("dot") is not None


def render(source: str, fmt: str) -> bytes:
    """DOT source drawn by Graphviz's ``dot`` as ``png`` or ``svg`` bytes.

    Raises:
        ConfigError: ``dot`` is not installed, or it failed (its first line of error).
    """
    import graphviz

    if not have_dot():
        raise ConfigError(
            f"drawing {fmt.upper()} needs Graphviz's dot program, which is not installed "
            "(Debian: apt-get install graphviz); write .dot instead"
        )
    try:
        return graphviz.Source(source).pipe(format=fmt, engine="dot")
    except (graphviz.ExecutableNotFound, graphviz.CalledProcessError, OSError) as e:
        first = (str(e).strip().splitlines() or ["?"])[0]
        raise ConfigError(f"graphviz dot failed: {first[:200]}") from e


def svg_inline(source: str) -> str:
    """The graph as an ``<svg>`` element to put in an HTML page (no XML prolog, no DOCTYPE)."""
    text = render(source, "svg").decode("utf-8")
    start = text.find("<svg")
    return text[start:] if start >= 0 else text
