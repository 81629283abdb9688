"""The architecture's one hard rule: the runtime never imports fieldsim (and vice versa)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from .conftest import ROOT


def imported_modules(package: str) -> dict[str, set[str]]:
    out = {}
    for path in (ROOT / package).rglob("*.py"):
        names = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
        out[str(path.relative_to(ROOT))] = names
    return out


@pytest.mark.parametrize("package,forbidden", [("runtime", "fieldsim"), ("behaviors", "fieldsim"),
                                                ("vision", "fieldsim"), ("learner", "fieldsim"),
                                                ("fieldsim", "runtime")])
def test_no_source_file_imports_the_other_side(package, forbidden):
    bad = {f: sorted(n for n in names if n == forbidden or n.startswith(forbidden + "."))
           for f, names in imported_modules(package).items()}
    bad = {f: n for f, n in bad.items() if n}
    assert not bad, f"{package} must not import {forbidden}: {bad}"


def test_importing_every_runtime_module_loads_no_fieldsim_opencv_or_ray():
    code = (
        "import importlib, pkgutil, sys, runtime\n"
        "for m in pkgutil.walk_packages(runtime.__path__, 'runtime.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('fieldsim', 'cv2', 'ray'))\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_launcher_is_where_both_sides_meet():
    names = imported_modules("ers7")["ers7/launcher.py"]
    assert any(n.startswith("fieldsim") for n in names) and any(n.startswith("runtime") for n in names)
