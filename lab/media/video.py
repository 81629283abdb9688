"""``--video FILE`` and ``--snapshot FILE.png``: the camera view beside a top-down field view.

The left panel is the robot's camera (the last 208x160 YUV frame it was sent, x2); the middle
panel is the field from above: the robot, where its camera looks (the optical axis and the
horizontal field of view, ``spec.CAMERA_FOV_H_RAD``), the true ball, the ball the robot believes
in (its ball filter's estimate placed on the field with the robot's *true* pose, so the gap
between the two is the filter's error alone), trails of the last ``TRACK_POINTS`` positions that
fade with age, and the behaviour state; the right panel is the legend.  It is drawn from ground
truth and read-only looks at the runtime, for people: nothing here reaches the runtime.
A frame every ``every_ticks`` ticks (default 4: 31.25 fps of robot time), written as it is drawn,
so memory stays flat however long the run.  ``.mp4`` is H.264 (``yuv420p``, plays in a browser)
through the ffmpeg that the ``imageio-ffmpeg`` wheel bundles; without it, OpenCV's ``mp4v``
with a warning (browsers do not play that).  ``.gif`` is streamed through Pillow at half rate.
"""

from __future__ import annotations

import math
import subprocess
import tempfile
import warnings
from collections import deque
from fractions import Fraction
from pathlib import Path

import numpy as np

from ers7 import spec
from ers7.errors import ConfigError, Ers7Error

VIDEO_SUFFIXES = (".mp4", ".gif")
GIF_EVERY_FRAMES = 2  # GIFs get heavy (every frame whole, ~100 kB after LZW): half rate
TRACK_POINTS = 480  # trail points kept and drawn (one every 8 ticks: the last 31 s), oldest dimmest
TRAIL_SHADES = 6  # a trail is drawn in this many pieces, from 20 % to full strength
FOV_LENGTH_MM = 1500.0  # how far the field-of-view wedge reaches (the camera sees farther)
LEGEND_W_PX = 140
_PANEL_H = 320
# BGR colours of the field view, named once: the legend and the tests read them here
ROBOT_BGR = (230, 230, 230)
ROBOT_TRAIL_BGR = (255, 255, 0)
BALL_BGR = (0, 120, 255)
BALL_TRAIL_BGR = (0, 140, 255)
BELIEF_BGR = (255, 0, 255)
FOV_BGR = (0, 230, 255)
NO_H264 = ("no ffmpeg from imageio-ffmpeg: writing OpenCV's mp4v, which browsers do not play "
           "(pip install imageio-ffmpeg for H.264)")


class VideoError(Ers7Error):
    """The video encoder failed (ffmpeg exited, OpenCV or Pillow could not write); the message
    names the file."""


def yuv_to_bgr(yuv: np.ndarray) -> np.ndarray:
    """BT.601 full-range YUV (H, W, 3) uint8, as the camera renders it, to BGR for OpenCV.

    OpenCV's YCrCb is the same full-range BT.601 in (Y, V, U) order.  It is within 1 level of the
    rounded float formula (R = Y + 1.402 V', G = Y - 0.344136 U' - 0.714136 V', B = Y + 1.772 U')
    over a grid of Y, U, V, and within 1 of the float code it replaced (which truncated) on 960
    camera frames of the acquire scenario; 45 us a 208x160 frame instead of 170 us.
    """
    import cv2

    ycrcb = np.empty_like(yuv)
    cv2.mixChannels([yuv], [ycrcb], [0, 0, 1, 2, 2, 1])
    return cv2.cvtColor(ycrcb, cv2.COLOR_YCrCb2BGR)


