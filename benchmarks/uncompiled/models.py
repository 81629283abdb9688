"""Per-call cost (µs) of the scalar models through their public calls, for comparing checkouts.

Issue 27's measurement of the kernels run as Python: run it with ``ERS7_COMPILED=0`` (or without,
for the compiled cost) on each checkout in turn, alternated, and take the best of the runs; the
checkout measured is the one on ``PYTHONPATH`` (this file may be another's)::

    cd CHECKOUT && ERS7_COMPILED=0 PYTHONPATH=CHECKOUT .venv/bin/python benchmarks/uncompiled/models.py

Only public calls are timed (``BodyModel.step``, ``ServoBank``, ``camera_pose_in_field`` and
``blur_from_poses``, ``ers7.kinematics``, ``RowCodec``), so one script runs on the code before
and after the interpreted twins were deleted.  Prints one JSON object (best of 5 repeats each).
Wall clock on purpose: this measures cost, it drives no behaviour.
"""

from __future__ import annotations

import json
import time

import numpy as np

from ers7 import compiled, kinematics, spec
from ers7.contract import default_codec
from fieldsim import camera_pose
from fieldsim.body import BodyModel
from fieldsim.servo import ServoBank
from tests.fieldsim.trot import Trot, cycle_table


def best_us(fn, n: int, repeats: int = 5) -> float:
    """Best per-call time (µs) of ``fn(n)``, which makes ``n`` calls, over ``repeats`` runs."""
    fn(max(1, n // 10))  # warm: first calls, caches
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(n)
        times.append(time.perf_counter() - t0)
    return round(min(times) / n * 1e6, 2)


def main() -> None:
    rng = np.random.default_rng(1)
    table = cycle_table(Trot())
    qs = [np.asarray(table[k % len(table)]) + rng.normal(0, 0.01, 12) for k in range(400)]
    out = {"compiled": compiled.ENABLED}

    def body(n):
        b = BodyModel()
        for k in range(n):
            b.step(qs[k % 400], 0.008)
    out["body_step_us"] = best_us(body, 2000)

    bank = ServoBank(np.random.default_rng(0))
    cmds = [np.r_[q, 0.1, 0.2, 0.3] for q in qs]
    loads = [rng.normal(0, 0.3, 12) for _ in range(400)]
    row, lo, hi = np.zeros(18), np.array(spec.JOINT_MIN_RAD), np.array(spec.JOINT_MAX_RAD)

    def servo(n):
        for k in range(n):
            bank.command(cmds[k % 400])
            bank.set_load(loads[k % 400])
            bank.step(0.008)
            bank.read_state(row, lo, hi)
    out["servo_tick_us"] = best_us(servo, 3000)

    basis = kinematics.ground_axes(0.05, -0.03)

    def pose(n):
        prev = None
        for k in range(n):
            p = camera_pose.camera_pose_in_field((100.0 + k, 50.0), 0.3, basis, 110.0, (-0.2, 0.1 * (k % 7), 0.05))
            if prev is not None:
                camera_pose.blur_from_poses(prev, p, 0.033, 0.01)
            prev = p
    out["camera_pose_and_blur_us"] = best_us(pose, 3000)

    q0 = qs[0]
    feet = kinematics.foot_positions_list(q0)
    targets, angles = np.asarray(feet).ravel().tolist(), [0.0] * 12
    out["foot_positions_list_us"] = best_us(lambda n: [kinematics.foot_positions_list(q0) for _ in range(n)], 5000)
    out["plane_slopes_us"] = best_us(lambda n: [kinematics.plane_slopes(feet) for _ in range(n)], 5000)
    out["ground_axes_us"] = best_us(lambda n: [kinematics.ground_axes(0.05, -0.03) for _ in range(n)], 5000)
    out["head_pose_us"] = best_us(lambda n: [kinematics.head_pose(-0.2, 0.3, 0.1) for _ in range(n)], 5000)
    out["leg_ik_into_us"] = best_us(lambda n: [kinematics.leg_ik_into(targets, angles) for _ in range(n)], 3000)

    rc = default_codec().message("JointState").rows()
    rows = np.zeros((4, rc.n))
    rows[:, 0] = range(4)
    frames = rc.seal_rows(rows, 7)
    frame = bytearray(frames[0].tobytes())
    out["codec_seal_4rows_us"] = best_us(lambda n: [rc.seal_rows(rows, 7) for _ in range(n)], 2000)
    out["codec_receive_us"] = best_us(lambda n: [rc.receive(frame) for _ in range(n)], 3000)
    # before issue 27, check_rows returned None uncompiled (a burst was checked frame by frame)
    out["codec_check_4rows_us"] = best_us(lambda n: [rc.check_rows(frames, 7) for _ in range(n)], 2000)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
