"""``--video FILE`` and ``--snapshot FILE.png``: the camera view beside a top-down field view.

The left panel is the robot's camera (the last 208x160 YUV frame it was sent, x2); the right
panel is the field from above with the robot, the ball, their trajectories and the current
behaviour state.  It is drawn from ground truth, for people: nothing here reaches the runtime.
MP4 (OpenCV's ``mp4v``) or GIF (Pillow), chosen by extension; a frame every ``every_ticks``
ticks (default 4: 31.25 fps of robot time).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError

VIDEO_SUFFIXES = (".mp4", ".gif")
_PANEL_H = 320


def yuv_to_bgr(yuv: np.ndarray) -> np.ndarray:
    """BT.601 full-range YUV (H, W, 3) uint8, as the camera renders it, to BGR for OpenCV."""
    y = yuv[..., 0].astype(np.float32)
    u = yuv[..., 1].astype(np.float32) - 128.0
    v = yuv[..., 2].astype(np.float32) - 128.0
    r = y + 1.402 * v
    g = y - 0.344136 * u - 0.714136 * v
    b = y + 1.772 * u
    return np.clip(np.stack([b, g, r], axis=-1), 0, 255).astype(np.uint8)


class FieldView:
    """Top-down drawing of the field geometry (``fieldsim.field.FieldGeometry``)."""

    def __init__(self, geometry) -> None:
        import cv2

        self.geometry = geometry
        hl = geometry.spec.half_length_mm + geometry.spec.wall_thickness_mm + 250.0
        hw = geometry.spec.half_width_mm + geometry.spec.wall_thickness_mm + 250.0
        self.scale = (_PANEL_H - 20) / (2 * hw)
        self.w_px = int(2 * hl * self.scale) + 20
        self.h_px = _PANEL_H
        self.cx, self.cy = self.w_px / 2, self.h_px / 2
        img = np.zeros((self.h_px, self.w_px, 3), np.uint8)
        img[:] = (40, 40, 40)
        col = geometry.colours
        bgr = {k: (int(v[2]), int(v[1]), int(v[0])) for k, v in col.items()}
        carpet = np.array([self.px(p) for p in geometry.carpet_mm], np.int32)
        cv2.fillPoly(img, [carpet], bgr.get("carpet", (40, 120, 40)))
        for ln in geometry.lines:
            cv2.line(img, self.px(ln.a_mm), self.px(ln.b_mm), bgr.get(ln.colour, (255, 255, 255)),
                     max(1, int(ln.width_mm * self.scale)))
        for c in geometry.circles:
            cv2.circle(img, self.px(c.centre_mm), int(c.radius_mm * self.scale), bgr.get(c.colour, (255, 255, 255)),
                       max(1, int(c.width_mm * self.scale)))
        for s in geometry.solids:
            poly = np.array([self.px(p) for p in s.polygon_mm], np.int32)
            cv2.fillPoly(img, [poly], bgr.get(s.colour, (200, 200, 200)))
        for b in geometry.beacons:
            top = b.bands[-1].colour if b.bands else "white"
            cv2.circle(img, self.px(b.centre_mm), max(3, int(b.radius_mm * self.scale)),
                       bgr.get(top, (255, 0, 255)), -1)
        self.background = img

    def px(self, p_mm) -> tuple[int, int]:
        return int(round(self.cx + p_mm[0] * self.scale)), int(round(self.cy - p_mm[1] * self.scale))

    def draw(self, robot, ball, robot_track, ball_track, label: str) -> np.ndarray:
        import cv2

        img = self.background.copy()
        if len(ball_track) > 1:
            cv2.polylines(img, [np.array([self.px(p) for p in ball_track], np.int32)], False, (0, 140, 255), 1)
        if len(robot_track) > 1:
            cv2.polylines(img, [np.array([self.px(p) for p in robot_track], np.int32)], False, (255, 255, 0), 1)
        if ball is not None:
            cv2.circle(img, self.px(ball), max(2, int(42 * self.scale)), (0, 120, 255), -1)
        if robot is not None:
            x, y, th = robot
            c, s = math.cos(th), math.sin(th)
            body = [(x + c * dx - s * dy, y + s * dx + c * dy)
                    for dx, dy in ((130, 0), (-110, 60), (-110, -60))]
            cv2.fillPoly(img, [np.array([self.px(p) for p in body], np.int32)], (230, 230, 230))
            cv2.polylines(img, [np.array([self.px(p) for p in body], np.int32)], True, (0, 0, 0), 1)
        cv2.putText(img, label[:60], (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        return img


class OwnCamera:
    """A camera for the video alone, when the scenario's robot has none (no bus traffic, its own
    noise stream, so the run is the same with and without a video)."""

    def __init__(self, world, rng: np.random.Generator) -> None:
        from fieldsim.camera import CameraRenderer

        self.world = world
        self.rng = rng
        self.renderer = CameraRenderer(world.field.geometry, ball_radius_mm=world.ball.radius_mm)

    def frame(self, measured_rad) -> np.ndarray:
        from fieldsim.camera_pose import camera_pose_of_world

        pose = camera_pose_of_world(self.world, measured_rad)
        X, Y = self.world.robot.position
        return self.renderer.render(pose, (X, Y, self.world.robot.angle), self.world.ball.position_mm,
                                    self.rng).yuv


class RunRecorder:
    """Collects side-by-side frames during a run and writes the video and/or snapshot."""

    def __init__(self, geometry, *, video: str | Path | None = None, snapshot: str | Path | None = None,
                 every_ticks: int = 4) -> None:
        if video is not None and Path(video).suffix.lower() not in VIDEO_SUFFIXES:
            raise ConfigError(f"video file {str(video)!r}: extension must be one of {', '.join(VIDEO_SUFFIXES)}")
        if snapshot is not None and Path(snapshot).suffix.lower() != ".png":
            raise ConfigError(f"snapshot file {str(snapshot)!r} must end in .png")
        self.view = FieldView(geometry)
        self.video = Path(video) if video else None
        self.snapshot = Path(snapshot) if snapshot else None
        self.every_ticks = every_ticks
        self.frames: list[np.ndarray] = []
        self.last: np.ndarray | None = None
        self._robot_track: list = []
        self._ball_track: list = []
        self._camera = np.zeros((spec.CAMERA_HEIGHT_PX * 2, spec.CAMERA_WIDTH_PX * 2, 3), np.uint8)

    def on_tick(self, tick: int, ground_truth: dict, camera_yuv: np.ndarray | None, label: str) -> None:
        """Note this tick; ``camera_yuv`` is the newest camera frame (None: keep the last)."""
        import cv2

        if camera_yuv is not None:
            self._camera = cv2.resize(yuv_to_bgr(camera_yuv), (spec.CAMERA_WIDTH_PX * 2, spec.CAMERA_HEIGHT_PX * 2),
                                      interpolation=cv2.INTER_NEAREST)
        r, b = ground_truth.get("robot"), ground_truth.get("ball")
        robot = (r["x_mm"], r["y_mm"], r["heading_rad"]) if r else None
        ball = (b["x_mm"], b["y_mm"]) if b else None
        if tick % 8 == 0:
            if robot:
                self._robot_track.append(robot[:2])
            if ball:
                self._ball_track.append(ball)
        if tick % self.every_ticks:
            return
        top = self.view.draw(robot, ball, self._robot_track[-2000:], self._ball_track[-2000:],
                             f"t={tick * spec.TICK_S:6.2f} s  {label}")
        frame = np.concatenate([self._camera, top], axis=1)
        self.last = frame
        if self.video is not None:
            self.frames.append(frame)

    def close(self) -> dict:
        import cv2

        out = {}
        if self.snapshot is not None and self.last is not None:
            self.snapshot.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(self.snapshot), self.last)
            out["snapshot"] = str(self.snapshot)
        if self.video is not None and self.frames:
            self.video.parent.mkdir(parents=True, exist_ok=True)
            fps = 1.0 / (spec.TICK_S * self.every_ticks)
            if self.video.suffix.lower() == ".mp4":
                h, w = self.frames[0].shape[:2]
                vw = cv2.VideoWriter(str(self.video), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
                if not vw.isOpened():
                    raise ConfigError(f"OpenCV cannot write MP4 to {str(self.video)!r}; try a .gif")
                for f in self.frames:
                    vw.write(f)
                vw.release()
            else:
                from PIL import Image

                imgs = [Image.fromarray(f[..., ::-1]) for f in self.frames[::2]]  # GIFs get heavy: half rate
                imgs[0].save(self.video, save_all=True, append_images=imgs[1:], duration=int(2000 / fps), loop=0)
            out["video"] = str(self.video)
            out["video_frames"] = len(self.frames)
        return out
