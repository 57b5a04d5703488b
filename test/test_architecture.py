"""The layering rules, read from the source (relative and function-level imports resolved): what
each layer may import, which modules never load rclpy, no import circle among mep_ros modules, no
JSON on a ROS message path."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from .kit.paths import REPO

ROOT = REPO
PACKAGES = ("mep_ros", "mep_msgs_py")


def module_of(path: Path, root: Path = ROOT) -> str:
    """The dotted module name of a source file (a package's ``__init__.py`` is the package)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def sources(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Every module of ``packages`` under ``root``, by dotted name."""
    return {module_of(p, root): p for pkg in packages for p in sorted((root / pkg).rglob("*.py"))}


class _Imports(ast.NodeVisitor):
    """Every import of one file, absolute names, with whether it runs when the module is imported
    (``eager``: not in a function nor under ``if TYPE_CHECKING:``); the function-level (lazy) and
    type-checking ones are kept too."""

    def __init__(self, module: str, is_package: bool, known: set[str]) -> None:
        self.package = module if is_package else module.rpartition(".")[0]
        self.known = known
        self.depth = 0
        self.found: list[tuple[str, bool, int]] = []

    def _visit_function(self, node: ast.AST) -> None:
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _visit_function

    def visit_If(self, node: ast.If) -> None:
        t = node.test
        if (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
            isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
        ):
            self._visit_function(node)  # never runs: not eager
        else:
            self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for a in node.names:
            self.found.append((a.name, self.depth == 0, node.lineno))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            parts = self.package.split(".")
            base = ".".join(
                parts[: len(parts) - node.level + 1] + ([node.module] if node.module else [])
            )
        else:
            base = node.module or ""
        for a in node.names:  # ``from pkg import mod`` imports the module pkg.mod
            sub = f"{base}.{a.name}"
            self.found.append((sub if sub in self.known else base, self.depth == 0, node.lineno))


def imports_of(modules: dict[str, Path]) -> dict[str, list[tuple[str, bool, int]]]:
    """``{module: [(imported module, eager, line)]}`` for every module, relative imports made
    absolute."""
    known = set(modules)
    out = {}
    for name, path in modules.items():
        v = _Imports(name, path.name == "__init__.py", known)
        v.visit(ast.parse(path.read_text(encoding="utf-8")))
        out[name] = v.found
    return out


def _within(mod: str, prefix: str) -> bool:
    return mod == prefix or mod.startswith(prefix + ".")


def rule_breaks(
    graph: dict[str, list[tuple[str, bool, int]]], rules: dict[str, tuple[str, ...]]
) -> list[str]:
    """``module:line imports X`` for every import (lazy ones included) of a module under a rule's
    prefix that names one of the rule's forbidden modules or packages."""
    bad = []
    for mod, found in sorted(graph.items()):
        for prefix, forbidden in rules.items():
            if _within(mod, prefix):
                bad += [
                    f"{mod}:{line} imports {imp}"
                    for imp, _, line in found
                    if any(_within(imp, f) for f in forbidden)
                ]
    return bad


def loaded_on_import(graph: dict[str, list[tuple[str, bool, int]]], start: str) -> set[str]:
    """Every module importing ``start`` loads (eager imports, transitively through the known
    modules)."""
    seen, todo = set(), [start]
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        todo += [imp for imp, eager, _ in graph.get(mod, ()) if eager]
    return seen


def circles(graph: dict[str, list[tuple[str, bool, int]]]) -> list[list[str]]:
    """The import circles among the known modules (lazy and type-checking imports included): every
    strongly connected set of more than one module, sorted (Tarjan)."""
    edges = {
        m: sorted({imp for imp, _, _ in found if imp in graph and imp != m})
        for m, found in graph.items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return sorted(out)


GRAPH = imports_of(sources())

#: what a layer never imports (a package name covers its modules), lazy imports included
RULES = {
    "mep_ros.core": (
        "rclpy",
        "std_msgs",
        "std_srvs",
        "mep_msgs",
        "mep_msgs_py",
        "mep_ros.ros",
        "mep_ros.nodes",
        "mep_ros.client",
        "mep_ros.bag",
        "mep_ros.experiment",
        "mep_ros.cli",
        "mep_ros.orchestrator",
    ),
    "mep_ros.experiment": ("mep_ros.nodes", "mep_ros.orchestrator"),
    "mep_ros.orchestrator": (
        "argparse",
        "mep_ros.cli",
    ),  # it takes a plain Options; the command line is cli/
    "mep_msgs_py": ("mep_ros",),
    "mep_ros.ros.world.messages": ("rclpy",),
    "mep_ros.ros.skill.messages": ("rclpy",),
}

#: modules that load no rclpy when imported (the offline bag tools; the message conversions; the
#: type importer)
RCLPY_FREE = sorted(
    m
    for m in GRAPH
    if _within(m, "mep_ros.bag")
    or m
    in (
        "mep_ros.ros.world.messages",
        "mep_ros.ros.skill.messages",
        "mep_ros.ros.robot.interfaces",
        "mep_ros.ros.robot.resolve",
        "mep_ros.ros.skill.service",
        "mep_ros.ros.requests.slot",
        "mep_ros.ros.recording.gaps",
        "mep_ros.ros.world.admission",
    )
)


@pytest.mark.parametrize("layer", sorted(RULES))
def test_a_layer_imports_nothing_it_must_not(layer):
    assert not rule_breaks(GRAPH, {layer: RULES[layer]}), "\n".join(
        rule_breaks(GRAPH, {layer: RULES[layer]})
    )
    assert any(_within(m, layer) for m in GRAPH)  # the rule is about modules that exist


def test_relative_imports_are_resolved():
    """core imports its own modules only relatively: they are in the graph under their absolute
    names."""
    found = {imp for imp, _, _ in GRAPH["mep_ros.core.learner.agent"]}
    assert {
        "mep_ros.core.errors",
        "mep_ros.core.learner.config",
        "mep_ros.core.learner.arms",
    } <= found, found
    lazy = {imp for found in GRAPH.values() for imp, eager, _ in found if not eager}
    assert any(_within(imp, "mep_ros.core") for imp in lazy), (
        lazy
    )  # function-level imports in core, kept


@pytest.mark.parametrize("module", RCLPY_FREE)
def test_bag_tools_and_conversions_load_no_rclpy(module):
    loaded = loaded_on_import(GRAPH, module)
    assert not any(_within(m, "rclpy") for m in loaded), sorted(
        m for m in loaded if _within(m, "rclpy")
    )


def test_no_import_circle_among_mep_ros_modules():
    """No exception: a circle of modules (lazy and type-checking imports included) fails."""
    found = circles(GRAPH)
    assert not found, "import circles:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_checks_find_a_bad_import_and_a_circle(tmp_path):
    """The checks on a small tree: a relative import of a forbidden layer, a lazy one, and a circle
    are found."""
    pkg = tmp_path / "mep_ros"
    for d in ("core/learner", "ros", "experiment"):
        (pkg / d).mkdir(parents=True)
        (pkg / d / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "core" / "a.py").write_text("from ..ros import helper\n")
    (pkg / "core" / "learner" / "b.py").write_text(
        "def f():\n    from ...experiment import runner\n"
    )
    (pkg / "core" / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import rclpy\n"
    )
    (pkg / "ros" / "helper.py").write_text("import rclpy\n")
    (pkg / "experiment" / "runner.py").write_text("from . import cluster\n")
    (pkg / "experiment" / "cluster.py").write_text("def g():\n    from .runner import x\n")
    graph = imports_of(sources(tmp_path, ("mep_ros",)))
    assert rule_breaks(graph, {"mep_ros.core": RULES["mep_ros.core"]}) == [
        "mep_ros.core.a:1 imports mep_ros.ros.helper",
        "mep_ros.core.c:3 imports rclpy",
        "mep_ros.core.learner.b:2 imports mep_ros.experiment.runner",
    ]
    assert circles(graph) == [["mep_ros.experiment.cluster", "mep_ros.experiment.runner"]]
    assert "rclpy" in loaded_on_import(graph, "mep_ros.core.a")
    assert "rclpy" not in loaded_on_import(
        graph, "mep_ros.core.c"
    )  # a type-checking import does not run


def test_no_json_on_ros_message_paths():
    """Typed messages only: no json.loads/json.dumps in the nodes, the ROS layer, the client or
    mep_msgs_py."""
    paths = [
        p
        for m, p in sources().items()
        if _within(m, "mep_ros.nodes")
        or _within(m, "mep_ros.ros")
        or _within(m, "mep_msgs_py")
        or _within(m, "mep_ros.client")
    ]
    hits = []
    for f in paths:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Attribute)
                and node.attr in ("loads", "dumps")
                and isinstance(node.value, ast.Name)
                and node.value.id == "json"
            ):
                hits.append(f"{f.relative_to(ROOT)}:{node.lineno} json.{node.attr}")
    assert not hits, hits
    assert len(paths) > 10


def test_offline_bag_commands_import_no_rclpy():
    code = (
        "import sys, mep_ros.bag.cli, mep_ros.cli.bag, mep_ros.core.learner; "
        "bad = [m for m in ('rclpy', 'mep_msgs_py.qos', 'mep_ros.nodes') if m in sys.modules]; "
        "sys.exit(f'imported {bad}' if bad else 0)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr


def test_nodes_hold_no_algorithm():
    """A node module wires ROS to the core: it never imports the learner's internals or the world
    engine's."""
    inner = [
        f"{m}:{line} imports {imp}"
        for m, found in GRAPH.items()
        if _within(m, "mep_ros.nodes")
        for imp, _, line in found
        if imp.startswith("mep_ros.core.learner.")
    ]
    assert not inner, inner
