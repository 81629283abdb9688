"""The ERS-7 head camera: 208x160 YUV frames of the RoboCup field from the camera's pose.

The scene is drawn back to front into an object-id image, each part by the cheapest exact-enough
method for its shape (the camera is always inside the field's floor plan, which is what makes
the order right):

* beacons (two-band cylinders outside the side walls): an exact ray-cylinder test over the
  pixels of their projected bounding boxes, farthest first;
* the walls (the octagon of end, side and corner walls): eight vertical quads, clipped at the
  camera plane, projected and filled as polygons (they hide the beacons' lower parts);
* the carpet and its painted lines inside the walls: the floor is a plane, so image and floor
  are related by a homography -- one ``warpPerspective`` of a precomputed 2 mm floor-plan
  image (axis-aligned line segments and the centre circle), kept below the horizon;
* goal mouths: an exact ray cast over the pixels of each mouth's box -- rays through the mouth
  go on into the goal box (coloured side and back walls, carpet floor) or over it;
* the ball (a sphere): an exact ray-sphere test in its box, in front of everything; when the
  ball is near a wall or in a goal, against a per-pixel ray cast of floor, walls and goal box
  (so occlusion is right both ways there too).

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
from ers7.validation import check_fields, check_number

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
        check_fields(self, ("noise_y", "noise_uv", "exposure_s"), lo=0.0)
        # mild effects: neither takes away half the brightness
        check_fields(self, ("light_gain", "vignette"), lo=0.0, hi=0.5, hi_open=True)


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


#: Floor-plan image resolution (mm per cell) of the carpet and its lines.
FLOOR_CELL_MM = 2.0
#: Nearest camera-frame depth (mm) kept when clipping polygons at the camera plane.
NEAR_MM = 1.0
_NOT_FLOOR = 255  # floor-plan cells outside the walls
# walls reach this far below the carpet, so that no pixel between floor and wall stays unpainted
# (the carpet, drawn after the walls, covers the part below it)
_WALL_FOOT_MM = 50.0
# image motion (px) up to which the blur is one direct filter2D; longer smears are halved first
_DIRECT_BLUR_PX = 8.0


# corner pairs of a box's 12 edges (corner index bits: x 4, y 2, z 1)
_CUBOID_EDGES = tuple(np.array(e) for e in zip(*[(a, a | bit) for a in range(8) for bit in (1, 2, 4)
                                                 if not a & bit]))


def _clip_near(pts):
    """Clip a convex polygon (camera-frame points, depth first) at depth ``NEAR_MM``."""
    out = []
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        ina, inb = a[0] >= NEAR_MM, b[0] >= NEAR_MM
        if ina:
            out.append(a)
        if ina != inb:
            f = (NEAR_MM - a[0]) / (b[0] - a[0])
            out.append((NEAR_MM, a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])))
    return out


class CameraRenderer:
    """Renders :class:`RenderedFrame` s of a field (see the module docstring).

    Deterministic: noise comes from the generator passed to :meth:`render`.  Raises
    ``ConfigError`` for bad parameters.
    """

    def __init__(self, geometry: FieldGeometry | None = None, params: CameraParams = CameraParams(),
                 width_px: int = spec.CAMERA_WIDTH_PX, height_px: int = spec.CAMERA_HEIGHT_PX,
                 noise_seed: int = 12345, ball_radius_mm: float = 42.0) -> None:
        self.ball_radius_mm = check_number("CameraRenderer", "ball_radius_mm", ball_radius_mm, lo=0.0,
                                           lo_open=True)
        self.geometry = geometry if geometry is not None else FieldGeometry.build(FieldSpec())
        self.params = params
        self.W, self.H = width_px, height_px
        self.fx = (width_px / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
        self.fy = (height_px / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
        self.cx, self.cy = width_px / 2, height_px / 2
        u = np.arange(width_px) + 0.5
        v = np.arange(height_px) + 0.5
        # camera-frame ray of pixel (v, u) is (1, a[u], b[v]): rays of any box by broadcasting
        self._a = ((self.cx - u) / self.fx).astype(np.float32)
        self._b = ((self.cy - v) / self.fy).astype(np.float32)
        self._len2 = 1.0 + self._a[None, :] ** 2 + self._b[:, None] ** 2  # squared ray lengths
        # image point (x, y) in OpenCV's convention (pixel centres at integers) -> camera ray
        self._K_inv = np.array([[0.0, 0.0, 1.0],
                                [-1.0 / self.fx, 0.0, (self.cx - 0.5) / self.fx],
                                [0.0, -1.0 / self.fy, (self.cy - 0.5) / self.fy]])
        s = self.geometry.spec
        self._s = s
        hl, hw, cl = s.half_length_mm, s.half_width_mm, s.corner_leg_mm
        k = 1.0 / math.sqrt(2.0)
        # floor-plan octagon as half-planes n.p <= d (edges 0, 1 are the end walls)
        self._edge_n = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [k, k], [k, -k], [-k, k], [-k, -k]],
                                dtype=np.float32)
        self._edge_d = np.array([hl, hl, hw, hw] + [(hl + hw - cl) * k] * 4, dtype=np.float32)
        # its corners counter-clockwise, and the walls as vertical quads on its edges
        octagon = [(hl, -(hw - cl)), (hl, hw - cl), (hl - cl, hw), (-(hl - cl), hw), (-hl, hw - cl),
                   (-hl, -(hw - cl)), (-(hl - cl), -hw), (hl - cl, -hw)]
        walls = []
        for i in range(8):
            (ax, ay), (bx, by) = octagon[i], octagon[(i + 1) % 8]
            walls += [(ax, ay, -_WALL_FOOT_MM), (bx, by, -_WALL_FOOT_MM), (bx, by, s.wall_height_mm),
                      (ax, ay, s.wall_height_mm)]
        self._wall_pts = np.array(walls, dtype=np.float64)
        self.beacons = self.geometry.beacons
        self.n_ids = BEACON0 + 3 * len(self.beacons)
        self._material = ["room", "carpet", "white", "white", "yellow", "sky_blue", "orange"]
        for b in self.beacons:
            self._material += [band.colour for band in b.bands]
        rgb = dict(COLOURS, room=ROOM_RGB)
        self._yuv0 = np.array([rgb_to_yuv(rgb[m]) for m in self._material], dtype=np.float32)
        # boxes to project every frame, 8 corners each: per beacon its whole height and its
        # coloured bands, then the two goal mouths
        boxes = []
        for b in self.beacons:
            (bx, by), r = b.centre_mm, b.radius_mm
            for z0, z1 in ((b.bands[0].z_min_mm, b.bands[-1].z_max_mm), (b.bands[1].z_min_mm, b.bands[2].z_max_mm)):
                boxes.append([(bx + sx * r, by + sy * r, z) for sx in (-1, 1) for sy in (-1, 1) for z in (z0, z1)])
        gw = s.goal_width_mm / 2
        for sx in (1, -1):
            boxes.append([(sx * hl, y, z) for y in (-gw, gw) for z in (0.0, s.wall_height_mm)] * 2)
        self._box_pts = np.array(boxes, dtype=np.float64).reshape(-1, 3)
        self._n_boxes = len(boxes)
        bp = self._box_pts.reshape(-1, 8, 3)
        self._box_centre = (bp.max(axis=1) + bp.min(axis=1)) / 2
        self._box_radius = np.linalg.norm(bp.max(axis=1) - bp.min(axis=1), axis=1) / 2 + 1.0
        # view frustum's side planes (a pixel beyond the image edge): sin, cos of the half angles
        th = math.atan((self.cx + 2) / self.fx)
        tv = math.atan((self.cy + 2) / self.fy)
        self._frustum = (math.sin(th), math.cos(th), math.sin(tv), math.cos(tv))
        self._floor_plan = self._build_floor_plan()
        # a fixed vignette, subtracted from Y (the camera's lens and sensor, not the scene)
        uu, vv = np.meshgrid(u, v)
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

    # --- the floor plan ----------------------------------------------------------------------
    def _build_floor_plan(self) -> np.ndarray:
        """Object ids of the carpet inside the walls on a ``FLOOR_CELL_MM`` grid (cell (i, j)
        centred at x = -half_length + (j + 0.5) cell, y = -half_width + (i + 0.5) cell)."""
        s, cell = self._s, FLOOR_CELL_MM
        hl, hw = s.half_length_mm, s.half_width_mm
        nx, ny = int(math.ceil(2 * hl / cell)), int(math.ceil(2 * hw / cell))
        xs = -hl + (np.arange(nx) + 0.5) * cell
        ys = -hw + (np.arange(ny) + 0.5) * cell
        plan = np.full((ny, nx), CARPET, dtype=np.uint8)

        def span(c, lo, hi):  # index range of cell centres c with lo <= c <= hi
            return int(np.searchsorted(c, lo, "left")), int(np.searchsorted(c, hi, "right"))

        for ln in self.geometry.lines:
            (ax, ay), (bx, by), h = ln.a_mm, ln.b_mm, ln.width_mm / 2
            if ax != bx and ay != by:
                raise ConfigError(f"camera renders axis-aligned lines only, got {ln!r}")
            j0, j1 = span(xs, min(ax, bx) - h, max(ax, bx) + h)
            i0, i1 = span(ys, min(ay, by) - h, max(ay, by) + h)
            plan[i0:i1, j0:j1] = LINE
        for c in self.geometry.circles:
            (ccx, ccy), r, h = c.centre_mm, c.radius_mm, c.width_mm / 2
            j0, j1 = span(xs, ccx - r - h, ccx + r + h)
            i0, i1 = span(ys, ccy - r - h, ccy + r + h)
            d2 = (xs[None, j0:j1] - ccx) ** 2 + (ys[i0:i1, None] - ccy) ** 2
            sub = plan[i0:i1, j0:j1]
            sub[(d2 >= (r - h) ** 2) & (d2 <= (r + h) ** 2)] = LINE
        corner = np.abs(xs)[None, :] + np.abs(ys)[:, None] > hl + hw - s.corner_leg_mm
        plan[corner] = _NOT_FLOOR
        return plan

    # --- pieces -------------------------------------------------------------------------------
    def _rays(self, R, v0, v1, u0, u1):
        """Field-frame ray directions (float32, three (v1-v0, u1-u0) arrays) of an image box."""
        a, b = self._a[None, u0:u1], self._b[v0:v1, None]
        R = R.astype(np.float32)
        return tuple(R[i, 0] + R[i, 1] * a + R[i, 2] * b for i in range(3))

    def _boxes(self, R, c):
        """Image boxes (v0, v1, u0, u1), clipped to the image, or None when off it, of the
        beacons (whole, bands) and the goal mouths; and per box whether it lies wholly inside
        the image.  A box crossing the camera plane is bounded by its part in front of it."""
        n = self._n_boxes
        out, inside = [None] * n, [False] * n
        # cull by bounding spheres first: most boxes are behind the camera or beside the view
        cen = (self._box_centre - c) @ R
        x, ay, az, rho = cen[:, 0], np.abs(cen[:, 1]), np.abs(cen[:, 2]), self._box_radius
        sh, ch, sv, cv = self._frustum
        live = (x > NEAR_MM - rho) & (ay * ch - x * sh < rho) & (az * cv - x * sv < rho)
        if not live.any():
            return out, inside
        pts_all = self._box_pts.reshape(n, 8, 3)
        for k in np.flatnonzero(live):
            p = (pts_all[k] - c) @ R
            d = p[:, 0]
            front = d >= NEAR_MM
            if front.all():
                q = p
            elif not front.any():
                continue
            else:
                i, j = _CUBOID_EDGES
                cross = front[i] != front[j]
                i, j = i[cross], j[cross]
                f = (NEAR_MM - d[i]) / (d[j] - d[i])
                q = np.concatenate([p[front], p[i] + f[:, None] * (p[j] - p[i])])
            u = self.cx - self.fx * q[:, 1] / q[:, 0]
            v = self.cy - self.fy * q[:, 2] / q[:, 0]
            umin, umax, vmin, vmax = float(u.min()), float(u.max()), float(v.min()), float(v.max())
            u0, u1 = max(0, math.floor(max(umin, -1.0))), min(self.W, math.ceil(min(umax, self.W + 1.0)) + 1)
            v0, v1 = max(0, math.floor(max(vmin, -1.0))), min(self.H, math.ceil(min(vmax, self.H + 1.0)) + 1)
            if u0 < u1 and v0 < v1:
                out[k] = (v0, v1, u0, u1)
            # the box of the bounding square is a little larger than the cylinder's silhouette
            inside[k] = bool(front.all() and umin >= -1 and umax <= self.W + 1
                             and vmin >= -1 and vmax <= self.H + 1)
        return out, inside

    def _walls(self, R, c, ids) -> None:
        """Fill the eight wall quads, clipped at the camera plane."""
        loc = (self._wall_pts - c) @ R
        d = loc[:, 0]
        x = np.maximum(d, NEAR_MM)
        # image coordinates with OpenCV's pixel centres at integers, 4 fractional bits
        px = np.empty((32, 2))
        px[:, 0] = (self.cx - 0.5) - self.fx * loc[:, 1] / x
        px[:, 1] = (self.cy - 0.5) - self.fy * loc[:, 2] / x
        px16 = np.round(px * 16.0).astype(np.int32)
        dq = d.reshape(8, 4)
        dmin, dmax = dq.min(axis=1), dq.max(axis=1)
        for i in np.flatnonzero(dmax >= NEAR_MM):
            if dmin[i] >= NEAR_MM:
                poly = px16[4 * i:4 * i + 4]
            else:
                q = np.array(_clip_near(loc[4 * i:4 * i + 4].tolist()))
                poly = np.empty((len(q), 2))
                poly[:, 0] = (self.cx - 0.5) - self.fx * q[:, 1] / q[:, 0]
                poly[:, 1] = (self.cy - 0.5) - self.fy * q[:, 2] / q[:, 0]
                poly = np.round(poly * 16.0).astype(np.int32)
            cv2.fillConvexPoly(ids, poly, WALL, cv2.LINE_8, 4)

    def _floor(self, R, c, ids) -> None:
        """Overwrite pixels whose ray meets the carpet inside the walls with carpet or line."""
        s, cell = self._s, FLOOR_CELL_MM
        B = R @ self._K_inv  # OpenCV image point -> field-frame ray
        cx, cy, cz = (float(v) for v in c)
        # (X, Y, 1) ~ (cx Dz - cz Dx, cy Dz - cz Dy, Dz): where the ray meets z = 0
        Hf = np.array([cx * B[2] - cz * B[0], cy * B[2] - cz * B[1], B[2]])
        T = np.array([[1.0 / cell, 0.0, s.half_length_mm / cell - 0.5],
                      [0.0, 1.0 / cell, s.half_width_mm / cell - 0.5],
                      [0.0, 0.0, 1.0]])
        floor = cv2.warpPerspective(self._floor_plan, T @ Hf, (self.W, self.H),
                                    flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=_NOT_FLOOR)
        # the homography also maps rays that point up to the floor behind the camera: blank the
        # image above the horizon (dz >= 0, a half-plane in the image)
        b = B[2]
        corners = [(-1.0, -1.0), (self.W + 1.0, -1.0), (self.W + 1.0, self.H + 1.0), (-1.0, self.H + 1.0)]
        sky = []
        for i in range(4):
            (xa, ya), (xb, yb) = corners[i], corners[(i + 1) % 4]
            za, zb = b[0] * xa + b[1] * ya + b[2], b[0] * xb + b[1] * yb + b[2]
            if za >= -1e-6:
                sky.append((xa, ya))
            if (za >= -1e-6) != (zb >= -1e-6):
                f = (-1e-6 - za) / (zb - za)
                sky.append((xa + f * (xb - xa), ya + f * (yb - ya)))
        if len(sky) >= 3:
            cv2.fillConvexPoly(floor, np.round(np.array(sky) * 16.0).astype(np.int32), _NOT_FLOOR, cv2.LINE_8, 4)
        cv2.copyTo(floor, cv2.compare(floor, _NOT_FLOOR, cv2.CMP_NE), ids)

    def _scene(self, dx, dy, dz, c):
        """Per-ray (ids, depth, through_a_mouth) of carpet, walls and goal boxes for flat
        float32 ray arrays -- the exact ray cast (beacons and ball not included)."""
        s = self._s
        cx, cy, cz = (float(v) for v in c)
        n = dx.size
        oid = np.zeros(n, dtype=np.uint8)
        depth = np.full(n, np.inf, dtype=np.float32)
        t = np.full(n, np.inf, dtype=np.float32)
        edge = np.zeros(n, dtype=np.int8)
        with np.errstate(divide="ignore", invalid="ignore"):
            for e in range(8):
                nx, ny = (float(v) for v in self._edge_n[e])
                nd = nx * dx + ny * dy
                te = np.where(nd > 1e-9, (float(self._edge_d[e]) - (nx * cx + ny * cy)) / nd, np.inf)
                better = te < t
                t = np.where(better, te, t)
                edge[better] = e
            tg = np.where(dz < -1e-6, np.float32(-cz) / dz, np.inf)
        floor = tg <= t  # meets the carpet before it leaves the floor plan
        oid[floor] = CARPET
        depth[floor] = tg[floor]
        z = cz + t * dz
        hy = cy + t * dy
        low = ~floor & (z < s.wall_height_mm)
        mouth = low & (edge <= 1) & (np.abs(hy) < s.goal_width_mm / 2)
        wall = low & ~mouth
        oid[wall] = WALL
        depth[wall] = t[wall]
        m = np.flatnonzero(mouth)
        if m.size:
            self._goal(m, edge[m], dx, dy, dz, c, oid, depth)
        return oid, depth, mouth

    def _goal(self, m, edge, dx, dy, dz, c, oid, depth) -> None:
        """Rays ``m`` through a goal mouth: the goal's carpet floor, its coloured walls, or over them."""
        s = self._s
        cx, cy, cz = (float(v) for v in c)
        sx = np.where(edge == 0, 1.0, -1.0).astype(np.float32)
        dx, dy, dz = dx[m], dy[m], dz[m]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_back = np.where(np.abs(dx) > 1e-9, (sx * (s.half_length_mm + s.goal_depth_mm) - cx) / dx, np.inf)
            t_side = np.where(np.abs(dy) > 1e-9, (np.sign(dy) * s.goal_width_mm / 2 - cy) / dy, np.inf)
            t_floor = np.where(dz < -1e-9, -cz / dz, np.inf)
        t2 = np.minimum(t_back, t_side)
        z2 = cz + t2 * dz
        floor = t_floor < t2
        goal = ~floor & (z2 < s.goal_height_mm)
        out = np.zeros(m.size, dtype=np.uint8)
        d = np.full(m.size, np.inf, dtype=np.float32)
        out[floor] = CARPET
        d[floor] = t_floor[floor]
        gid = np.where(sx > 0, GOAL_YELLOW, GOAL_SKY_BLUE).astype(np.uint8)
        out[goal] = gid[goal]
        d[goal] = t2[goal]
        oid[m] = out
        depth[m] = d

    def _mouth(self, R, c, sx, box, ids) -> None:
        """Pixels of a goal mouth's box whose rays go through the mouth: what they meet in the
        goal box (exact ray cast).  ``sx`` is +1 for the yellow goal's end, -1 for the other."""
        s = self._s
        v0, v1, u0, u1 = box
        dx, dy, dz = (r.ravel() for r in self._rays(R, v0, v1, u0, u1))
        cx, cy, cz = (float(v) for v in c)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(sx * dx > 1e-9, (sx * s.half_length_mm - cx) / dx, np.inf)
        y, z = cy + t * dy, cz + t * dz
        # the end wall's line is part of the floor plan's edge, so a ray crossing it there leaves
        # the field through the mouth (z >= 0: it has not met the carpet before)
        m = np.flatnonzero((np.abs(y) < s.goal_width_mm / 2) & (z >= 0.0) & (z < s.wall_height_mm))
        if m.size == 0:
            return
        oid = np.zeros(dx.size, dtype=np.uint8)
        depth = np.full(dx.size, np.inf, dtype=np.float32)
        self._goal(m, np.full(m.size, 0 if sx > 0 else 1, dtype=np.int8), dx, dy, dz, c, oid, depth)
        sub = ids[v0:v1, u0:u1]  # a view; reshaping it would copy
        vv, uu = np.divmod(m, u1 - u0)
        sub[vv, uu] = oid[m]

    def _beacon(self, k, b, R, c, box, ids):
        """Draw beacon k over what is there; returns (box, mask of its coloured-band pixels)."""
        bx, by = b.centre_mm
        r = b.radius_mm
        top = b.bands[-1].z_max_mm
        v0, v1, u0, u1 = box
        dx, dy, dz = self._rays(R, v0, v1, u0, u1)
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
        base = BEACON0 + 3 * k
        band = np.full(t.shape, base, dtype=np.uint8)
        band[z >= b.bands[1].z_min_mm] = base + 1
        band[z >= b.bands[2].z_min_mm] = base + 2
        sub = ids[v0:v1, u0:u1]
        sub[hit] = band[hit]
        return hit & (band > base)

    def _ball(self, ball_mm, R, c, ids) -> bool:
        """Draw the ball where it is the nearest thing; True when wholly visible."""
        r = self.ball_radius_mm
        bx, by = ball_mm
        box = self._sphere_box(R, c, (bx, by, r), r)
        if box is None:
            return False
        v0, v1, u0, u1 = box
        # in camera axes (rotation-free): rays (1, a[u], b[v]), o = camera minus sphere centre
        ox, oy, oz = (np.asarray(c, dtype=float) - (bx, by, r)) @ R
        a = self._len2[v0:v1, u0:u1]
        bq = (np.float32(ox) + np.float32(oz) * self._b[v0:v1, None]) + np.float32(oy) * self._a[None, u0:u1]
        cq = np.float32(ox * ox + oy * oy + oz * oz - r * r)
        disc = bq * bq - a * cq
        hit = disc >= 0
        with np.errstate(invalid="ignore"):
            t = (-bq - np.sqrt(np.where(hit, disc, 0))) / a
        hit &= t > 0
        if self.geometry.inside(bx, by, r + 1.0):
            vis = hit  # wholly inside the walls: nothing of the scene can be in front of it
        else:
            # at a wall or in a goal: the walls or the goal box may hide part of it
            dx, dy, dz = self._rays(R, v0, v1, u0, u1)
            _, depth, _ = self._scene(dx.ravel(), dy.ravel(), dz.ravel(), c)
            vis = hit & (t < depth.reshape(t.shape))
        ids[v0:v1, u0:u1][vis] = BALL
        n_all = int(hit.sum())
        clipped = v0 == 0 or u0 == 0 or v1 == self.H or u1 == self.W
        return n_all > 0 and not clipped and int(vis.sum()) == n_all

    def _sphere_box(self, R, c, centre, r):
        """Image box (v0, v1, u0, u1) of a sphere's silhouette, clipped; None when off-image.

        The silhouette's extreme columns are the image lines whose planes through the camera
        touch the sphere: plane w = k x at distance r from the centre (x, w) in camera axes.
        """
        x, y, z = (np.asarray(centre, dtype=float) - c) @ R
        if x <= -r:
            return None
        if x <= r + NEAR_MM:
            return 0, self.H, 0, self.W  # reaches the camera plane: test the whole image
        den = x * x - r * r
        ext = []
        for w, f, c0, n in ((y, self.fx, self.cx, self.W), (z, self.fy, self.cy, self.H)):
            q = r * math.sqrt(x * x + w * w - r * r)
            lo, hi = c0 - f * (x * w + q) / den, c0 - f * (x * w - q) / den
            a0, a1 = max(0, int(math.floor(lo))), min(n, int(math.ceil(hi)) + 1)
            if a0 >= a1:
                return None
            ext.append((a0, a1))
        (u0, u1), (v0, v1) = ext
        return v0, v1, u0, u1

    # --- one frame ----------------------------------------------------------------------------
    def object_ids(self, pose: CameraPoseField, ball_mm) -> tuple[np.ndarray, dict[str, bool], bool]:
        """The (H, W) uint8 object-id image of a camera pose, whether each beacon's coloured
        bands are wholly visible, and whether the ball is.  Raises ``ValueError`` for a
        non-finite pose."""
        c = np.asarray(pose.position_mm, dtype=np.float64)
        R = np.asarray(pose.rotation, dtype=np.float64)
        if c.shape != (3,) or R.shape != (3, 3) or not (np.all(np.isfinite(c)) and np.all(np.isfinite(R))):
            raise ValueError(f"camera pose must be a finite (3,) position and 3x3 rotation, got "
                             f"{pose!r}")
        ids = np.zeros((self.H, self.W), dtype=np.uint8)  # BACKGROUND
        boxes, inside = self._boxes(R, c)
        nb = len(self.beacons)
        # beacons, farthest first (the walls drawn next hide their lower parts)
        drawn = []
        order = sorted(range(nb), key=lambda k: -math.hypot(self.beacons[k].centre_mm[0] - c[0],
                                                             self.beacons[k].centre_mm[1] - c[1]))
        for k in order:
            box = boxes[2 * k]
            if box is not None:
                drawn.append((k, box, self._beacon(k, self.beacons[k], R, c, box, ids)))
        self._walls(R, c, ids)
        self._floor(R, c, ids)
        for g, sx in enumerate((1, -1)):
            box = boxes[2 * nb + g]
            if box is not None:
                self._mouth(R, c, sx, box, ids)
        beacon_whole = {b.name: False for b in self.beacons}
        for k, (v0, v1, u0, u1), coloured in drawn:
            n_all = int(np.count_nonzero(coloured))
            if n_all and inside[2 * k + 1]:
                base = BEACON0 + 3 * k
                shown = ids[v0:v1, u0:u1][coloured]
                beacon_whole[self.beacons[k].name] = bool(np.all((shown == base + 1) | (shown == base + 2)))
        ball_whole = self._ball(ball_mm, R, c, ids)
        return ids, beacon_whole, ball_whole

    def render(self, pose: CameraPoseField, robot, ball_mm, rng: np.random.Generator,
               blur_px=(0.0, 0.0), truth: bool = False) -> RenderedFrame:
        """Render one frame.

        ``robot`` = (x_mm, y_mm, heading_rad) (only for ground-truth distance and bearing);
        ``ball_mm`` = ball centre (x, y) on the carpet; ``blur_px`` = image motion (du, dv) in
        pixels over the exposure.  Raises ``ValueError`` for a non-finite pose.
        """
        img_ids, beacon_whole, ball_whole = self.object_ids(pose, ball_mm)
        H, W, s = self.H, self.W, self._s
        N = H * W
        cx, cy = float(pose.position_mm[0]), float(pose.position_mm[1])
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
        return RenderedFrame(yuv, img_ids,
                             self._truth(img_ids, robot, ball_mm, beacon_whole, ball_whole))

    def _blur(self, yuv, blur_px):
        """Smear along the image motion (du, dv): a linear kernel of its length.  Longer than
        ``_DIRECT_BLUR_PX``, the smear is split first -- a box of length L is a box of L/2 at
        two places L/2 apart -- since OpenCV convolves large kernels through a DFT (~10x the
        cost)."""
        du, dv = float(blur_px[0]), float(blur_px[1])
        L = math.hypot(du, dv)
        if not math.isfinite(L) or L < 0.75:
            return yuv
        L2 = min(L, 40.0)  # a whip of the head: cap the kernel, the frame is a smear anyway
        du, dv = du / L * L2, dv / L * L2
        L = L2
        while L > _DIRECT_BLUR_PX:
            hu, hv = du / 4, dv / 4
            a = cv2.warpAffine(yuv, np.float32([[1, 0, hu], [0, 1, hv]]), (self.W, self.H),
                               flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            b = cv2.warpAffine(yuv, np.float32([[1, 0, -hu], [0, 1, -hv]]), (self.W, self.H),
                               flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            yuv = cv2.addWeighted(a, 0.5, b, 0.5, 0.0)
            du, dv, L = du / 2, dv / 2, L / 2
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
