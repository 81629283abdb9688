"""The ERS-7 head camera: 208x160 YUV frames of the RoboCup field from the camera's pose.

Rendering is a per-pixel ray cast, vectorised with numpy over precomputed pixel directions:

* every ray is tested against the carpet plane; a floor hit inside the field is carpet or a
  painted line (axis-aligned segments and the centre circle, culled to the visible floor);
* rays that leave the field's floor plan (the octagon of walls and corner triangles, convex)
  hit the inner wall face where they leave it, or pass over it; rays through a goal mouth go on
  into the goal box (coloured side and back walls, carpet floor);
* beacons (two-band cylinders outside the side walls) and the ball (a sphere) are exact
  ray-cylinder and ray-sphere tests inside their projected bounding boxes, kept only where they
  are nearer than what the depth buffer already holds -- so occlusion is correct both ways
  (walls hide the bands behind them, the ball hides the wall behind it).

Then an object-id image becomes YUV through a palette (with a per-frame lighting gain from the
camera's position on the field and a fixed vignette), is smeared along the image motion of the
exposure (1/100 s, Sony's default shutter) and gets Gaussian sensor noise.

Departures from a real camera (modelling choices): the robot's own body, other robots and the
top faces of walls (never seen from below 300 mm) are not drawn; motion blur is one linear
kernel from the image motion at the image centre (a rolling head smears the edges more than
this); lighting varies per frame with the camera's field position, not per pixel.

Ground truth per object (visible pixels, box, true distance and bearing from the robot) comes
back only when ``truth=True`` -- the channel tests, benchmarks and calibration use; it is never
written into the frame.

>>> import numpy as np
>>> r = CameraRenderer()
>>> pose = CameraPoseField(np.array([-1000.0, 0.0, 200.0]), np.eye(3))
>>> f = r.render(pose, robot=(-1000.0, 0.0, 0.0), ball_mm=(0.0, 0.0), rng=np.random.default_rng(0))
>>> f.yuv.shape, f.yuv.dtype.name
((160, 208, 3), 'uint8')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ers7 import spec
from ers7.errors import ConfigError

from .body import head_point, head_pose
from .field import COLOURS, FieldGeometry, FieldSpec

#: Colour of whatever lies beyond the walls (the room): a dim warm grey (assumption).
ROOM_RGB = (85, 80, 72)
#: Sony's default shutter: the exposure over which camera motion smears the image.
EXPOSURE_S = 0.01

# object ids of the id image; beacons follow at BEACON0 + 3 * k + band (0 white base, 1, 2)
BACKGROUND, CARPET, LINE, WALL, GOAL_YELLOW, GOAL_SKY_BLUE, BALL, BEACON0 = range(8)


def rgb_to_yuv(rgb) -> tuple[int, int, int]:
    """ITU-R BT.601 full-range YUV of an RGB colour (0-255), as the ERS-7's camera delivers."""
    r, g, b = (float(c) for c in rgb)
    y = 0.299 * r + 0.587 * g + 0.114 * b
    u = -0.169 * r - 0.331 * g + 0.5 * b + 128.0
    v = 0.5 * r - 0.419 * g - 0.081 * b + 128.0
    return tuple(int(min(255, max(0, round(c)))) for c in (y, u, v))


