"""A cold numba cache is announced once, before the first kernel compiles (issue 29 item 1): the
list of kernel modules is whole, the cache is found where numba keeps it, and the note is one
line, said once a process."""

from __future__ import annotations

import io
import re

import pytest

from ers7 import compiled
from tests.conftest import ROOT


def test_the_kernel_list_names_every_module_compiled_with_jit():
    found = set()
    for package in ("ers7", "fieldsim", "runtime", "vision", "behaviors", "lab", "learner"):
        for p in (ROOT / package).rglob("*.py"):
            text = p.read_text(encoding="utf-8")
            if p.name != "compiled.py" and re.search(r"^@jit\b", text, re.M):
                found.add(str(p.relative_to(ROOT)))
    assert found == set(compiled.KERNEL_MODULES)


@pytest.mark.skipif(not compiled.ENABLED, reason="the kernels are off (ERS7_COMPILED=0)")
def test_a_module_with_an_index_in_a_cache_folder_is_warm_and_one_without_is_cold(tmp_path):
    root = tmp_path / "checkout"
    for rel in compiled.KERNEL_MODULES:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("", encoding="utf-8")
    cache = tmp_path / "cache"
    assert compiled.uncached_kernels(root, [cache]) == list(compiled.KERNEL_MODULES)
    # beside the module, as numba writes it where it can
    body = root / "fieldsim" / "body_kernel.py"
    (body.parent / "__pycache__").mkdir()
    (body.parent / "__pycache__" / "body_kernel._attitude-154.py311.nbi").write_bytes(b"")
    # and in a cache folder, under numba's sub-folder name for the module's folder
    vision = root / "vision" / "pose_kernel.py"
    sub = cache / compiled._cache_subpath(vision)
    sub.mkdir(parents=True)
    (sub / "pose_kernel.pose-10.py311.nbi").write_bytes(b"")
    cold = compiled.uncached_kernels(root, [cache])
    assert "fieldsim/body_kernel.py" not in cold and "vision/pose_kernel.py" not in cold
    assert len(cold) == len(compiled.KERNEL_MODULES) - 2


def test_the_note_is_one_line_once_a_process(monkeypatch, tmp_path):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))  # a marker folder of the test's own
    monkeypatch.setattr(compiled, "_COLD_NOTED", [])
    monkeypatch.setattr(compiled, "uncached_kernels",  # the body kernel alone is cold
                        lambda modules=compiled.KERNEL_MODULES: [m for m in ["fieldsim/body_kernel.py"] if m in modules])
    out = io.StringIO()
    assert compiled.note_cold_cache(out) is True
    assert compiled.note_cold_cache(out) is False
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ers7: compiling the kernels once on this machine")
    # a kernel that loads from the cache says nothing, even while others are cold
    monkeypatch.setattr(compiled, "_COLD_NOTED", [])
    assert compiled.note_cold_cache(out, module_file=str(ROOT / "vision" / "pose_kernel.py")) is False
    assert compiled._COLD_NOTED == []  # and does not use up the process's one note
    # a second process of a pool, starting cold at the same time: the first one said it
    monkeypatch.setattr(compiled, "_COLD_NOTED", [])
    assert compiled.note_cold_cache(out) is False and len(out.getvalue().splitlines()) == 1
    monkeypatch.setattr(compiled, "_COLD_NOTED", [])
    monkeypatch.setattr(compiled, "uncached_kernels", lambda modules=compiled.KERNEL_MODULES: [])
    assert compiled.note_cold_cache(out) is False and len(out.getvalue().splitlines()) == 1
