"""The head camera's scene drawing: an object-id image of the RoboCup field from a camera pose.

The scene is drawn back to front into an object-id image, each part by the cheapest exact-enough
method for its shape (the camera is always inside the field's floor plan, which is what makes
the order right):

* beacons (two-band cylinders outside the side walls): an exact ray-cylinder test over the
  pixels of their projected bounding boxes, farthest first;
* the walls (the octagon of end, side and corner walls): eight vertical quads, those in view
  clipped at the camera plane, projected and filled as polygons (they hide the beacons' lower
  parts);
* the carpet and its painted lines inside the walls: the floor is a plane, so image and floor
  are related by a homography -- one ``warpPerspective`` of a precomputed 2 mm floor-plan
  image (axis-aligned line segments and the centre circle), kept below the horizon;
* goal mouths: an exact ray cast over the pixels of each mouth's box -- rays through the mouth
  go on into the goal box (coloured side and back walls, carpet floor) or over it;
* the ball (a sphere): an exact ray-sphere test in its box, in front of everything; when the
  ball is near a wall or in a goal, against a per-pixel ray cast of floor, walls and goal box
  (so occlusion is right both ways there too).

Departures from the real scene (modelling choices): the robot's own body, other robots and the
top faces of walls (never seen from below 300 mm) are not drawn.

>>> import numpy as np
>>> from fieldsim.camera_pose import CameraPoseField
>>> from fieldsim.field import FieldGeometry
>>> r = Rasteriser(FieldGeometry.build())
>>> ids, beacons_whole, ball_whole = r.object_ids(
...     CameraPoseField(np.array([-1000.0, 0.0, 200.0]), np.eye(3)), (0.0, 0.0))
>>> ids.shape, r.materials[ids[159, 104]]
((160, 208), 'carpet')
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ers7 import compiled
from ers7 import spec
from ers7.errors import ConfigError
from ers7.validation import check_number

from . import raster_kernel
from .camera_pose import CameraPoseField
from .camera_response import HIGHLIGHT_DEG
from .field import FieldGeometry

# object ids of the id image; beacons follow at BEACON0 + 3 * k + band (0 white base, 1, 2)
BACKGROUND, CARPET, LINE, WALL, GOAL_YELLOW, GOAL_SKY_BLUE, BALL, BEACON0 = range(8)

#: The ball's shading bands by the cosine of its surface normal with the overhead light: the top
#: (>= 0.5), the upper side (>= 0), the lower side (>= -0.5) and the underside (assumption: four
#: bands, enough for the classified blob to lose its dark part; fieldsim.camera_response shades
#: them), and their middle cosines
BALL_BAND_EDGES = (0.5, 0.0, -0.5)
BALL_BAND_MID_NL = (0.75, 0.25, -0.25, -0.75)

#: Floor-plan image resolution (mm per cell) of the carpet and its lines.
FLOOR_CELL_MM = 2.0
#: Nearest camera-frame depth (mm) kept when clipping polygons at the camera plane.
NEAR_MM = 1.0
_NOT_FLOOR = 255  # floor-plan cells outside the walls
# walls reach this far below the carpet, so that no pixel between floor and wall stays unpainted
# (the carpet, drawn after the walls, covers the part below it)
_WALL_FOOT_MM = 50.0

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


def _to_camera(points, c, R):
    """``(points - c) @ R`` for (n, 3) ``points``, summed in a fixed order, (x R[0] + y R[1]) +
    z R[2]: numpy's ``@`` goes to the BLAS kernel the CPU selects, whose last bits differ
    between CPUs (docs/vision.md, "Across machines"); this order is :mod:`fieldsim.raster_kernel`'s."""
    d = points - c
    return (d[:, 0:1] * R[0] + d[:, 1:2] * R[1]) + d[:, 2:3] * R[2]


def _matmul3(A, B):
    """The 3 x 3 product of two nested lists, summed in :func:`_to_camera`'s fixed order (not by
    the CPU's BLAS kernel)."""
    return [[(a0 * B[0][j] + a1 * B[1][j]) + a2 * B[2][j] for j in range(3)] for a0, a1, a2 in A]


