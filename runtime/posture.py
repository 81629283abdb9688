"""Scripted postures (stand, sit, look around, lower the head) and how well the servos tracked them.

A :class:`PostureScript` is a list of keyframes: move to a pose over ``move_s`` seconds (a smooth
cosine blend, slowed down if a joint would exceed its maximum speed), then hold it for
``hold_s``.  :class:`PostureController` plays a script through the link and measures tracking
from the robot's own joint sensors: the error at tick n is the measured angle minus the command
sent at tick n-1 (the servos have had one 8 ms frame to follow it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_number
from runtime.frames import BufferInput
from runtime.link import hold_targets


@dataclass(frozen=True)
class Keyframe:
    name: str
    pose_rad: tuple[float, ...]  # 15 joint targets, JOINT_NAMES order
    move_s: float
    hold_s: float

    def __post_init__(self) -> None:
        if len(self.pose_rad) != spec.JOINT_COUNT:
            raise ConfigError(f"keyframe {self.name!r}: {len(self.pose_rad)} angles, expected {spec.JOINT_COUNT}")
        for key in ("move_s", "hold_s"):
            check_number(f"Keyframe({self.name!r})", key, getattr(self, key), lo=0.0)


def pose_from_degrees(name: str, joints_deg: dict, base_rad=None) -> tuple[float, ...]:
    """A 15-joint pose from ``{joint or leg group: degrees}``; unnamed joints keep ``base_rad``.

    Keys are joint names (``lf_knee``), or ``legs_front_<joint>`` / ``legs_hind_<joint>`` /
    ``legs_<joint>`` for both legs of a pair or all four.  Raises ``ConfigError`` naming a bad key.
    """
    pose = list(np.zeros(spec.JOINT_COUNT) if base_rad is None else base_rad)
    for key, deg in joints_deg.items():
        check_number(f"pose {name!r}", key, deg)
        if key in spec.JOINT_NAMES:
            targets = [key]
        else:
            group, _, joint = key.rpartition("_")
            legs = {"legs_front": ("lf", "rf"), "legs_hind": ("lh", "rh"),
                    "legs": spec.LEGS}.get(group)
            if legs is None or joint not in spec.LEG_JOINTS:
                raise ConfigError(f"pose {name!r}: unknown joint {key!r}; valid: joint names "
                                  f"{', '.join(spec.JOINT_NAMES)} or legs[_front|_hind]_<rotator|abductor|knee>")
            targets = [f"{leg}_{joint}" for leg in legs]
        for t in targets:
            pose[spec.joint_index(t)] = math.radians(deg)
    return tuple(float(v) for v in pose)


@dataclass
class PostureScript:
    keyframes: list[Keyframe]

    def __post_init__(self) -> None:
        if not self.keyframes:
            raise ConfigError("a posture script needs at least one keyframe")


@dataclass
class TrackingReport:
    ticks: int = 0
    max_error_rad: float = 0.0
    sum_sq_error: float = 0.0
    samples: int = 0
    per_joint_max_rad: np.ndarray = field(default_factory=lambda: np.zeros(spec.JOINT_COUNT))
    servo_fault_ticks: int = 0
    keyframes_done: list[str] = field(default_factory=list)

    @property
    def rms_error_rad(self) -> float:
        return math.sqrt(self.sum_sq_error / self.samples) if self.samples else 0.0

    def as_dict(self) -> dict:
        return {
            "ticks": self.ticks,
            "max_tracking_error_rad": round(self.max_error_rad, 6),
            "rms_tracking_error_rad": round(self.rms_error_rad, 6),
            "per_joint_max_tracking_error_rad": {n: round(float(v), 6)
                                                 for n, v in zip(spec.JOINT_NAMES, self.per_joint_max_rad)},
            "servo_fault_ticks": self.servo_fault_ticks,
            "keyframes_done": list(self.keyframes_done),
        }


class PostureController:
    """Plays a :class:`PostureScript`; see the module docstring.  ``finished`` after the last hold."""

    perception = None  # a posture script is blind
    state_path = "posture"

    def __init__(self, script: PostureScript) -> None:
        self.script = script
        self.report = TrackingReport()
        self.finished = False
        self.link_lost = False
        self._k = 0
        self._from = np.zeros(spec.JOINT_COUNT)
        self._seg_start_s: float | None = None
        self._seg_move_s = 0.0
        self._sent: dict[int, np.ndarray] = {}  # frame tick -> setpoint sent for it, until scored
        self._resume = False

    def _begin_segment(self, t_s: float, from_rad: np.ndarray) -> None:
        kf = self.script.keyframes[self._k]
        self._from = from_rad
        self._seg_start_s = t_s
        # slow the move down so no joint has to exceed its maximum speed (cosine blend peaks at
        # pi/2 x the mean speed), with a 20 % margin
        delta = np.abs(np.array(kf.pose_rad) - from_rad)
        need = float(np.max(delta / np.array(spec.JOINT_MAX_SPEED_RAD_S))) * math.pi / 2 * 1.2
        self._seg_move_s = max(kf.move_s, need)

    def update(self, inp: BufferInput) -> np.ndarray | None:
        if self.finished:
            return None
        self._score(inp)
        measured = inp.joints.angles_rad
        rows = []
        for k, t in zip(inp.frame_ticks, inp.frame_times_s):
            cmd = self._frame_target(t, measured) if not self.finished else rows[-1]
            self._sent[k] = cmd
            rows.append(cmd)
        return np.array(rows)

    def _score(self, inp: BufferInput) -> None:
        """Tracking error of each sample against the setpoint of the frame before it (the one
        the servos were following when the sample was taken)."""
        rep = self.report
        for joints, _ in inp.samples:
            rep.ticks += 1
            if joints.fault_bits:
                rep.servo_fault_ticks += 1
            cmd = self._sent.pop(joints.tick - 1, None)
            if cmd is not None:
                err = np.abs(joints.angles_rad - cmd)
                rep.max_error_rad = max(rep.max_error_rad, float(err.max()))
                rep.sum_sq_error += float(err @ err)
                rep.samples += err.size
                np.maximum(rep.per_joint_max_rad, err, out=rep.per_joint_max_rad)
        for k in [k for k in self._sent if k < inp.tick]:  # played before any sample saw them
            del self._sent[k]

    def _frame_target(self, t: float, measured: np.ndarray) -> np.ndarray:
        """The script's setpoint at sim time ``t`` (s); sets ``finished`` after the last hold."""
        if self._seg_start_s is None or self._resume:
            # start, or resume after a link loss: blend from where the joints really are
            self._begin_segment(t, hold_targets(measured))
            self._resume = False
        kf = self.script.keyframes[self._k]
        elapsed = t - self._seg_start_s
        if elapsed >= self._seg_move_s + kf.hold_s:
            self.report.keyframes_done.append(kf.name)
            self._k += 1
            if self._k == len(self.script.keyframes):
                self.finished = True
                return np.array(kf.pose_rad)
            self._begin_segment(t, np.array(kf.pose_rad))
            kf = self.script.keyframes[self._k]
            elapsed = 0.0
        s = 1.0 if self._seg_move_s == 0 else min(1.0, elapsed / self._seg_move_s)
        w = 0.5 - 0.5 * math.cos(math.pi * s)
        return self._from + w * (np.array(kf.pose_rad) - self._from)

    def report_dict(self) -> dict:
        return self.report.as_dict()

    def on_link_lost(self) -> None:
        self.link_lost = True
        self._sent.clear()  # no command is in force; do not score tracking across the gap

    def on_link_restored(self) -> None:
        self.link_lost = False
        self._resume = True
