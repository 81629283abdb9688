"""The house's floors: which package may import which, and no import cycles between modules.

The graph is read from the source (``ast``), every import counted wherever it is written --
module level or inside a function -- because a function-level import is still a dependency,
only a hidden one.  ``from pkg import name`` is an edge to ``pkg.name`` when that is a module,
else to ``pkg``.  Two more kinds of reference count for the floors but not for cycles, because
neither runs at import time: a ``"module:attr"`` string (a factory a registry imports later,
like the optimisers' lazy registry) and an import under ``if TYPE_CHECKING:``.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys

import pytest
from pathlib import Path

from tests.conftest import ROOT

#: the floors, bottom up; a package may import itself and the packages listed for it, nothing else
ALLOWED = {
    "ers7": set(),                                   # the ground: what an ERS-7 is, and its bus contract
    "vision": {"ers7"},
    "fieldsim": {"ers7", "vision"},                  # the world and the hardware
    "runtime": {"ers7", "vision"},                   # the onboard software
    "behaviors": {"ers7", "vision", "runtime"},
    "learner": {"ers7"},
    "lab": {"ers7", "vision", "fieldsim", "runtime", "behaviors", "learner"},   # the experimenter's bench
}
PACKAGES = tuple(ALLOWED)
#: lab's rooms, bottom up: a room may import itself, the rooms listed for it and the shared
#: modules (lab.paths, lab.process); the session is the base, the command line the roof
ROOMS = {
    "lab.sim": set(),                                            # scenarios, kinds, the session
    "lab.media": {"lab.sim"},                                    # recordings, replay, export, video
    "lab.experiments": {"lab.sim", "lab.media"},                 # learning tasks, layered experiments
    "lab.gym": {"lab.sim", "lab.media", "lab.experiments"},      # the Gymnasium environments
    "lab.bench": {"lab.sim", "lab.media", "lab.experiments"},    # the benchmarks
    "lab.cli": {"lab.sim", "lab.media", "lab.experiments", "lab.gym", "lab.bench"},
}
SHARED_LAB = {"lab", "lab.paths", "lab.process"}
FACTORY_PATH = re.compile(r"^[a-z_][a-z0-9_]*(\.[a-z_][a-z0-9_]*)*:[A-Za-z_][A-Za-z0-9_.]*$")


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules(root: Path = ROOT) -> dict[str, Path]:
    return {module_name(p, root): p for pkg in PACKAGES for p in sorted((root / pkg).rglob("*.py"))}


def _type_checking_only(tree: ast.AST) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` blocks."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def import_graph(modules: dict[str, Path], *, references: bool = True) -> dict[str, set[str]]:
    """Module -> the project modules it imports (anywhere in its source); with ``references``,
    also those it names by factory path or imports only for type checking."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        here = name.split(".") if is_pkg else name.split(".")[:-1]
        targets: set[str] = set()
        tree = ast.parse(path.read_text(), str(path))
        typing_only = set() if references else _type_checking_only(tree)
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = here[: len(here) - (node.level - 1)]
                    base = ".".join(anchor + ([base] if base else []))
                for a in node.names:
                    sub = f"{base}.{a.name}" if base else a.name
                    targets.add(sub if sub in modules else base)
            elif (references and isinstance(node, ast.Constant) and isinstance(node.value, str)
                  and FACTORY_PATH.match(node.value)):
                # "module:attr" names a factory to import later (a registry entry): still an edge
                targets.add(node.value.split(":")[0])
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def forbidden_edges(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for src, targets in sorted(graph.items()):
        a = src.split(".")[0]
        for dst in sorted(targets):
            b = dst.split(".")[0]
            if b != a and b not in ALLOWED[a]:
                bad.append(f"{src} -> {dst}")
    return bad


MODULES = project_modules()
GRAPH = import_graph(MODULES)                       # every reference: for the floors
IMPORTS = import_graph(MODULES, references=False)   # what runs at import time: for cycles


def test_every_package_imports_only_the_floors_below_it():
    bad = forbidden_edges(GRAPH)
    assert not bad, "imports that point up or sideways:\n" + "\n".join(bad)


def room_of(module: str) -> str | None:
    """``lab.sim`` for ``lab.sim.kinds.walk``; None outside lab's rooms."""
    parts = module.split(".")
    if parts[0] != "lab" or len(parts) < 2:
        return None
    name = ".".join(parts[:2])
    return name if name in ROOMS else None


def forbidden_room_edges(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for src, targets in sorted(graph.items()):
        a = room_of(src)
        if a is None and src.split(".")[0] == "lab" and src not in SHARED_LAB:
            bad.append(f"{src}: a lab module outside every room")
            continue
        for dst in sorted(targets):
            b = room_of(dst)
            if dst.split(".")[0] != "lab" or dst in SHARED_LAB or b == a:
                continue
            if a is None or b not in ROOMS[a]:
                bad.append(f"{src} -> {dst}")
    return bad


def test_every_lab_room_imports_only_the_rooms_below_it():
    bad = forbidden_room_edges(GRAPH)
    assert not bad, "lab imports that point up or sideways between rooms:\n" + "\n".join(bad)


def test_the_shared_lab_modules_import_no_room():
    bad = [f"{m} -> {t}" for m in sorted(SHARED_LAB & set(GRAPH)) for t in sorted(GRAPH[m]) if room_of(t)]
    assert not bad, bad


def test_the_room_checker_sees_an_edge_up():
    graph = {"lab.sim.run": {"lab.media.observers"}, "lab.media.observers": {"lab.sim.session"},
             "lab.stray": set(), "lab.paths": set()}
    assert forbidden_room_edges(graph) == ["lab.sim.run -> lab.media.observers",
                                           "lab.stray: a lab module outside every room"]


def test_no_import_cycle_between_modules():
    found = cycles(IMPORTS)
    assert not found, "import cycles (function-level imports included):\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_graph_sees_function_level_and_relative_imports(tmp_path):
    # the checker itself: a hidden function-level import and a relative import both make edges,
    # and a two-module cycle through them is found
    pkg = tmp_path / "lab"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from lab.b import g\n    return g\n")
    (pkg / "b.py").write_text("from . import a\n\ndef g():\n    return a\n")
    (pkg / "c.py").write_text('REGISTRY = {"x": "lab.a:f"}\n')
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from lab.c import REGISTRY\n")
    mods = {module_name(p, tmp_path): p for p in sorted(pkg.rglob("*.py"))}
    graph = import_graph(mods)
    assert graph["lab.a"] == {"lab.b"} and graph["lab.b"] == {"lab.a"}
    assert graph["lab.c"] == {"lab.a"}  # a factory named by its import path
    assert graph["lab.d"] == {"lab.c"}  # a type-checking import
    assert cycles(graph) == [["lab.a", "lab.b"]]
    imports = import_graph(mods, references=False)
    assert imports["lab.c"] == set() and imports["lab.d"] == set()


def test_ground_modules_are_only_the_robot_and_its_contract():
    ground = sorted(m for m in GRAPH if m.split(".")[0] == "ers7")
    # ers7.files: the atomic write every floor needs (vision, learner, lab); only the ground is shared
    # ers7.__main__: `python -m ers7`, which runs the installed console script by its entry point
    # ers7.compiled, ers7.kinematics_kernel: the kernels' switch and numba settings, and the
    # kinematics compiled once for both the body model (fieldsim) and the leg odometry (runtime)
    allowed = {"ers7", "ers7.errors", "ers7.spec", "ers7.kinematics", "ers7.validation", "ers7.files",
               "ers7.__main__", "ers7.compiled", "ers7.kinematics_kernel"}
    extra = [m for m in ground if m not in allowed and not m.startswith("ers7.contract")]
    assert not extra, f"ers7/ is the ground (errors, spec, kinematics, contract); these belong above: {extra}"


@pytest.mark.parametrize("packages,forbidden", [
    (("runtime", "behaviors"), ("fieldsim", "lab", "cv2", "ray")),   # onboard software: no simulator
    (("learner",), ("fieldsim", "runtime", "behaviors", "lab", "ray")),  # the learner knows no robot
])
def test_importing_every_module_of_a_floor_loads_nothing_above_or_beside_it(packages, forbidden):
    code = (
        "import importlib, pkgutil, sys\n"
        f"for name in {packages!r}:\n"
        "    pkg = importlib.import_module(name)\n"
        "    for m in pkgutil.walk_packages(pkg.__path__, name + '.'):\n"
        "        if not m.name.endswith('__main__'):\n"
        "            importlib.import_module(m.name)\n"
        f"bad = sorted(k for k in sys.modules if k.split('.')[0] in {forbidden!r})\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