def _point_to_camera(p, c, R):
    """:func:`_to_camera` of one point (3 floats), in plain floats."""
    (r0, r1, r2), (r3, r4, r5), (r6, r7, r8) = R.tolist()
    d0, d1, d2 = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    return (d0 * r0 + d1 * r3) + d2 * r6, (d0 * r1 + d1 * r4) + d2 * r7, (d0 * r2 + d1 * r5) + d2 * r8


#: floor plans by (field spec, lines, circles): see :class:`Rasteriser`
_FLOOR_PLANS: dict = {}


def probe_polygons(rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """``count`` convex polygons (int32 (n, 2) image points with 4 fractional bits, 3-5 vertices,
    either winding) about a 208 x 160 image: a few inside it, most reaching out of it, some by
    10^5 pixels and more (as a wall clipped at the near plane does), and first six degenerate or
    extreme ones (a point, horizontal and vertical segments, a repeated vertex, the image's own
    border, a quad with two vertices millions of pixels away)."""
    out = [np.array(p, dtype=np.int32) for p in (
        [(800, 800)] * 3, [(100, 500), (2000, 500), (3000, 500)], [(640, -1000), (640, 900), (640, 4000)],
        [(0, 0), (0, 0), (1600, 1600), (0, 1600)], [(-16, -16), (3344, -16), (3344, 2576), (-16, 2576)],
        [(-5_000_000, -3_000_000), (1600, 1500), (1700, 1296), (6_000_000, -2_000_000)])]
    while len(out) < count:
        n = int(rng.integers(3, 6))
        centre = rng.uniform((-300.0, -300.0), (500.0, 460.0))
        radius = 10.0 ** rng.uniform(0.0, 5.5)
        ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        if rng.random() < 0.5:
            ang = ang[::-1]
        reach = radius * rng.uniform(0.2, 1.0, (n, 1))
        pts = centre + reach * np.column_stack([np.cos(ang), np.sin(ang)])
        out.append(np.rint(pts * 16.0).astype(np.int32))
    return out[:count]


_OWN_FILL: bool | None = None


def own_fill_agrees() -> bool:
    """Whether :func:`fieldsim.raster_kernel.fill_convex_poly` fills as the installed OpenCV's
    ``fillConvexPoly`` does, on 160 :func:`probe_polygons` (~10 ms, once a process).  The kernel
    copies OpenCV's integer arithmetic (its drawing code as of OpenCV 4.x-5.x); should a build
    fill otherwise, the rasteriser keeps OpenCV's fill, so that a frame never depends on which
    path drew it."""
    global _OWN_FILL
    if _OWN_FILL is None:
        agrees = True
        for poly in probe_polygons(np.random.default_rng(7), 160):
            want = np.zeros((spec.CAMERA_HEIGHT_PX, spec.CAMERA_WIDTH_PX), np.uint8)
            got = want.copy()
            cv2.fillConvexPoly(want, poly, WALL, cv2.LINE_8, 4)
            raster_kernel.fill_convex_poly(got, poly, len(poly), WALL, 4)
            if not np.array_equal(got, want):
                agrees = False
                break
        _OWN_FILL = agrees
    return _OWN_FILL


class Rasteriser:
    """Draws object-id images of a field's scene (see the module docstring).

    ``materials[i]`` is the colour class of object id ``i`` (``room`` for the background).
    The beacons', goal mouths' and ball's ray casts, the image boxes, the wall polygons and their
    fills have two twins, bit for bit the same (``tests/twins.py``): the kernels'
    (:mod:`fieldsim.raster_kernel`), compiled, and the numpy expressions and OpenCV's fill here,
    which run where the kernels would run as Python (``ERS7_COMPILED=0``: ~7 times slower).
    ``intrinsics`` = (fx, fy, cx, cy) px of the robot's true camera (None: Sony's field of view
    and the image centre).  Raises ``ConfigError`` for a bad ball radius or intrinsics, or a
    painted line that is not axis-aligned.
    """

    def __init__(self, geometry: FieldGeometry, width_px: int = spec.CAMERA_WIDTH_PX,
                 height_px: int = spec.CAMERA_HEIGHT_PX, ball_radius_mm: float = 42.0,
                 intrinsics: tuple[float, float, float, float] | None = None) -> None:
        self.ball_radius_mm = check_number("Rasteriser", "ball_radius_mm", ball_radius_mm, lo=0.0,
                                           lo_open=True)
        #: the walls are filled by the kernel's copy of OpenCV's convex fill rather than by OpenCV
        #: (:func:`own_fill_agrees`); False when not compiled, or when this OpenCV fills otherwise
        self.own_fill = False
        #: the kernels' twin (``ers7.compiled.ENABLED``; the twin harness sets it per rasteriser)
        self.compiled = compiled.ENABLED
        if self.compiled:
            raster_kernel.warm()  # compiled or loaded once a process, its time recorded
            self.own_fill = own_fill_agrees()
        self.geometry = geometry
        self.W, self.H = width_px, height_px
        self.fx = (width_px / 2) / math.tan(spec.CAMERA_FOV_H_RAD / 2)
        self.fy = (height_px / 2) / math.tan(spec.CAMERA_FOV_V_RAD / 2)
        self.cx, self.cy = width_px / 2, height_px / 2
        if intrinsics is not None:  # the robot's true camera (fieldsim.tolerances), not the nominal one
            self.fx, self.fy, self.cx, self.cy = (check_number("Rasteriser", n, v, lo=0.0, lo_open=True)
                                                  for n, v in zip(("fx", "fy", "cx", "cy"), intrinsics))
        u = np.arange(width_px) + 0.5
        v = np.arange(height_px) + 0.5
        # camera-frame ray of pixel (v, u) is (1, a[u], b[v]): rays of any box by broadcasting
        self._a = ((self.cx - u) / self.fx).astype(np.float32)
        self._b = ((self.cy - v) / self.fy).astype(np.float32)
        self._len2 = 1.0 + self._a[None, :] ** 2 + self._b[:, None] ** 2  # squared ray lengths
        # image point (x, y) in OpenCV's convention (pixel centres at integers) -> camera ray
        self._K_inv = [[0.0, 0.0, 1.0],
                       [-1.0 / self.fx, 0.0, (self.cx - 0.5) / self.fx],
                       [0.0, -1.0 / self.fy, (self.cy - 0.5) / self.fy]]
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
        materials = ["room", "carpet", "white", "white", "yellow", "sky_blue", "orange"]
        for b in self.beacons:
            materials += [band.colour for band in b.bands]
        # the ball's shading bands (fieldsim.camera_response: lit from overhead): the top keeps
        # BALL, the upper side, lower side, underside and highlight follow the beacons
        base = len(materials)
        #: the ball's ids: top (``BALL``), upper side, lower side, underside, highlight
        self.ball_ids = (BALL, base, base + 1, base + 2, base + 3)
        materials += ["orange"] * 4
        self.materials = tuple(materials)
        # object id -> the object it belongs to (every ball band -> BALL), for ground truth
        self._unshade = np.arange(256, dtype=np.uint8)
        self._unshade[list(self.ball_ids)] = BALL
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
        self._n_boxes = len(boxes)
        bp = np.array(boxes, dtype=np.float64)
        self._box_corners = list(bp)  # (8, 3) each
        self._box_centre = (bp.max(axis=1) + bp.min(axis=1)) / 2
        self._box_radius = (np.linalg.norm(bp.max(axis=1) - bp.min(axis=1), axis=1) / 2 + 1.0).tolist()
        # the same for the compiled boxes, and their output buffers
        self._box_corners_arr = bp
        self._box_radius_arr = np.array(self._box_radius)
        self._cuboid_edges = tuple(e.astype(np.int64) for e in _CUBOID_EDGES)
        self._box_out = np.empty((len(boxes), 4), dtype=np.int64)
        self._box_inside = np.empty(len(boxes), dtype=np.uint8)
        self._wall_poly = np.empty((8, 5, 2), dtype=np.int32)
        self._wall_n = np.empty(8, dtype=np.int64)
        # view frustum's side planes (a pixel beyond the image edge): sin, cos of the half angles
        th = math.atan((self.cx + 2) / self.fx)
        tv = math.atan((self.cy + 2) / self.fy)
        self._frustum = (math.sin(th), math.cos(th), math.sin(tv), math.cos(tv))
        # camera-frame point p is beyond plane k when (p @ _view_planes)[k] > _view_bounds[k]:
        # the left, right, top and bottom planes of that frustum, and behind the camera plane
        sh, ch, sv, cv = self._frustum
        self._view_planes = np.array([[-sh, -sh, -sv, -sv, -1.0], [ch, -ch, 0.0, 0.0, 0.0],
                                      [0.0, 0.0, cv, -cv, 0.0]])
        self._view_bounds = np.array([0.0, 0.0, 0.0, 0.0, -NEAR_MM])
        # the plan depends on the field alone: built once per process for each field (~75 ms,
        # paid by every run a learning robot makes otherwise), shared read-only
        key = (self._s, self.geometry.lines, self.geometry.circles)
        plan = _FLOOR_PLANS.get(key)
        if plan is None:
            plan = self._build_floor_plan()
            plan.flags.writeable = False
            _FLOOR_PLANS[key] = plan
        self._floor_plan = plan
        # floor point (X, Y, 1) in mm -> floor-plan cell (column, row, 1)
        cell = FLOOR_CELL_MM
        self._plan_from_floor = [[1.0 / cell, 0.0, s.half_length_mm / cell - 0.5],
                                 [0.0, 1.0 / cell, s.half_width_mm / cell - 0.5],
                                 [0.0, 0.0, 1.0]]
        # the same as arrays for the compiled floor, and its output buffers
        self._K_inv_arr, self._plan_from_floor_arr = np.array(self._K_inv), np.array(self._plan_from_floor)
        self._floor_M, self._horizon = np.empty((3, 3)), np.empty(3)
        self._sky16 = np.empty((8, 2), dtype=np.int32)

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
        if self.compiled:
            sh, ch, sv, cv = self._frustum
            raster_kernel.boxes(self._box_centre, self._box_radius_arr, self._box_corners_arr, *self._cuboid_edges,
                                c, R, sh, ch, sv, cv, NEAR_MM, self.cx, self.cy, self.fx, self.fy, self.W, self.H,
                                self._box_out, self._box_inside)
            return ([None if b[0] < 0 else tuple(b) for b in self._box_out.tolist()],
                    self._box_inside.view(bool).tolist())
        out, inside = [None] * n, [False] * n
        # cull by bounding spheres first: most boxes are behind the camera or beside the view
        # (a few boxes of eight corners: plain floats, where numpy's per-call cost would dominate)
        sh, ch, sv, cv = self._frustum
        centres = _to_camera(self._box_centre, c, R).tolist()
        live = [k for k, ((x, y, z), rho) in enumerate(zip(centres, self._box_radius))
                if x > NEAR_MM - rho and abs(y) * ch - x * sh < rho and abs(z) * cv - x * sv < rho]
        cx, cy, fx, fy, W, H = self.cx, self.cy, self.fx, self.fy, self.W, self.H
        for k in live:
            p = _to_camera(self._box_corners[k], c, R)
            front = [d >= NEAR_MM for d in p[:, 0].tolist()]
            whole = all(front)
            if whole:
                q = p.tolist()
            elif not any(front):
                continue
            else:
                front = np.array(front)
                d = p[:, 0]
                i, j = _CUBOID_EDGES
                cross = front[i] != front[j]
                i, j = i[cross], j[cross]
                f = (NEAR_MM - d[i]) / (d[j] - d[i])
                q = np.concatenate([p[front], p[i] + f[:, None] * (p[j] - p[i])]).tolist()
            us = [cx - fx * y / x for x, y, _ in q]
            vs = [cy - fy * z / x for x, _, z in q]
            umin, umax, vmin, vmax = min(us), max(us), min(vs), max(vs)
            u0, u1 = max(0, math.floor(max(umin, -1.0))), min(W, math.ceil(min(umax, W + 1.0)) + 1)
            v0, v1 = max(0, math.floor(max(vmin, -1.0))), min(H, math.ceil(min(vmax, H + 1.0)) + 1)
            if u0 < u1 and v0 < v1:
                out[k] = (v0, v1, u0, u1)
            # the box of the bounding square is a little larger than the cylinder's silhouette
            inside[k] = whole and umin >= -1 and umax <= W + 1 and vmin >= -1 and vmax <= H + 1
        return out, inside

    def _walls(self, R, c, ids) -> None:
        """Fill the eight wall quads, clipped at the camera plane."""
        if self.compiled:
            sh, ch, sv, cv = self._frustum
            raster_kernel.wall_polygons(self._wall_pts, c, R, sh, ch, sv, cv, NEAR_MM, self.cx - 0.5, self.cy - 0.5,
                                        self.fx, self.fy, self._wall_poly, self._wall_n)
            if self.own_fill:  # OpenCV's fill, without its walk through the rows above the image
                raster_kernel.fill_polygons(ids, self._wall_poly, self._wall_n, WALL, 4)
                return
            for i, n in enumerate(self._wall_n.tolist()):
                if n:
                    cv2.fillConvexPoly(ids, self._wall_poly[i, :n], WALL, cv2.LINE_8, 4)
            return
        loc = _to_camera(self._wall_pts, c, R)
        # a quad with all four corners behind the camera plane, or beyond one side plane of the
        # view (a pixel past the image edge), fills nothing: most walls, most frames
        beyond = (_to_camera(loc, 0.0, self._view_planes) > self._view_bounds).reshape(8, 4, 5).all(axis=1)
        seen = [i for i, out in enumerate(beyond.any(axis=1).tolist()) if not out]
        if not seen:
            return
        # plain floats from here: a few corners, where numpy's per-call cost would be most of it
        pts = loc.tolist()
        # image coordinates with OpenCV's pixel centres at integers, 4 fractional bits
        ox, oy, fx, fy = self.cx - 0.5, self.cy - 0.5, self.fx, self.fy
        for i in seen:
            quad = pts[4 * i:4 * i + 4]
            if min(q[0] for q in quad) < NEAR_MM:
                quad = _clip_near(quad)
            poly = [(round((ox - fx * y / d) * 16.0), round((oy - fy * z / d) * 16.0)) for d, y, z in quad]
            cv2.fillConvexPoly(ids, np.array(poly, dtype=np.int32), WALL, cv2.LINE_8, 4)

    def _floor(self, R, c, ids) -> None:
        """Overwrite pixels whose ray meets the carpet inside the walls with carpet or line."""
        if self.compiled:
            raster_kernel.floor_homography(R, c, self._K_inv_arr, self._plan_from_floor_arr, self._floor_M,
                                           self._horizon)
            floor = cv2.warpPerspective(self._floor_plan, self._floor_M, (self.W, self.H),
                                        flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                                        borderMode=cv2.BORDER_CONSTANT, borderValue=_NOT_FLOOR)
            n = raster_kernel.sky_polygon(self._horizon, self.W, self.H, self._sky16)
            if n >= 3:
                if self.own_fill:
                    raster_kernel.fill_convex_poly(floor, self._sky16, n, _NOT_FLOOR, 4)
                else:
                    cv2.fillConvexPoly(floor, self._sky16[:n], _NOT_FLOOR, cv2.LINE_8, 4)
            # OpenCV's masked copy is SIMD: 2x a compiled loop's select, 5x its branch
            cv2.copyTo(floor, cv2.compare(floor, _NOT_FLOOR, cv2.CMP_NE), ids)
            return
        B = _matmul3(R.tolist(), self._K_inv)  # OpenCV image point -> field-frame ray
        cx, cy, cz = c.tolist()
        # (X, Y, 1) ~ (cx Dz - cz Dx, cy Dz - cz Dy, Dz): where the ray meets z = 0
        Hf = [[cx * b2 - cz * b0 for b0, b2 in zip(B[0], B[2])],
              [cy * b2 - cz * b1 for b1, b2 in zip(B[1], B[2])], B[2]]
        floor = cv2.warpPerspective(self._floor_plan, np.array(_matmul3(self._plan_from_floor, Hf)),
                                    (self.W, self.H),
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
            sky16 = np.array([(round(x * 16.0), round(y * 16.0)) for x, y in sky], dtype=np.int32)
            cv2.fillConvexPoly(floor, sky16, _NOT_FLOOR, cv2.LINE_8, 4)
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
            sx = np.where(edge[m] == 0, 1.0, -1.0).astype(np.float32)
            oid[m], depth[m] = self._goal(sx, dx[m], dy[m], dz[m], c)
        return oid, depth, mouth

    def _goal(self, sx, dx, dy, dz, c, depth: bool = True):
        """What rays through a goal mouth meet in the goal box: (ids, depths, or None when not
        ``depth``) of its carpet floor, its coloured walls, or nothing over them.  ``sx``
        (float32, +1 at the yellow goal's end, -1 at the other) broadcasts against the rays."""
        s = self._s
        cx, cy, cz = c.tolist()
        with np.errstate(divide="ignore", invalid="ignore"):
            t_back = np.where(np.abs(dx) > 1e-9, (sx * (s.half_length_mm + s.goal_depth_mm) - cx) / dx, np.inf)
            t_side = np.where(np.abs(dy) > 1e-9, (np.sign(dy) * s.goal_width_mm / 2 - cy) / dy, np.inf)
            t_floor = np.where(dz < -1e-9, -cz / dz, np.inf)
        t2 = np.minimum(t_back, t_side)
        z2 = cz + t2 * dz
        floor = t_floor < t2
        goal = ~floor & (z2 < s.goal_height_mm)
        gid = np.where(sx > 0, GOAL_YELLOW, GOAL_SKY_BLUE).astype(np.uint8)
        out = np.where(floor, np.uint8(CARPET), np.where(goal, gid, np.uint8(BACKGROUND)))
        if not depth:
            return out, None
        return out, np.where(floor, t_floor, np.where(goal, t2, np.float32(np.inf)))

    def _mouth(self, R, c, sx, box, ids) -> None:
        """Pixels of a goal mouth's box whose rays go through the mouth: what they meet in the
        goal box (exact ray cast).  ``sx`` is +1 for the yellow goal's end, -1 for the other."""
        s = self._s
        v0, v1, u0, u1 = box
        cx, cy, cz = c.tolist()
        if self.compiled:
            f32 = np.float32
            raster_kernel.mouth(ids, v0, v1, u0, u1, self._a, self._b, R.astype(f32), f32(sx),
                                f32(sx * s.half_length_mm - cx), f32(cx), f32(cy), f32(cz),
                                f32(s.goal_width_mm / 2), f32(s.wall_height_mm),
                                f32(sx) * f32(s.half_length_mm + s.goal_depth_mm), f32(s.goal_width_mm),
                                f32(s.goal_height_mm))
            return
        dx, dy, dz = self._rays(R, v0, v1, u0, u1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(sx * dx > 1e-9, (sx * s.half_length_mm - cx) / dx, np.inf)
        y, z = cy + t * dy, cz + t * dz
        # the end wall's line is part of the floor plan's edge, so a ray crossing it there leaves
        # the field through the mouth (z >= 0: it has not met the carpet before)
        through = (np.abs(y) < s.goal_width_mm / 2) & (z >= 0.0) & (z < s.wall_height_mm)
        a0, b0, w, h = cv2.boundingRect(through.view(np.uint8))
        if not w:
            return
        # the goal box over the rays' bounding box (elementwise, so each ray as if alone), kept
        # where the ray goes through the mouth
        rows, cols = slice(b0, b0 + h), slice(a0, a0 + w)
        out, _ = self._goal(np.full((1, 1), sx, dtype=np.float32), dx[rows, cols], dy[rows, cols],
                            dz[rows, cols], c, depth=False)
        np.copyto(ids[v0 + b0:v0 + b0 + h, u0 + a0:u0 + a0 + w], out, where=through[rows, cols])

    def _beacon(self, k, b, R, c, box, ids):
        """Draw beacon k over what is there; returns (box, mask of its coloured-band pixels)."""
        bx, by = b.centre_mm
        r = b.radius_mm
        top = b.bands[-1].z_max_mm
        v0, v1, u0, u1 = box
        ox, oy = float(c[0]) - bx, float(c[1]) - by
        if self.compiled:
            f32 = np.float32
            coloured = np.empty((v1 - v0, u1 - u0), dtype=np.uint8)
            raster_kernel.beacon(ids, v0, v1, u0, u1, self._a, self._b, R.astype(f32), f32(ox), f32(oy),
                                 f32(ox * ox + oy * oy - r * r), f32(c[2]), f32(b.bands[0].z_min_mm),
                                 f32(b.bands[1].z_min_mm), f32(b.bands[2].z_min_mm), f32(top),
                                 BEACON0 + 3 * k, coloured)
            return coloured.view(bool)
        dx, dy, dz = self._rays(R, v0, v1, u0, u1)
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

    def unshaded(self, ids: np.ndarray) -> np.ndarray:
        """``ids`` with every shading band of the ball as ``BALL`` (what ground truth counts)."""
        return cv2.LUT(ids, self._unshade)

    def _ball_shade(self, R, o, r) -> np.ndarray:
        """The shading inputs of :func:`fieldsim.raster_kernel.ball_band` (float32): the light
        (overhead, field +z) and the half vector between it and the view of the ball's centre,
        in camera axes, 1/r, the highlight's cosine, the band thresholds and the band ids."""
        L = (R[2, 0], R[2, 1], R[2, 2])  # field +z in camera axes: R^T z
        n = math.sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) or 1.0
        h = [L[i] + o[i] / n for i in range(3)]
        hn = math.sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]) or 1.0
        top, up, low, under, spot = self.ball_ids
        return np.array([*L, *(x / hn for x in h), 1.0 / r, math.cos(math.radians(HIGHLIGHT_DEG)),
                         *BALL_BAND_EDGES, spot, top, up, low, under], dtype=np.float32)

    def _ball_bands_numpy(self, t, v0, v1, u0, u1, ox, oy, oz, shade) -> np.ndarray:
        """:func:`fieldsim.raster_kernel.ball_band` over a box's depths ``t``: the same float32
        operations in the same order."""
        f32 = np.float32
        px = f32(ox) + t
        py = f32(oy) + t * self._a[None, u0:u1]
        pz = f32(oz) + t * self._b[v0:v1, None]
        s = shade
        nh = ((px * s[3] + py * s[4]) + pz * s[5]) * s[6]
        nl = ((px * s[0] + py * s[1]) + pz * s[2]) * s[6]
        ids = np.select([nh >= s[7], nl >= s[8], nl >= s[9], nl >= s[10]], [s[11], s[12], s[13], s[14]], s[15])
        return ids.astype(np.uint8)

    def _ball(self, ball_mm, R, c, ids) -> bool:
        """Draw the ball, in its shading bands, where it is the nearest thing; True when wholly
        visible."""
        r = self.ball_radius_mm
        bx, by = ball_mm
        box = self._sphere_box(R, c, (bx, by, r), r)
        if box is None:
            return False
        v0, v1, u0, u1 = box
        # in camera axes (rotation-free): rays (1, a[u], b[v]), o = camera minus sphere centre
        ox, oy, oz = _point_to_camera((float(c[0]), float(c[1]), float(c[2])), (bx, by, r), R)
        inside = self.geometry.inside(bx, by, r + 1.0)
        shade = self._ball_shade(R, (ox, oy, oz), r)
        if self.compiled:
            f32 = np.float32
            hit = np.empty((v1 - v0, u1 - u0), dtype=np.uint8)
            t = np.empty((v1 - v0, u1 - u0), dtype=np.float32)
            band = np.zeros((v1 - v0, u1 - u0), dtype=np.uint8)
            n_all = raster_kernel.ball(ids, v0, v1, u0, u1, self._a, self._b, self._len2, f32(ox), f32(oy),
                                       f32(oz), f32(ox * ox + oy * oy + oz * oz - r * r), inside, hit, t,
                                       shade, band)
            hit = hit.view(bool)
            if inside:
                clipped = v0 == 0 or u0 == 0 or v1 == self.H or u1 == self.W
                return n_all > 0 and not clipped
            return self._ball_behind_scene(R, c, box, hit, t, band, ids)
        a = self._len2[v0:v1, u0:u1]
        bq = (np.float32(ox) + np.float32(oz) * self._b[v0:v1, None]) + np.float32(oy) * self._a[None, u0:u1]
        cq = np.float32(ox * ox + oy * oy + oz * oz - r * r)
        disc = bq * bq - a * cq
        hit = disc >= 0
        with np.errstate(invalid="ignore"):
            t = (-bq - np.sqrt(np.where(hit, disc, 0))) / a
        hit &= t > 0
        with np.errstate(invalid="ignore"):
            band = self._ball_bands_numpy(t, v0, v1, u0, u1, ox, oy, oz, shade)
        if not inside:
            return self._ball_behind_scene(R, c, box, hit, t, band, ids)
        # wholly inside the walls: nothing of the scene can be in front of it
        ids[v0:v1, u0:u1][hit] = band[hit]
        clipped = v0 == 0 or u0 == 0 or v1 == self.H or u1 == self.W
        return int(np.count_nonzero(hit)) > 0 and not clipped

    def _ball_behind_scene(self, R, c, box, hit, t, band, ids) -> bool:
        """Draw a ball at a wall or in a goal, whose ``hit`` pixels (ray depths ``t``) the walls
        or the goal box may hide in part (cast only the rays that meet the ball); True when
        wholly visible."""
        v0, v1, u0, u1 = box
        dx, dy, dz = self._rays(R, v0, v1, u0, u1)
        _, depth, _ = self._scene(dx[hit], dy[hit], dz[hit], c)
        vis = hit.copy()
        vis[hit] = t[hit] < depth
        ids[v0:v1, u0:u1][vis] = band[vis]
        n_all = int(np.count_nonzero(hit))
        clipped = v0 == 0 or u0 == 0 or v1 == self.H or u1 == self.W
        return n_all > 0 and not clipped and int(np.count_nonzero(vis)) == n_all

    def _sphere_box(self, R, c, centre, r):
        """Image box (v0, v1, u0, u1) of a sphere's silhouette, clipped; None when off-image.

        The silhouette's extreme columns are the image lines whose planes through the camera
        touch the sphere: plane w = k x at distance r from the centre (x, w) in camera axes.
        """
        x, y, z = _point_to_camera(centre, (float(c[0]), float(c[1]), float(c[2])), R)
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
        # C order: the compiled ray casts take one array layout (another would compile anew)
        c = np.ascontiguousarray(pose.position_mm, dtype=np.float64)
        R = np.ascontiguousarray(pose.rotation, dtype=np.float64)
        if c.shape != (3,) or R.shape != (3, 3) or not all(map(math.isfinite, c.tolist() + R.ravel().tolist())):
            raise ValueError(f"camera pose must be a finite (3,) position and 3x3 rotation, got "
                             f"{pose!r}")
        ids = np.zeros((self.H, self.W), dtype=np.uint8)  # BACKGROUND
        boxes, inside = self._boxes(R, c)
        nb = len(self.beacons)
        # beacons in view, farthest first (the walls drawn next hide their lower parts)
        drawn = []
        x, y = float(c[0]), float(c[1])
        order = sorted((k for k in range(nb) if boxes[2 * k] is not None),
                       key=lambda k: -math.hypot(self.beacons[k].centre_mm[0] - x,
                                                 self.beacons[k].centre_mm[1] - y))
        for k in order:
            drawn.append((k, boxes[2 * k], self._beacon(k, self.beacons[k], R, c, boxes[2 * k], ids)))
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
