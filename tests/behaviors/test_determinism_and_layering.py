"""Same inputs, same outputs; and the behaviours import neither fieldsim nor OpenCV."""

from __future__ import annotations

import ast
import subprocess
import sys

import numpy as np

from behaviors.acquisition_policy import AcquisitionPolicy5
from behaviors.controllers import GaitTrialController

from tests.conftest import ROOT
from .fakeworld import FakeWorld
from .helpers import GAIT, acquisition

MARKS = {"beacon_a": (-2000.0, 0.0), "beacon_b": (2000.0, 0.0)}


def _acquisition_run(seed):
    w = FakeWorld(robot=(-1200.0, 400.0, 2.0), body_mm=100.0)
    c, _, _ = acquisition(AcquisitionPolicy5.seed000_learned_gait_a(), w.percepts, seed=seed,
                          trials=5)
    targets = []
    for _ in range(40000):
        w.step(c)
        targets.append(w.targets)
        if c.finished:
            break
    return c.results_json(), [r.to_dict() for r in c.transitions], np.array(targets)


def test_two_acquisition_runs_with_the_same_seed_are_identical_bit_for_bit():
    a, b = _acquisition_run(7), _acquisition_run(7)
    assert a[0] == b[0] and a[1] == b[1]
    assert np.array_equal(a[2], b[2])
    assert len(a[1]) > 20


def test_the_seed_is_the_only_randomness_it_changes_the_search():
    runs = {s: _acquisition_run(s)[1] for s in range(4)}
    assert len({str(v) for v in runs.values()}) > 1


def test_two_gait_trials_are_identical():
    out = []
    for _ in range(2):
        w = FakeWorld(robot=(-1500.0, 0.0, 0.0), landmarks=MARKS)
        c = GaitTrialController(GAIT, w.percepts)
        w.run(c, 20000)
        out.append((c.results_json(), c.report_dict()))
    assert out[0] == out[1]


def test_behaviors_import_neither_fieldsim_nor_opencv_nor_the_wall_clock():
    for path in (ROOT / "behaviors").rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
        assert not names & {"fieldsim", "cv2", "time", "datetime", "random"}, (path, names)
    code = ("import importlib, pkgutil, sys, behaviors\n"
            "for m in pkgutil.walk_packages(behaviors.__path__, 'behaviors.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('fieldsim', 'cv2'))\n"
            "print(bad); sys.exit(1 if bad else 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
