"""Object recognition from colour regions: the ball, beacons and goals, each with a confidence.

* **Ball**: orange regions scored by size, squareness of the box and circular fill (area over
  the disc of the estimated radius).  A region cut by the image edge keeps its uncut extent as
  the diameter and its centre is moved off the edge.  Distance: near the robot from the
  ground-plane bearing (the ray through the centre meets the plane z = ball radius), far away
  from apparent size (range = f * R / r_px), blended linearly between ``near_mm`` and
  ``far_mm`` -- the papers' practice; a region cut by the edge uses the bearing only.
* **Beacons**: a pink region and a yellow or sky-blue region, side by side across the image's
  up direction, similar in width and adjacent along it; which colour is above gives the
  identity (``BEACON_IDS``, the field map the robot is given).  "Up" is the image direction of
  world up from the camera pose when one is given (our addition; the 2004 code assumed the image
  vertical, which is what a rotated image from a shaking gait breaks), else the image vertical.
  Each beacon also reports its centroid offset from the image centre and its slope (seed 004's
  M_d and M_theta: 90 degrees is upright).  Distance and bearing are of the beacon's axis from
  the body centre (:func:`beacon_range`: the two bands' elevation angles and the camera pose).
* **Goals**: large, dense yellow or sky-blue regions not used by a beacon; bearing from the
  centroid, distance from where the region's bottom meets the carpet.

Units: mm, rad, pixels.  Percepts are in the robot frame of :mod:`vision.geometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .colour_table import ColourTable
from .geometry import CameraIntrinsics, CameraPose
from .segment import Region, segment

BALL_RADIUS_MM = 42.0
#: What a beacon looks like (docs/field.md): two 100 mm colour bands on a 50 mm-radius cylinder.
BEACON_BAND_MM = 100.0
BEACON_RADIUS_MM = 50.0
#: (upper colour, lower colour) -> beacon name: the field map (docs/field.md; pink on top on
#: the left side of the field, +y).
BEACON_IDS = {("pink", "yellow"): "beacon_yellow_left", ("yellow", "pink"): "beacon_yellow_right",
              ("pink", "sky_blue"): "beacon_sky_blue_left", ("sky_blue", "pink"): "beacon_sky_blue_right"}


@dataclass(frozen=True)
class RecogniserParams:
    """Thresholds of the recognisers (pixels, mm).  Raises ``ValueError`` for bad values."""

    ball_min_area_px: int = 6
    ball_min_confidence: float = 0.35
    near_mm: float = 500.0
    far_mm: float = 1000.0
    beacon_min_area_px: int = 6
    goal_min_area_px: int = 40

    def __post_init__(self) -> None:
        for name in ("ball_min_area_px", "beacon_min_area_px", "goal_min_area_px"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"recogniser {name} must be an integer >= 1, got {v!r}")
        if not 0 <= self.ball_min_confidence <= 1:
            raise ValueError(f"ball_min_confidence must be in [0, 1], got {self.ball_min_confidence!r}")
        if not 0 < self.near_mm < self.far_mm:
            raise ValueError(f"need 0 < near_mm < far_mm, got {self.near_mm!r}, {self.far_mm!r}")


@dataclass(frozen=True)
class BallPercept:
    confidence: float
    distance_mm: float
    bearing_rad: float
    x_mm: float
    y_mm: float
    centre_px: tuple[float, float]
    radius_px: float
    area_px: int


@dataclass(frozen=True)
class BeaconPercept:
    name: str
    confidence: float
    distance_mm: float
    bearing_rad: float
    centroid_px: tuple[float, float]
    centroid_offset_px: tuple[float, float]  # from the image centre (u right, v down)
    slope_deg: float  # angle of the lower-to-upper band axis; 90 = upright in the image


@dataclass(frozen=True)
class GoalPercept:
    colour: str
    confidence: float
    distance_mm: float | None
    bearing_rad: float
    area_px: int


@dataclass(frozen=True)
class Percepts:
    """What one frame shows.  ``ball`` is None when no ball was recognised."""

    ball: BallPercept | None
    beacons: tuple[BeaconPercept, ...] = ()
    goals: tuple[GoalPercept, ...] = ()
    unpaired_beacon_bands: int = 0
    regions: dict = field(default_factory=dict, repr=False, compare=False)


def beacon_range(pose: CameraPose, intr: CameraIntrinsics, upper_px, lower_px, centre_px) -> tuple[float, float]:
    """(distance mm, bearing rad) of a beacon's axis from the body centre (robot frame), from its
    band centroids' image points.

    The band centres stand ``BEACON_BAND_MM`` apart, one above the other, so at horizontal range
    rho from the camera their rays' elevation tangents differ by band / rho, whatever the
    camera's height: rho = band / (tan e_upper - tan e_lower), each elevation from the camera
    pose (head and body pitch included), so the camera's tilt cancels to first order.  The
    centroids lie on the cylinder's visible face, whose depth averaged over the silhouette
    (weighted by each column's projected width, cos theta) is the axis's less r pi / 4; the axis is
    that much farther along the ray.  Then the point is moved from the camera to the body centre
    -- the camera rides 150-230 mm ahead of it on the neck, which is what made the range read
    8-25 % short when it was reported from the camera.  Raises nothing: rays that do not
    diverge upward (a degenerate pair) fall back to the range from the image separation.
    """
    hi = pose.ray_robot(intr, *upper_px)
    lo = pose.ray_robot(intr, *lower_px)
    c = pose.ray_robot(intr, *centre_px)
    t_hi = hi[2] / math.hypot(hi[0], hi[1])
    t_lo = lo[2] / math.hypot(lo[0], lo[1])
    ch = math.hypot(c[0], c[1])
    if t_hi - t_lo > 1e-4:
        rho = BEACON_BAND_MM / (t_hi - t_lo) + BEACON_RADIUS_MM * math.pi / 4
    else:
        f = 0.5 * (intr.fx_px + intr.fy_px)
        rho = f * BEACON_BAND_MM / max(math.hypot(upper_px[0] - lower_px[0], upper_px[1] - lower_px[1]), 0.5)
    x = float(pose.position_mm[0]) + rho * c[0] / ch
    y = float(pose.position_mm[1]) + rho * c[1] / ch
    return math.hypot(x, y), math.atan2(y, x)


def _bearing_of(pose: CameraPose, intr: CameraIntrinsics, u: float, v: float) -> float:
    d = pose.ray_robot(intr, u, v)
    return math.atan2(d[1], d[0])


class Recogniser:
    """Colour table + segmentation + recognisers for one camera (see the module docstring)."""

    def __init__(self, table: ColourTable, intrinsics: CameraIntrinsics = CameraIntrinsics(),
                 params: RecogniserParams = RecogniserParams()) -> None:
        self.table = table
        table.prepare()  # its kernel or lookup made now rather than on the first frame
        self.intr = intrinsics
        self.params = params
        self.c = {n: table.index(n) for n in ("orange", "pink", "yellow", "sky_blue")}
        self._name = {v: k for k, v in self.c.items()}

    def process(self, yuv: np.ndarray, pose: CameraPose) -> Percepts:
        """Classify, segment and recognise one (H, W, 3) uint8 YUV frame."""
        cls = self.table.classify(yuv)
        regions = segment(cls, tuple(self.c.values()))
        ball = self.ball(regions[self.c["orange"]], pose)
        beacons, used, unpaired = self.beacons(regions, pose)
        goals = self.goals(regions, used, pose)
        return Percepts(ball, beacons, goals, unpaired, regions)

    # --- ball ----------------------------------------------------------------------------------
    def ball(self, regions: list[Region], pose: CameraPose) -> BallPercept | None:
        p, W, H = self.params, self.intr.width_px, self.intr.height_px
        best, best_score = None, 0.0
        for r in regions:
            if r.area < p.ball_min_area_px:
                break
            u0, v0, u1, v1 = r.box
            w, h = r.width, r.height
            cut_l, cut_r, cut_t, cut_b = u0 == 0, u1 == W - 1, v0 == 0, v1 == H - 1
            cut = cut_l or cut_r or cut_t or cut_b
            if cut:
                rad = max(w, h) / 2
                # the uncut extent is the diameter; move the centre off the cut edge
                cu = (u1 + 1 - rad) if cut_l and not cut_r else (u0 + rad) if cut_r and not cut_l else r.centroid[0]
                cv = (v1 + 1 - rad) if cut_t and not cut_b else (v0 + rad) if cut_b and not cut_t else r.centroid[1]
                square = 1.0
            else:
                rad = 0.5 * math.sqrt(r.area / math.pi) + 0.25 * (w + h) / 2
                cu, cv = r.centroid
                square = min(w, h) / max(w, h)
            fill = r.area / (math.pi * rad * rad)
            size = min(1.0, r.area / 20.0)
            fill_score = max(0.0, 1.0 - abs(fill - 1.0) / 0.6) if not cut else min(1.0, fill / 0.5)
            conf = size * (square ** 0.7) * fill_score
            score = conf * math.sqrt(r.area)
            if conf >= p.ball_min_confidence and score > best_score:
                best, best_score = (r, cu, cv, rad, conf, cut), score
        if best is None:
            return None
        r, cu, cv, rad, conf, cut = best
        return self._ball_percept(r, cu, cv, rad, conf, cut, pose)

    def _ball_percept(self, r, cu, cv, rad, conf, cut, pose: CameraPose) -> BallPercept:
        p, intr = self.params, self.intr
        d = pose.ray_robot(intr, cu, cv)
        d_unit = d / np.linalg.norm(d)
        # size: range to the centre from the apparent radius (off-axis pixels are larger by the
        # ray's length over its depth)
        f = 0.5 * (intr.fx_px + intr.fy_px)
        rng_size = f * BALL_RADIUS_MM / max(rad, 0.5) * float(np.linalg.norm(d))
        p_size = pose.position_mm + rng_size * d_unit
        p_plane = pose.ground_point(intr, cu, cv, BALL_RADIUS_MM)
        if p_plane is None or cut and p_plane is None:
            pt = p_size
        elif cut:
            pt = p_plane
        else:
            dist_plane = math.hypot(p_plane[0], p_plane[1])
            w = min(1.0, max(0.0, (dist_plane - p.near_mm) / (p.far_mm - p.near_mm)))
            pt = (1 - w) * p_plane + w * p_size
        x, y = float(pt[0]), float(pt[1])
        return BallPercept(conf, math.hypot(x, y), math.atan2(y, x), x, y, (cu, cv), rad, r.area)

    # --- beacons ---------------------------------------------------------------------------------
    def beacons(self, regions, pose: CameraPose | None):
        p = self.params
        pinks = [r for r in regions[self.c["pink"]] if r.area >= p.beacon_min_area_px]
        if not pinks:
            return (), set(), 0
        up = pose.image_up() if pose is not None else (0.0, -1.0)
        across = (-up[1], up[0])
        others = [r for k in ("yellow", "sky_blue") for r in regions[self.c[k]]
                  if r.area >= p.beacon_min_area_px]
        out, used = [], set()
        for pk in pinks:
            best = None
            for g in others:
                if id(g) in used:
                    continue
                dc = (g.centroid[0] - pk.centroid[0], g.centroid[1] - pk.centroid[1])
                along = dc[0] * up[0] + dc[1] * up[1]  # > 0: the goal colour is above pink
                side = abs(dc[0] * across[0] + dc[1] * across[1])
                wp = abs(pk.width * across[0]) + abs(pk.height * across[1])
                wg = abs(g.width * across[0]) + abs(g.height * across[1])
                hp = abs(pk.width * up[0]) + abs(pk.height * up[1])
                hg = abs(g.width * up[0]) + abs(g.height * up[1])
                wmax = max(wp, wg)
                if side > 0.6 * wmax or not 0.4 <= wp / wg <= 2.5:
                    continue
                gap = abs(along) - 0.5 * (hp + hg)
                if gap > 0.5 * max(hp, hg) or abs(along) < 0.25 * (hp + hg):
                    continue
                score = (1 - side / (0.6 * wmax)) * min(wp, wg) / wmax * min(1.0, (pk.area + g.area) / 40.0)
                if best is None or score > best[0]:
                    best = (score, g, along)
            if best is None:
                continue
            score, g, along = best
            used.add(id(g))
            gname = self._name[g.colour]
            upper, lower = (gname, "pink") if along > 0 else ("pink", gname)
            name = BEACON_IDS.get((upper, lower))
            if name is None:
                continue
            out.append(self._beacon_percept(name, score, pk if upper == "pink" else g,
                                            g if upper == "pink" else pk, pose))
        unpaired = len(pinks) - len(out)
        return tuple(out), used, unpaired

    def _beacon_percept(self, name, conf, upper: Region, lower: Region, pose) -> BeaconPercept:
        intr = self.intr
        a = upper.area + lower.area
        cu = (upper.centroid[0] * upper.area + lower.centroid[0] * lower.area) / a
        cv = (upper.centroid[1] * upper.area + lower.centroid[1] * lower.area) / a
        du = upper.centroid[0] - lower.centroid[0]
        dv = upper.centroid[1] - lower.centroid[1]
        slope = math.degrees(math.atan2(-dv, du))
        if pose is None:
            # no camera pose: the two band centroids are one band height apart, range from
            # their image separation, from the camera
            f = 0.5 * (intr.fx_px + intr.fy_px)
            dist = f * BEACON_BAND_MM / max(math.hypot(du, dv), 0.5)
            bearing = math.atan2(intr.cx_px - cu, intr.fx_px)
        else:
            dist, bearing = beacon_range(pose, intr, upper.centroid, lower.centroid, (cu, cv))
        return BeaconPercept(name, float(conf), dist, bearing, (cu, cv),
                             (cu - intr.cx_px, cv - intr.cy_px), slope)

    # --- goals --------------------------------------------------------------------------------
    def goals(self, regions, used, pose: CameraPose | None):
        p, intr, out = self.params, self.intr, []
        for k in ("yellow", "sky_blue"):
            for r in regions[self.c[k]]:
                if id(r) in used or r.area < p.goal_min_area_px or r.density < 0.4:
                    continue
                cu, cv = r.centroid
                dist = None
                bearing = math.atan2(intr.cx_px - cu, intr.fx_px)
                if pose is not None:
                    bearing = _bearing_of(pose, intr, cu, cv)
                    if r.box[3] < intr.height_px - 1:
                        gp = pose.ground_point(intr, cu, r.box[3] + 1.0)
                        dist = None if gp is None else float(math.hypot(gp[0], gp[1]))
                conf = min(1.0, r.area / 400.0) * min(1.0, r.density / 0.7)
                out.append(GoalPercept(k, conf, dist, bearing, r.area))
                break  # the largest region of a colour is the goal
        return tuple(out)