class FieldView:
    """Top-down drawing of the field geometry (``fieldsim.field.FieldGeometry``)."""

    def __init__(self, geometry) -> None:
        import cv2

        self.geometry = geometry
        hl = geometry.spec.half_length_mm + geometry.spec.wall_thickness_mm + 250.0
        hw = geometry.spec.half_width_mm + geometry.spec.wall_thickness_mm + 250.0
        self.scale = (_PANEL_H - 20) / (2 * hw)
        w_px = int(2 * hl * self.scale) + 20
        self.w_px = w_px + w_px % 2  # H.264 in yuv420p needs an even width: a column on the right
        self.h_px = _PANEL_H
        self.cx, self.cy = w_px / 2, self.h_px / 2
        img = np.zeros((self.h_px, self.w_px, 3), np.uint8)
        img[:] = (40, 40, 40)
        col = geometry.colours
        bgr = {k: (int(v[2]), int(v[1]), int(v[0])) for k, v in col.items()}
        carpet = np.array([self.px(p) for p in geometry.carpet_mm], np.int32)
        self.carpet_bgr = bgr.get("carpet", (40, 120, 40))
        cv2.fillPoly(img, [carpet], self.carpet_bgr)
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

    def px_array(self, points_mm) -> np.ndarray:
        """``px`` of every point, as an (N, 2) int32 array (``np.rint`` rounds half to even, as
        ``round`` does): 2,000 track points in 0.2 ms instead of 3.5 ms."""
        p = np.asarray(points_mm, np.float64).reshape(-1, 2)
        xy = np.column_stack([self.cx + p[:, 0] * self.scale, self.cy - p[:, 1] * self.scale])
        return np.rint(xy).astype(np.int32)

    def draw(self, robot, ball, robot_track, ball_track, label: str, *, camera=None,
             believed=None) -> np.ndarray:
        """The field panel: ``robot`` (x_mm, y_mm, heading_rad), ``ball`` and ``believed`` (x_mm,
        y_mm), ``camera`` (x_mm, y_mm, yaw_rad of the optical axis), the tracks oldest first; any
        may be None."""
        import cv2

        img = self.background.copy()
        self._trail(img, ball_track, BALL_TRAIL_BGR)
        self._trail(img, robot_track, ROBOT_TRAIL_BGR)
        if camera is not None:
            x, y, yaw = camera
            half = spec.CAMERA_FOV_H_RAD / 2
            wedge = self.px_array([(x, y)] + [(x + FOV_LENGTH_MM * math.cos(yaw + a),
                                               y + FOV_LENGTH_MM * math.sin(yaw + a))
                                              for a in np.linspace(-half, half, 7)])
            lo, hi = wedge.min(axis=0), wedge.max(axis=0) + 1  # blend only the wedge's box: cheap
            x0, y0 = max(lo[0], 0), max(lo[1], 0)
            x1, y1 = min(hi[0], self.w_px), min(hi[1], self.h_px)
            if x1 > x0 and y1 > y0:
                roi = img[y0:y1, x0:x1]
                tint = roi.copy()
                cv2.fillPoly(tint, [wedge - (x0, y0)], FOV_BGR)
                cv2.addWeighted(tint, 0.3, roi, 0.7, 0.0, dst=roi)
            cv2.polylines(img, [wedge], True, FOV_BGR, 1, cv2.LINE_AA)
            cv2.line(img, self.px((x, y)), self.px((x + FOV_LENGTH_MM * math.cos(yaw),
                                                   y + FOV_LENGTH_MM * math.sin(yaw))), FOV_BGR, 1)
        r_ball = max(2, int(42 * self.scale))
        if believed is not None and ball is not None:  # the filter's error, under both balls
            cv2.line(img, self.px(ball), self.px(believed), BELIEF_BGR, 1)
        if ball is not None:
            cv2.circle(img, self.px(ball), r_ball, BALL_BGR, -1)
        if believed is not None:
            cv2.circle(img, self.px(believed), r_ball + 2, BELIEF_BGR, 2)
        if robot is not None:
            x, y, th = robot
            c, s = math.cos(th), math.sin(th)
            body = self.px_array([(x + c * dx - s * dy, y + s * dx + c * dy)
                                  for dx, dy in ((130, 0), (-110, 60), (-110, -60))])
            cv2.fillPoly(img, [body], ROBOT_BGR)
            cv2.polylines(img, [body], True, (0, 0, 0), 1)
        cv2.putText(img, label[:60], (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        return img

    def _trail(self, img: np.ndarray, track, bgr) -> None:
        """A track in ``TRAIL_SHADES`` pieces, each one shade stronger: from 20 % of ``bgr`` over
        the carpet (oldest) to ``bgr`` (newest); a piece shares its last point with the next."""
        import cv2

        n = len(track)
        if n < 2:
            return
        pts = self.px_array(track)
        edges = np.linspace(0, n - 1, TRAIL_SHADES + 1).round().astype(int)
        for k in range(TRAIL_SHADES):
            a, b = edges[k], edges[k + 1]
            if b > a:
                w = 0.2 + 0.8 * (k + 1) / TRAIL_SHADES
                shade = tuple(int(round(w * c + (1 - w) * f)) for c, f in zip(bgr, self.carpet_bgr))
                cv2.polylines(img, [pts[a:b + 1]], False, shade, 1)


def legend_panel(height_px: int = _PANEL_H, width_px: int = LEGEND_W_PX) -> np.ndarray:
    """The field view's legend, drawn once: a symbol and a name per thing drawn (BGR uint8)."""
    import cv2

    img = np.full((height_px, width_px, 3), 30, np.uint8)
    font, fs, white = cv2.FONT_HERSHEY_SIMPLEX, 0.36, (235, 235, 235)
    cv2.putText(img, "legend", (8, 18), font, 0.45, white, 1, cv2.LINE_AA)
    rows = ("robot (truth)", "camera axis, FOV", "ball (truth)", "believed ball",
            "robot trail", "ball trail", "trails fade with age")
    for i, text in enumerate(rows):
        y = 42 + 24 * i
        cv2.putText(img, text, (34, y + 4), font, fs, white, 1, cv2.LINE_AA)
        if i == 0:
            cv2.fillPoly(img, [np.array([(24, y), (10, y - 5), (10, y + 5)], np.int32)], ROBOT_BGR)
        elif i == 1:
            wedge = np.array([(8, y), (26, y - 7), (26, y + 7)], np.int32)
            cv2.fillPoly(img, [wedge], tuple(int(0.4 * c + 0.6 * 30) for c in FOV_BGR))
            cv2.polylines(img, [wedge], True, FOV_BGR, 1)
        elif i == 2:
            cv2.circle(img, (17, y), 4, BALL_BGR, -1)
        elif i == 3:
            cv2.circle(img, (17, y), 6, BELIEF_BGR, 2)
        elif i in (4, 5):
            bgr = ROBOT_TRAIL_BGR if i == 4 else BALL_TRAIL_BGR
            for k in range(3):
                w = 0.3 + 0.35 * k
                cv2.line(img, (8 + 6 * k, y), (14 + 6 * k, y), tuple(int(w * c + (1 - w) * 30) for c in bgr), 2)
    return img


#: what vision reported, drawn on the camera panel (BGR)
PERCEPT_BGR = (0, 255, 255)


def draw_percepts(camera_bgr: np.ndarray, percepts, scale: float = 2.0) -> np.ndarray:
    """The camera panel (the frame at ``scale``) with vision's report drawn on a copy: the ball's
    circle, each beacon's centroid and name, and how many goals it saw; unchanged without one."""
    import cv2

    if percepts is None:
        return camera_bgr
    img = camera_bgr.copy()
    b = percepts.ball
    if b is not None:
        c = (int(round(b.centre_px[0] * scale)), int(round(b.centre_px[1] * scale)))
        cv2.circle(img, c, max(3, int(round(b.radius_px * scale))), PERCEPT_BGR, 1, cv2.LINE_AA)
    for bc in percepts.beacons:
        u, v = int(round(bc.centroid_px[0] * scale)), int(round(bc.centroid_px[1] * scale))
        cv2.drawMarker(img, (u, v), PERCEPT_BGR, cv2.MARKER_CROSS, 10, 1)
        cv2.putText(img, bc.name.replace("beacon_", ""), (u + 6, v - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                    PERCEPT_BGR, 1, cv2.LINE_AA)
    seen = ["ball"] * (b is not None) + [f"{len(percepts.beacons)} beacon(s)"] * bool(percepts.beacons) \
        + [f"goal {g.colour}" for g in percepts.goals]
    cv2.putText(img, "vision: " + (", ".join(seen) or "nothing"), (6, img.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX,
                0.4, PERCEPT_BGR, 1, cv2.LINE_AA)
    return img


def camera_on_field(world, joints_rad) -> tuple[float, float, float]:
    """Where a :class:`~fieldsim.field_world.FieldWorld` robot's camera is and looks: (x_mm, y_mm)
    of the lens and the yaw (rad, field frame) of its optical axis projected on the carpet, from
    the robot's true pose and body attitude and the head angles of ``joints_rad`` (read only)."""
    from fieldsim.camera_pose import camera_pose_of_world

    pose = camera_pose_of_world(world, joints_rad)
    axis = pose.rotation[:, 0]  # the optical axis (camera x)
    return float(pose.position_mm[0]), float(pose.position_mm[1]), math.atan2(axis[1], axis[0])


def believed_ball_on_field(controller, robot) -> tuple[float, float] | None:
    """The ball the robot believes in, on the field (x_mm, y_mm): its ball filter's estimate
    (robot frame, from the body centre) placed with the robot's *true* pose ``robot`` (x_mm, y_mm,
    heading_rad); None when the controller has no perception, the filter has lost the ball, or
    ``robot`` is None.  Reads the filter's state, never updates it."""
    perception = controller.perception  # None: a blind robot (posture, walk)
    if perception is None or robot is None:
        return None
    b = perception.world.ball.state
    if not b.valid:
        return None
    x, y, th = robot
    c, s = math.cos(th), math.sin(th)
    return x + c * b.x_mm - s * b.y_mm, y + s * b.x_mm + c * b.y_mm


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


class VideoWriter:
    """Writes equal-sized BGR uint8 frames to one file as they come; ``close()`` (idempotent)
    finishes it.  Back ends fill ``_write`` and ``_finish``; ``frames`` counts frames in the file."""

    codec = ""

    def __init__(self, path: Path, width_px: int, height_px: int, fps: float) -> None:
        self.path, self.width_px, self.height_px, self.fps = path, width_px, height_px, fps
        self.frames = 0  # frames in the file so far
        self.closed = False

    def write(self, frame_bgr: np.ndarray) -> None:
        """Append one frame; raises ``ValueError`` for a frame of another size, ``VideoError``
        when the encoder fails."""
        if self.closed:
            raise VideoError(f"video {str(self.path)!r} is closed")
        if frame_bgr.shape != (self.height_px, self.width_px, 3) or frame_bgr.dtype != np.uint8:
            raise ValueError(f"video frame {frame_bgr.shape} {frame_bgr.dtype}: the video {str(self.path)!r} "
                             f"is ({self.height_px}, {self.width_px}, 3) uint8")
        if self._write(np.ascontiguousarray(frame_bgr)):
            self.frames += 1

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._finish()

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _write(self, frame_bgr: np.ndarray) -> bool:  # True: the frame went into the file
        raise NotImplementedError

    def _finish(self) -> None:
        raise NotImplementedError


class FfmpegH264Writer(VideoWriter):
    """H.264 MP4 (``libx264``, ``yuv420p``, ``+faststart``: plays in a browser): raw BGR frames piped
    to the ffmpeg binary that ``imageio-ffmpeg`` ships.  The pipe blocks when ffmpeg is behind, so
    at most a pipe buffer and x264's lookahead are held."""

    codec = "h264"

    def __init__(self, path: Path, width_px: int, height_px: int, fps: float, ffmpeg_exe: str) -> None:
        super().__init__(path, width_px, height_px, fps)
        if width_px % 2 or height_px % 2:
            raise ValueError(f"H.264 video {str(path)!r}: {width_px}x{height_px} px, both must be even")
        rate = Fraction(fps).limit_denominator(1000)
        self._log = tempfile.TemporaryFile()  # a file, not a pipe: ffmpeg never blocks on its stderr
        cmd = [ffmpeg_exe, "-hide_banner", "-loglevel", "error", "-y",
               "-f", "rawvideo", "-pix_fmt", "bgr24", "-s", f"{width_px}x{height_px}",
               "-r", f"{rate.numerator}/{rate.denominator}", "-i", "-",
               # ultrafast at crf 28: 1.9 ms of CPU a frame and 2.4 kB (veryfast crf 23: 5.1 ms, 4.1 kB),
               # 37 dB PSNR against veryfast crf 23; the encoder shares the 2 cores with the run
               "-an", "-c:v", "libx264", "-preset", "ultrafast", "-crf", "28", "-pix_fmt", "yuv420p",
               "-movflags", "+faststart", str(path)]
        try:
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log)
        except OSError as e:
            self._log.close()
            raise VideoError(f"cannot start ffmpeg ({ffmpeg_exe}) for {str(path)!r}: {e}") from e
        self._grow_pipe(width_px * height_px * 3)

    def _grow_pipe(self, frame_bytes: int) -> None:
        """Let the pipe hold a whole frame, up to Linux's default ceiling of 1 MiB (the pipe is
        64 kB): a write then returns at once while ffmpeg keeps up, instead of waiting for ffmpeg
        to be scheduled a dozen times a frame (the acquire video: 35 s -> 25 s)."""
        import fcntl

        try:
            fcntl.fcntl(self._proc.stdin.fileno(), fcntl.F_SETPIPE_SZ, min(frame_bytes, 1 << 20))
        except (AttributeError, OSError):
            pass  # not Linux, or a lower ceiling: the default pipe works, only with more waits

    def _write(self, frame_bgr: np.ndarray) -> bool:
        try:
            self._proc.stdin.write(frame_bgr.data)
        except (BrokenPipeError, ValueError) as e:
            self.closed = True
            self._stop()
            raise VideoError(f"ffmpeg stopped writing {str(self.path)!r}: {self._stderr()}") from e
        return True

    def _finish(self) -> None:
        if self._stop() != 0:
            raise VideoError(f"ffmpeg failed to write {str(self.path)!r} (exit {self._proc.returncode}): "
                             f"{self._stderr()}")
        self._log.close()

    def _stop(self) -> int:
        try:
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        try:
            return self._proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            return self._proc.wait()

    def _stderr(self) -> str:
        self._log.seek(0)
        text = self._log.read().decode(errors="replace").strip()
        return text[-500:] or "no message"


class OpenCvMp4vWriter(VideoWriter):
    """OpenCV's MPEG-4 Part 2 (``mp4v``) MP4: the fallback without ``imageio-ffmpeg`` (this
    opencv-python-headless has no H.264 encoder); desktop players show it, browsers do not."""

    codec = "mp4v"

    def __init__(self, path: Path, width_px: int, height_px: int, fps: float) -> None:
        import cv2

        super().__init__(path, width_px, height_px, fps)
        self._vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width_px, height_px))
        if not self._vw.isOpened():
            raise VideoError(f"OpenCV cannot write MP4 to {str(path)!r}; try a .gif")

    def _write(self, frame_bgr: np.ndarray) -> bool:
        self._vw.write(frame_bgr)
        return True

    def _finish(self) -> None:
        self._vw.release()


class GifWriter(VideoWriter):
    """Animated GIF, looping, every ``GIF_EVERY_FRAMES``-th frame, each quantised to its own
    256-colour palette and written at once with Pillow's frame-by-frame GIF helpers
    (``GifImagePlugin.getheader``/``getdata``); ``Image.save(save_all=True)`` would hold them all."""

    codec = "gif"

    def __init__(self, path: Path, width_px: int, height_px: int, fps: float) -> None:
        super().__init__(path, width_px, height_px, fps)
        self.duration_ms = int(1000 * GIF_EVERY_FRAMES / fps)
        self._offered = 0
        try:
            self._fp = open(path, "wb")
        except OSError as e:
            raise VideoError(f"cannot write GIF {str(path)!r}: {e}") from e

    def _write(self, frame_bgr: np.ndarray) -> bool:
        import cv2
        from PIL import GifImagePlugin, Image

        self._offered += 1
        if (self._offered - 1) % GIF_EVERY_FRAMES:
            return False
        im = Image.fromarray(cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2RGB)).quantize(256)
        if self.frames == 0:  # its palette is the global one; later frames carry their own
            header, _ = GifImagePlugin.getheader(im, info={"loop": 0, "duration": self.duration_ms})
            chunks = header + GifImagePlugin.getdata(im, duration=self.duration_ms)
        else:
            chunks = GifImagePlugin.getdata(im, duration=self.duration_ms, include_color_table=True)
        for c in chunks:
            self._fp.write(c)
        return True

    def _finish(self) -> None:
        self._fp.write(b";")  # the GIF trailer
        self._fp.close()


