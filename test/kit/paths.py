"""Where things are in this checkout, for tests: the repository root and its folders; ``load_file``
imports an example or a script by its path."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
SCRIPTS = REPO / "scripts"
CONFIG = REPO / "config"


def load_file(path: Path) -> ModuleType:
    """The Python file ``path`` (an example or a script, not a package module) imported as a module
    of its name."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