@dataclass(frozen=True)
class CameraParams:
    """Image effects (modelling assumptions; the ERS-7's noise figures are not public).

    ``noise_y``/``noise_uv``: Gaussian sensor noise (YUV levels, 1 sigma).  ``light_gain``:
    brightness varies by up to this fraction across the field.  ``vignette``: relative
    brightness loss in the image corners.  ``exposure_s``: shutter time the blur integrates.
    """

    noise_y: float = 4.0
    noise_uv: float = 3.0
    light_gain: float = 0.08
    vignette: float = 0.12
    exposure_s: float = EXPOSURE_S

    def __post_init__(self) -> None:
        for name in ("noise_y", "noise_uv", "light_gain", "vignette", "exposure_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"camera {name} must be >= 0, got {v!r}")
        if self.light_gain >= 0.5 or self.vignette >= 0.5:
            raise ConfigError(f"camera light_gain {self.light_gain!r} and vignette "
                              f"{self.vignette!r} must be below 0.5 (mild)")


@dataclass(frozen=True)
class CameraPoseField:
    """The camera in the field frame: position (mm) and rotation (columns = camera x, y, z)."""

    position_mm: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class ObjectTruth:
    """Ground truth of one object in one frame (tests, benchmarks and calibration only).

    ``visible_px``: pixels showing it; ``box_px``: (u0, v0, u1, v1) inclusive or None;
    ``distance_mm``/``bearing_rad``: from the robot's body centre on the carpet, bearing from
    its heading (+ left); ``whole``: entirely in the image and unoccluded (beacons: both
    coloured bands).
    """

    name: str
    visible_px: int
    box_px: tuple[int, int, int, int] | None
    distance_mm: float
    bearing_rad: float
    whole: bool


@dataclass(frozen=True)
class RenderedFrame:
    """A rendered frame: ``yuv`` (H, W, 3) uint8, and ground truth when it was asked for."""

    yuv: np.ndarray
    object_ids: np.ndarray | None = None
    truth: dict[str, ObjectTruth] | None = None


def camera_pose_in_field(robot_xy_mm, heading_rad: float, basis, height_mm: float,
                         head_rad) -> CameraPoseField:
    """Compose the camera's field pose from the robot's field pose, its body attitude (the body
    model's ``basis`` = up, forward, left in the body frame, and height) and the head angles
    (tilt1, pan, tilt2 -- the *measured* ones, so camera and runtime agree)."""
    pose = head_pose(float(head_rad[0]), float(head_rad[1]), float(head_rad[2]))
    cam = head_point(pose, (spec.CAMERA_FROM_TILT2_MM[0], 0.0, spec.CAMERA_FROM_TILT2_MM[1]))
    up, fwd, left = (np.asarray(v, dtype=float) for v in basis)
    M = np.array([fwd, left, up])  # body -> robot ground frame
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    H = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p = H @ (M @ np.asarray(cam))
    p += (robot_xy_mm[0], robot_xy_mm[1], height_mm)
    R = H @ M @ np.array(pose[1]).T
    return CameraPoseField(p, R)


def camera_pose_of_world(world, joints_rad) -> CameraPoseField:
    """The camera pose of a :class:`~fieldsim.field_world.FieldWorld` with measured joints."""
    up, fwd, left = world.body.basis
    X, Y = world.robot.position
    q = np.asarray(joints_rad, dtype=float)
    return camera_pose_in_field((X, Y), world.robot.angle, (up, fwd, left),
                                world.body.height_mm, q[12:15])


class CameraRenderer:
    """Renders :class:`RenderedFrame` s of a field (see the module docstring).

    Deterministic: noise comes from the generator passed to :meth:`render`.  Raises
    ``ConfigError`` for bad parameters.
    """

    def __init__(self, geometry: FieldGeometry | None = None, params: CameraParams = CameraParams(),
                 width_px: int = spec.CAMERA_WIDTH_PX, height_px: int = spec.CAMERA_HEIGHT_PX,
                 noise_seed: int = 12345, ball_radius_mm: float = 42.0) -> None:
        if not (math.isfinite(ball_radius_mm) and ball_radius_mm > 0):
            raise ConfigError(f"camera ball_radius_mm must be positive, got {ball_radius_mm!r}")
        self.ball_radius_mm = float(ball_radius_mm)
        self.geometry = geometry if geometry is not None else FieldGeometry.build(FieldSpec())
        self.params = params
        self.W, self.H = width_px, height_px
        self.fx = (width_px / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
        self.fy = (height_px / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
        self.cx, self.cy = width_px / 2, height_px / 2
        u = np.arange(width_px) + 0.5
        v = np.arange(height_px) + 0.5
        uu, vv = np.meshgrid(u, v)
        d = np.empty((height_px * width_px, 3), dtype=np.float32)
        d[:, 0] = 1.0
        d[:, 1] = ((self.cx - uu) / self.fx).ravel()
        d[:, 2] = ((self.cy - vv) / self.fy).ravel()
        self._dirs = d
        self._dirs_t = np.ascontiguousarray(d.T)
        s = self.geometry.spec
        self._s = s
        hl, hw, cl = s.half_length_mm, s.half_width_mm, s.corner_leg_mm
        k = 1.0 / math.sqrt(2.0)
        # floor-plan octagon as half-planes n.p <= d (edges 0, 1 are the end walls)
        self._edge_n = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [k, k], [k, -k], [-k, k], [-k, -k]],
                                dtype=np.float32)
        self._edge_d = np.array([hl, hl, hw, hw] + [(hl + hw - cl) * k] * 4, dtype=np.float32)
        self.beacons = self.geometry.beacons
        self.n_ids = BEACON0 + 3 * len(self.beacons)
        self._material = ["room", "carpet", "white", "white", "yellow", "sky_blue", "orange"]
        for b in self.beacons:
            self._material += [band.colour for band in b.bands]
        rgb = dict(COLOURS, room=ROOM_RGB)
        self._yuv0 = np.array([rgb_to_yuv(rgb[m]) for m in self._material], dtype=np.float32)
        # a fixed vignette, subtracted from Y (the camera's lens and sensor, not the scene)
        r2 = (((uu - self.cx) / self.cx) ** 2 + ((vv - self.cy) / self.cy) ** 2) / 2.0
        vig = np.zeros((height_px, width_px, 3), dtype=np.uint8)
        vig[:, :, 0] = np.round(params.vignette * 200.0 * r2).astype(np.uint8)
        self._vignette = vig
        # A bank of Gaussian noise, drawn once; each frame takes a window at a random offset
        # (drawing 100k normals per frame would cost more than the whole render).
        nrng = np.random.default_rng(noise_seed)
        n = height_px * width_px * 3
        bank = nrng.normal(0.0, 1.0, (2 * n,)).reshape(-1, 3) * np.array(
            [params.noise_y, params.noise_uv, params.noise_uv])
        bank = np.round(bank).astype(np.int16).ravel()
        self._noise_pos = np.clip(bank, 0, 255).astype(np.uint8)
        self._noise_neg = np.clip(-bank, 0, 255).astype(np.uint8)
        self._lines = [(ln.a_mm, ln.b_mm, ln.width_mm) for ln in self.geometry.lines]
        for ln in self._lines:
            (ax, ay), (bx, by), _ = ln
            if ax != bx and ay != by:
                raise ConfigError(f"camera renders axis-aligned lines only, got {ln!r}")

    # --- pieces -------------------------------------------------------------------------------
    def _floor(self, gx, gy):
        """Object ids (CARPET or LINE) of floor points inside the field."""
        ids = np.full(gx.shape, CARPET, dtype=np.uint8)
        if gx.size == 0:
            return ids
        x0, x1, y0, y1 = gx.min(), gx.max(), gy.min(), gy.max()
        paint = np.zeros(gx.shape, dtype=bool)
        for (ax, ay), (bx, by), w in self._lines:
            h = w / 2
            lx0, lx1 = min(ax, bx) - h, max(ax, bx) + h
            ly0, ly1 = min(ay, by) - h, max(ay, by) + h
            if lx1 < x0 or lx0 > x1 or ly1 < y0 or ly0 > y1:
                continue  # not in the visible floor
            paint |= (gx >= lx0) & (gx <= lx1) & (gy >= ly0) & (gy <= ly1)
        for c in self.geometry.circles:
            (ccx, ccy), r, h = c.centre_mm, c.radius_mm, c.width_mm / 2
            if ccx + r + h < x0 or ccx - r - h > x1 or ccy + r + h < y0 or ccy - r - h > y1:
                continue
            d2 = (gx - ccx) ** 2 + (gy - ccy) ** 2
            paint |= (d2 >= (r - h) ** 2) & (d2 <= (r + h) ** 2)
        ids[paint] = LINE
        return ids

    def _bbox(self, Rt, c, pts):
        """Image bounding box (v0, v1, u0, u1) of world points, clipped; None when off-image."""
        loc = (pts - c) @ Rt.T
        if np.any(loc[:, 0] <= 1.0):
            if np.all(loc[:, 0] <= 1.0):
                return None
            return 0, self.H, 0, self.W  # straddles the camera plane: test the whole image
        u = self.cx - self.fx * loc[:, 1] / loc[:, 0]
        v = self.cy - self.fy * loc[:, 2] / loc[:, 0]
        u0, u1 = max(0, int(math.floor(u.min()))), min(self.W, int(math.ceil(u.max())) + 1)
        v0, v1 = max(0, int(math.floor(v.min()))), min(self.H, int(math.ceil(v.max())) + 1)
        if u0 >= u1 or v0 >= v1:
            return None
        return v0, v1, u0, u1

    # --- one frame ----------------------------------------------------------------------------
    def render(self, pose: CameraPoseField, robot, ball_mm, rng: np.random.Generator,
               blur_px=(0.0, 0.0), truth: bool = False) -> RenderedFrame:
        """Render one frame.

        ``robot`` = (x_mm, y_mm, heading_rad) (only for ground-truth distance and bearing);
        ``ball_mm`` = ball centre (x, y) on the carpet; ``blur_px`` = image motion (du, dv) in
        pixels over the exposure.  Raises ``ValueError`` for a non-finite pose.
        """
        c = np.asarray(pose.position_mm, dtype=np.float64)
        R = np.asarray(pose.rotation, dtype=np.float64)
        if c.shape != (3,) or R.shape != (3, 3) or not (np.all(np.isfinite(c)) and np.all(np.isfinite(R))):
            raise ValueError(f"camera pose must be a finite (3,) position and 3x3 rotation, got "
                             f"{pose!r}")
        H, W, s = self.H, self.W, self._s
        N = H * W
        # planar (3, N) directions: contiguous rows make every op below a fast ufunc pass
        Dp = R.astype(np.float32) @ self._dirs_t
        dx, dy, dz = Dp[0], Dp[1], Dp[2]
        cx, cy, cz = (float(v) for v in c)
        oid = np.zeros(N, dtype=np.uint8)
        depth = np.full(N, np.inf, dtype=np.float32)

        # floor inside the field
        g = np.flatnonzero(dz < -1e-6)
        tg = np.float32(-cz) / dz[g]
        gx = cx + tg * dx[g]
        gy = cy + tg * dy[g]
        ax, ay = np.abs(gx), np.abs(gy)
        inside = (ax <= s.half_length_mm) & (ay <= s.half_width_mm) & (
            ax + ay <= s.half_length_mm + s.half_width_mm - s.corner_leg_mm)
        gi = g[inside]
        oid[gi] = self._floor(gx[inside], gy[inside])
        depth[gi] = tg[inside]

        # everything else leaves the floor plan through a wall face, a goal mouth or over a wall
        rest = np.ones(N, dtype=bool)
        rest[gi] = False
        r_idx = np.flatnonzero(rest)
        if r_idx.size:
            rdx, rdy, rdz = dx[r_idx], dy[r_idx], dz[r_idx]
            t = np.full(r_idx.size, np.inf, dtype=np.float32)
            edge = np.zeros(r_idx.size, dtype=np.int8)
            for e in range(8):
                nx, ny = (float(v) for v in self._edge_n[e])
                nd = nx * rdx + ny * rdy
                num = float(self._edge_d[e]) - (nx * cx + ny * cy)
                with np.errstate(divide="ignore", invalid="ignore"):
                    te = np.where(nd > 1e-9, num / nd, np.inf)
                better = te < t
                t = np.where(better, te, t)
                edge[better] = e
            z = cz + t * rdz
            hy = cy + t * rdy
            low = z < s.wall_height_mm
            mouth = low & (edge <= 1) & (np.abs(hy) < s.goal_width_mm / 2)
            wall = low & ~mouth
            oid[r_idx[wall]] = WALL
            depth[r_idx[wall]] = t[wall]
            m_idx = r_idx[mouth]
            if m_idx.size:
                self._goal(m_idx, edge[mouth], Dp, c, oid, depth)

        D3 = np.moveaxis(Dp.reshape(3, H, W), 0, -1)
        img_ids = oid.reshape(H, W)
        depth2 = depth.reshape(H, W)
        Rt = R.T
        beacon_whole = {}
        for k, b in enumerate(self.beacons):
            beacon_whole[b.name] = self._beacon(k, b, Rt, c, D3, img_ids, depth2)
        ball_whole = self._ball(ball_mm, Rt, c, D3, img_ids, depth2)

        # colour: palette with the field-position lighting gain, vignette, blur, noise
        p = self.params
        gain = 1.0 + p.light_gain * math.cos(math.pi * cx / s.length_mm * 2.0) * math.cos(
            math.pi * cy / s.width_mm)
        pal = self._yuv0.copy()
        pal[:, 0] *= gain
        pal = np.clip(np.round(pal), 0, 255).astype(np.uint8)
        lut = np.zeros((256, 3), dtype=np.uint8)
        lut[:len(pal)] = pal
        yuv = cv2.merge([cv2.LUT(img_ids, lut[:, i].copy()) for i in range(3)])
        yuv = cv2.subtract(yuv, self._vignette)
        yuv = self._blur(yuv, blur_px)
        off = int(rng.integers(0, self._noise_pos.size - N * 3 + 1) // 3 * 3)
        yuv = cv2.add(yuv, self._noise_pos[off:off + N * 3].reshape(H, W, 3))
        yuv = cv2.subtract(yuv, self._noise_neg[off:off + N * 3].reshape(H, W, 3))
        if not truth:
            return RenderedFrame(yuv)
        return RenderedFrame(yuv, img_ids.copy(),
                             self._truth(img_ids, robot, ball_mm, beacon_whole, ball_whole))

    def _goal(self, m_idx, edge, D, c, oid, depth) -> None:
        """Rays through a goal mouth: the goal's carpet floor, its coloured walls, or over them."""
        s = self._s
        cx, cy, cz = (float(v) for v in c)
        sx = np.where(edge == 0, 1.0, -1.0).astype(np.float32)
        dx, dy, dz = D[0, m_idx], D[1, m_idx], D[2, m_idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_back = np.where(np.abs(dx) > 1e-9, (sx * (s.half_length_mm + s.goal_depth_mm) - cx) / dx, np.inf)
            t_side = np.where(np.abs(dy) > 1e-9, (np.sign(dy) * s.goal_width_mm / 2 - cy) / dy, np.inf)
            t_floor = np.where(dz < -1e-9, -cz / dz, np.inf)
        t2 = np.minimum(t_back, t_side)
        z2 = cz + t2 * dz
        floor = t_floor < t2
        goal = ~floor & (z2 < s.goal_height_mm)
        oid[m_idx[floor]] = CARPET
        depth[m_idx[floor]] = t_floor[floor]
        gid = np.where(sx > 0, GOAL_YELLOW, GOAL_SKY_BLUE).astype(np.uint8)
        oid[m_idx[goal]] = gid[goal]
        depth[m_idx[goal]] = t2[goal]

    def _beacon(self, k, b, Rt, c, D3, img_ids, depth2) -> bool:
        """Draw beacon k where it is nearer than the depth buffer; True when both coloured bands
        are wholly in the image and unoccluded."""
        bx, by = b.centre_mm
        r = b.radius_mm
        top = b.bands[-1].z_max_mm
        corners = np.array([(bx + sx * r, by + sy * r, z) for sx in (-1, 1) for sy in (-1, 1)
                            for z in (b.bands[0].z_min_mm, top)])
        box = self._bbox(Rt, c, corners)
        if box is None:
            return False
        v0, v1, u0, u1 = box
        d = D3[v0:v1, u0:u1]
        dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
        ox, oy = float(c[0]) - bx, float(c[1]) - by
        a = dx * dx + dy * dy
        bq = ox * dx + oy * dy
        cq = ox * ox + oy * oy - r * r
        disc = bq * bq - a * cq
        hit = disc >= 0
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (-bq - np.sqrt(np.where(hit, disc, 0))) / a
        z = float(c[2]) + t * dz
        hit &= (t > 0) & (z >= b.bands[0].z_min_mm) & (z <= top)
        vis = hit & (t < depth2[v0:v1, u0:u1])
        base = BEACON0 + 3 * k
        band = np.full(t.shape, base, dtype=np.uint8)
        band[z >= b.bands[1].z_min_mm] = base + 1
        band[z >= b.bands[2].z_min_mm] = base + 2
        sub = img_ids[v0:v1, u0:u1]
        sub[vis] = band[vis]
        depth2[v0:v1, u0:u1][vis] = t[vis]
        coloured = hit & (band > base)
        n_all = int(coloured.sum())
        in_image = self._bands_in_image(Rt, c, b)
        return n_all > 0 and in_image and int((coloured & vis).sum()) == n_all

    def _bands_in_image(self, Rt, c, b) -> bool:
        """True when the coloured bands' projected box lies inside the image (not clipped)."""
        bx, by = b.centre_mm
        r = b.radius_mm
        pts = np.array([(bx + sx * r, by + sy * r, z) for sx in (-1, 1) for sy in (-1, 1)
                        for z in (b.bands[1].z_min_mm, b.bands[2].z_max_mm)])
        loc = (pts - c) @ Rt.T
        if np.any(loc[:, 0] <= 1.0):
            return False
        u = self.cx - self.fx * loc[:, 1] / loc[:, 0]
        v = self.cy - self.fy * loc[:, 2] / loc[:, 0]
        # the box of the bounding square is a little larger than the cylinder's silhouette
        return bool(u.min() >= -1 and u.max() <= self.W + 1 and v.min() >= -1 and v.max() <= self.H + 1)

    def _ball(self, ball_mm, Rt, c, D3, img_ids, depth2) -> bool:
        """Draw the ball where nearer than the depth buffer; True when wholly visible."""
        r = self.ball_radius_mm
        bx, by = ball_mm
        corners = np.array([(bx + sx * r, by + sy * r, r + sz * r) for sx in (-1, 1)
                            for sy in (-1, 1) for sz in (-1, 1)])
        box = self._bbox(Rt, c, corners)
        if box is None:
            return False
        v0, v1, u0, u1 = box
        d = D3[v0:v1, u0:u1]
        o = c - np.array([bx, by, r])
        a = (d * d).sum(axis=2)
        bq = d @ o.astype(np.float32)
        cq = float(o @ o) - r * r
        disc = bq * bq - a * cq
        hit = disc >= 0
        with np.errstate(invalid="ignore"):
            t = (-bq - np.sqrt(np.where(hit, disc, 0))) / a
        hit &= t > 0
        vis = hit & (t < depth2[v0:v1, u0:u1])
        img_ids[v0:v1, u0:u1][vis] = BALL
        depth2[v0:v1, u0:u1][vis] = t[vis]
        n_all = int(hit.sum())
        clipped = v0 == 0 or u0 == 0 or v1 == self.H or u1 == self.W
        return n_all > 0 and not clipped and int(vis.sum()) == n_all

    def _blur(self, yuv, blur_px):
        du, dv = float(blur_px[0]), float(blur_px[1])
        L = math.hypot(du, dv)
        if not math.isfinite(L) or L < 0.75:
            return yuv
        L = min(L, 40.0)  # a whip of the head: cap the kernel, the frame is a smear anyway
        du, dv = du / math.hypot(du, dv) * L, dv / math.hypot(du, dv) * L
        half = int(math.ceil(L / 2)) + 1
        n = 2 * half + 1
        ker = np.zeros((n, n), dtype=np.float32)
        samples = max(3, int(math.ceil(L * 3)))
        for i in range(samples):
            f = i / (samples - 1) - 0.5
            x, y = half + f * du, half + f * dv
            x0, y0 = int(math.floor(x)), int(math.floor(y))
            ax, ay = x - x0, y - y0
            ker[y0, x0] += (1 - ax) * (1 - ay)
            ker[y0, x0 + 1] += ax * (1 - ay)
            ker[y0 + 1, x0] += (1 - ax) * ay
            ker[y0 + 1, x0 + 1] += ax * ay
        ker /= ker.sum()
        return cv2.filter2D(yuv, -1, ker, borderType=cv2.BORDER_REPLICATE)

    def _truth(self, img_ids, robot, ball_mm, beacon_whole, ball_whole) -> dict[str, ObjectTruth]:
        counts = np.bincount(img_ids.ravel(), minlength=self.n_ids)
        rx, ry, rh = robot

        def rel(x, y):
            dx, dy = x - rx, y - ry
            b = math.atan2(dy, dx) - rh
            return math.hypot(dx, dy), math.atan2(math.sin(b), math.cos(b))

        def box(mask):
            vs, us = np.nonzero(mask)
            if vs.size == 0:
                return None
            return int(us.min()), int(vs.min()), int(us.max()), int(vs.max())

        out = {}
        d, brg = rel(*ball_mm)
        out["ball"] = ObjectTruth("ball", int(counts[BALL]), box(img_ids == BALL) if counts[BALL] else None,
                                  d, brg, ball_whole)
        for k, b in enumerate(self.beacons):
            ids = (BEACON0 + 3 * k + 1, BEACON0 + 3 * k + 2)
            n = int(counts[ids[0]] + counts[ids[1]])
            m = (img_ids == ids[0]) | (img_ids == ids[1]) if n else None
            d, brg = rel(*b.centre_mm)
            out[b.name] = ObjectTruth(b.name, n, box(m) if n else None, d, brg, beacon_whole[b.name])
        s = self._s
        for name, gid, sx in (("goal_yellow", GOAL_YELLOW, 1), ("goal_sky_blue", GOAL_SKY_BLUE, -1)):
            n = int(counts[gid])
            d, brg = rel(sx * (s.half_length_mm + s.goal_depth_mm / 2), 0.0)
            out[name] = ObjectTruth(name, n, box(img_ids == gid) if n else None, d, brg, False)
        return out

    def material_of(self, object_id: int) -> str:
        """Colour class name of an object id (``room`` for the background)."""
        return self._material[object_id]

    @property
    def materials(self) -> list[str]:
        return list(self._material)


def blur_from_poses(prev: CameraPoseField | None, cur: CameraPoseField, dt_s: float,
                    exposure_s: float = EXPOSURE_S, width_px: int = spec.CAMERA_WIDTH_PX,
                    height_px: int = spec.CAMERA_HEIGHT_PX) -> tuple[float, float]:
    """Image motion (du, dv) in pixels over the exposure, from two camera poses ``dt_s`` apart.

    Measured at the image centre: where the world direction now seen at the centre appeared
    in the earlier frame.  Returns (0, 0) without an earlier pose.
    """
    if prev is None or dt_s <= 0:
        return (0.0, 0.0)
    fx = (width_px / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
    fy = (height_px / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
    # a point 1 m along the current optical axis, seen from the earlier pose
    p = cur.position_mm + 1000.0 * cur.rotation[:, 0]
    loc = prev.rotation.T @ (p - prev.position_mm)
    if loc[0] <= 1.0:
        return (0.0, 0.0)
    u_prev = -fx * loc[1] / loc[0]
    v_prev = -fy * loc[2] / loc[0]
    k = exposure_s / dt_s
    # content at the centre now was at (u_prev, v_prev): it moved by minus that
    return (-u_prev * k, -v_prev * k)