def check_video_path(path: str | Path) -> Path:
    """``path`` as a ``Path``; raises ``ConfigError`` unless its extension is one of ``VIDEO_SUFFIXES``."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(f"video file {str(path)!r}: extension must be one of {', '.join(VIDEO_SUFFIXES)}")
    return path


def open_video(path: str | Path, width_px: int, height_px: int, fps: float) -> VideoWriter:
    """The writer for ``path``'s extension (``VIDEO_SUFFIXES``); raises ``ConfigError`` for another.
    An ``.mp4`` without ``imageio-ffmpeg`` falls back to ``mp4v`` with a ``RuntimeWarning``."""
    path = check_video_path(path)
    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        return GifWriter(path, width_px, height_px, fps)
    try:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as e:
        warnings.warn(f"{NO_H264} ({e})", RuntimeWarning, stacklevel=2)
        return OpenCvMp4vWriter(path, width_px, height_px, fps)
    return FfmpegH264Writer(path, width_px, height_px, fps, exe)


class RunRecorder:
    """Draws side-by-side frames during a run, writes each to the video as it is drawn, and keeps
    the last for the snapshot; a context manager, ``close()`` (idempotent) finishes both."""

    def __init__(self, geometry, *, video: str | Path | None = None, snapshot: str | Path | None = None,
                 every_ticks: int = 4) -> None:
        if video is not None:
            check_video_path(video)
        if snapshot is not None and Path(snapshot).suffix.lower() != ".png":
            raise ConfigError(f"snapshot file {str(snapshot)!r} must end in .png")
        self.view = FieldView(geometry)
        self.video = Path(video) if video else None
        self.snapshot = Path(snapshot) if snapshot else None
        self.every_ticks = every_ticks
        self.fps = 1.0 / (spec.TICK_S * every_ticks)
        self.writer: VideoWriter | None = None  # opened on the first frame, when its size is known
        self.frames_drawn = 0  # side-by-side frames drawn (and offered to the video)
        self.last: np.ndarray | None = None
        self._robot_track: deque = deque(maxlen=TRACK_POINTS)
        self._ball_track: deque = deque(maxlen=TRACK_POINTS)
        self._camera = np.zeros((spec.CAMERA_HEIGHT_PX * 2, spec.CAMERA_WIDTH_PX * 2, 3), np.uint8)
        self._camera_yuv: np.ndarray | None = None  # newest frame, converted only when a frame is drawn
        self._legend = legend_panel()
        self._closed = False

    def on_tick(self, tick: int, ground_truth: dict, camera_yuv: np.ndarray | None, label: str, *,
                camera: tuple[float, float, float] | None = None,
                believed_ball: tuple[float, float] | None = None, percepts=None) -> None:
        """Note this tick; ``camera_yuv`` is the newest camera frame (None: keep the last), held as
        it is and converted when the next frame is drawn.  ``camera`` is where the camera is and
        looks (x_mm, y_mm, yaw_rad: :func:`camera_on_field`), ``believed_ball`` the robot's ball
        estimate on the field (x_mm, y_mm: :func:`believed_ball_on_field`); either may be None.
        ``percepts`` (:class:`vision.recognise.Percepts`, the robot's latest) are drawn on the
        camera panel: the ball's circle, each beacon's centroid and name, the goals seen."""
        import cv2

        if camera_yuv is not None:
            self._camera_yuv = camera_yuv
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
        if self._camera_yuv is not None:
            self._camera = cv2.resize(yuv_to_bgr(self._camera_yuv),
                                      (spec.CAMERA_WIDTH_PX * 2, spec.CAMERA_HEIGHT_PX * 2),
                                      interpolation=cv2.INTER_NEAREST)
            self._camera_yuv = None
        camera_panel = draw_percepts(self._camera, percepts)  # on a copy: the panel itself stays clean
        top = self.view.draw(robot, ball, self._robot_track, self._ball_track,
                             f"t={tick * spec.TICK_S:6.2f} s  {label}", camera=camera, believed=believed_ball)
        legend = self._legend.copy()
        if believed_ball is None:
            belief = "belief: no ball"
        elif ball is None:
            belief = "belief: ball"
        else:
            belief = f"belief off by {math.dist(ball, believed_ball):.0f} mm"
        cv2.putText(legend, belief, (8, _PANEL_H - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.36, BELIEF_BGR, 1, cv2.LINE_AA)
        frame = np.concatenate([camera_panel, top, legend], axis=1)
        self.last = frame
        self.frames_drawn += 1
        if self.video is not None:
            if self.writer is None:
                self.writer = open_video(self.video, frame.shape[1], frame.shape[0], self.fps)
            self.writer.write(frame)

    def close(self) -> dict:
        """Finish the video and write the snapshot; returns the report's video keys (``{}`` when
        called again)."""
        import cv2

        if self._closed:
            return {}
        self._closed = True
        out = {}
        if self.writer is not None:
            self.writer.close()
            out.update(video=str(self.video), video_frames=self.writer.frames, video_codec=self.writer.codec)
            if self.writer.codec == "mp4v":
                out["video_warning"] = NO_H264
        if self.snapshot is not None and self.last is not None:
            self.snapshot.parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(self.snapshot), self.last):  # OpenCV says False, never raises
                raise ConfigError(f"snapshot file {str(self.snapshot)!r}: could not be written")
            out["snapshot"] = str(self.snapshot)
        return out

    def __enter__(self) -> "RunRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
