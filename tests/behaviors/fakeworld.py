"""A tiny kinematic world for behaviour tests: a robot that moves as its leg request says, a
ball it can bump, knock, miss or hold, and sensors to match.  No physics, no randomness."""

from __future__ import annotations

import math

import numpy as np

from behaviors.testing import tick_input
from ers7 import spec
from runtime.motion import Stand, TurnInPlace, Walk
from runtime.percept_source import BallSighting, Pose2D
from runtime.world_model import LandmarkObservation

TILT_BLOCKED_RAD = math.radians(-50.0)


class FakeWorld:
    """Robot pose (mm, rad, field frame, centre at the origin) and a ball.  ``step(controller)``
    runs one 8 ms tick: sensors -> (every fourth tick) controller.update, a command buffer for the
    four ticks starting then -> move the robot by its leg request."""

    def __init__(self, robot=(-1000.0, 0.0, 0.0), ball=(0.0, 0.0), *, max_speed_mm_s=300.0,
                 yaw_per_turn_deg_rad_s=0.02, pocket_mm=170.0, knock_mm=260.0, body_mm=150.0,
                 visible_deg=100.0, landmarks=None):
        self.x, self.y, self.th = robot
        self.bx, self.by = ball
        self.v_max = max_speed_mm_s
        self.k_yaw = yaw_per_turn_deg_rad_s
        self.pocket_mm, self.knock_mm, self.body_mm = pocket_mm, knock_mm, body_mm
        self.visible_rad = math.radians(visible_deg)
        self.held = False
        self.tick = 0
        self.targets = np.zeros(15)
        self._buffer = np.zeros((spec.FRAMES_PER_BUFFER, 15))
        self.events: list[tuple[int, str]] = []   # ground truth, per trial
        self.last_truth: str | None = None
        self._head_mode = "posture"
        self._kicking = False
        self.battery_pct = 100.0
        self.accel = (0.0, 0.0, 9.81)
        self.paws = (True, True, True, True)
        self.landmarks = landmarks or {}         # name -> (x, y)
        self.frame_every = 4                     # ~30 Hz of 8 ms ticks
        self.percepts = FakePercepts(self)

    # --- geometry -------------------------------------------------------------------------

    def ball_rel(self):
        dx, dy = self.bx - self.x, self.by - self.y
        c, s = math.cos(self.th), math.sin(self.th)
        return dx * c + dy * s, -dx * s + dy * c

    def ball_polar(self):
        x, y = self.ball_rel()
        return math.hypot(x, y), math.atan2(y, x)

    def _push_ball(self, dist_mm, along_rad=None):
        d, b = self.ball_polar()
        a = self.th + (b if along_rad is None else along_rad)
        self.bx += dist_mm * math.cos(a)
        self.by += dist_mm * math.sin(a)

    # --- the tick -------------------------------------------------------------------------

    def step(self, controller):
        angles = self.targets.copy()
        if self.held:
            angles[12] = max(angles[12], TILT_BLOCKED_RAD)
        chest = 100.0 if self.held else 130.0
        inp = tick_input(self.tick, angles_rad=angles, chest_ir_mm=chest, accel_m_s2=self.accel,
                         paws=self.paws, battery_pct=self.battery_pct)
        self.percepts.sense(inp.sim_time_s)
        frame = self.tick % spec.FRAMES_PER_BUFFER
        if frame == 0:  # a command buffer for this tick and the next three
            self._buffer = controller.update(inp)
        self.targets = self._buffer[frame]
        self._physics(controller, 0.008)
        self.tick += 1
        return inp

    def _physics(self, controller, dt):
        st = controller.engine.status
        if st.head_mode == "capture" and self._head_mode != "capture":
            d, b = self.ball_polar()
            if d < self.pocket_mm and abs(b) < math.radians(20.0):
                self.held = True
                self.last_truth = "captured"
            elif d < self.knock_mm and abs(b) < math.radians(40.0):
                self._push_ball(400.0)
                self.last_truth = "knocked_by_head"
            else:
                self.last_truth = "missed"
        self._head_mode = st.head_mode
        if st.kick_active and not self._kicking and self.held:
            side = controller.motion.last_kick.direction
            self.held = False
            self._push_ball(800.0, along_rad=(math.pi / 2 if side == "left" else -math.pi / 2))
        self._kicking = st.kick_active
        req = controller.motion.leg_request
        v = w = 0.0
        if st.kick_active or req is None or isinstance(req, Stand):
            pass
        elif isinstance(req, Walk):
            v = req.speed_fraction * self.v_max
            w = self.k_yaw * req.turn_deg
        elif isinstance(req, TurnInPlace):
            w = req.rate_rad_s
        if self.accel[2] < 5.0:      # lying: no motion
            v = w = 0.0
        self.th += w * dt
        self.x += v * math.cos(self.th) * dt
        self.y += v * math.sin(self.th) * dt
        if self.held:
            self.bx = self.x + 130.0 * math.cos(self.th)
            self.by = self.y + 130.0 * math.sin(self.th)
        else:
            d, b = self.ball_polar()
            if d < self.body_mm:
                self._push_ball(400.0)
                self.last_truth = "bumped_by_body"

    def truth_hook(self, index, robot_outcome):
        t = self.last_truth
        self.last_truth = None
        if robot_outcome in ("lost_ball", "timeout", "fell", "stuck"):
            return robot_outcome
        return t

    def run(self, controller, max_ticks, until=None):
        for _ in range(max_ticks):
            self.step(controller)
            if controller.finished or (until is not None and until()):
                break


class FakePercepts:
    """Ball and landmark percepts from the fake world's geometry, a frame every 4 ticks."""

    perception = None  # no camera frames: the fake world senses by geometry

    def __init__(self, world: FakeWorld):
        self.w = world
        self._ball = BallSighting()
        self._marks: dict[str, LandmarkObservation] = {}
        self.blind = False
        self.landmark_slope_deg = 90.0
        self.landmark_offset_px = (0.0, 0.0)
        self.updates = 0

    def sense(self, t_s):
        w = self.w
        if w.tick % w.frame_every:
            return
        d, b = w.ball_polar()
        seen = not self.blind and not w.held and abs(b) < w.visible_rad and w.accel[2] > 5.0
        if seen:
            self._ball = BallSighting(True, d, b, t_s)
        elif self._ball.last_seen_s is None or t_s - self._ball.last_seen_s > 0.5:
            self._ball = BallSighting(False, self._ball.distance_mm, self._ball.bearing_rad,
                                      self._ball.last_seen_s)
        for name, (lx, ly) in w.landmarks.items():
            dx, dy = lx - w.x, ly - w.y
            c, s = math.cos(w.th), math.sin(w.th)
            x, y = dx * c + dy * s, -dx * s + dy * c
            bearing = math.atan2(y, x)
            if abs(bearing) < math.radians(30.0) and not self.blind:
                self._marks[name] = LandmarkObservation(name, t_s, math.hypot(x, y), bearing,
                                                        self.landmark_offset_px, self.landmark_slope_deg)

    def update(self, inp):
        self.updates += 1

    def ball(self):
        return self._ball

    def landmark(self, name):
        return self._marks.get(name)

    def pose(self):
        return Pose2D(self.w.x, self.w.y, self.w.th)
