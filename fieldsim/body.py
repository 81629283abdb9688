"""The ERS-7's body on flat ground: feet from the true joint angles, support, attitude, locomotion.

Each physics step :meth:`BodyModel.step` takes the servos' *true* leg angles and

1. runs the leg forward kinematics (:func:`ers7.kinematics.foot_positions_list`, which the
   kernel repeats in compiled form; a test keeps the two equal);
2. finds the feet on the ground and the body's attitude from them: with three or more feet in
   contact the ground is the plane through them; with two (a trot's diagonal pair) the plane is
   the smallest change of the last one that puts both on the ground -- the rotation about the
   support line is held, which is the dynamic-balance assumption of a trot; with one or none the
   attitude is held;
3. sets the body's height so that no foot sinks into the floor; if the legs pull up faster than
   gravity can follow the body is airborne (ballistic) until a foot lands;
4. moves the body in the plane by the motion of its stance feet: feet that stay in contact over
   a step are taken to stay put on the carpet, so the body moves by the rigid motion (2-D fit,
   translation and yaw) that keeps them there.  Traction is reduced when the stance feet
   disagree (a foot dragging forward while the others push back: the fit's residual) or when
   only one foot is down, and the body's planar acceleration never exceeds ``mu * g``; in the
   air the body coasts;
5. checks balance: when the centre of mass, projected along gravity, lies outside the support
   polygon (widened by ``stability_margin_mm``) for longer than ``fall_after_s`` the robot falls;
   it lies on its side for ``get_up_after_s`` and then gets up (scripted: legs back under it);
6. derives the accelerometer (specific force: body acceleration minus gravity, body frame, m/s^2);
7. estimates the torque each leg joint delivers (:attr:`BodyModel.joint_load_nm`): the body's
   weight shared equally by the feet in contact, times the horizontal lever arm from the joint's
   axis to the foot (quasi-static; swing legs and the legs' own mass are neglected).  The field
   world passes these to the servos, whose top speed falls with load.

Two implementations of the same arithmetic: :class:`CompiledBodyModel` (numba,
:mod:`fieldsim.body_kernel`; the default) and :class:`InterpretedBodyModel` (plain Python floats,
``ERS7_COMPILED=0``); :data:`BodyModel` is the one in use, and the tests hold the two equal bit
for bit.  Modelling assumptions are stated in :class:`BodyParams` and ``docs/field.md``.

>>> import numpy as np
>>> b = BodyModel()
>>> b.step(np.zeros(12), 0.008).contacts
(True, True, True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ers7 import compiled, kinematics, spec
from ers7.kinematics import head_point, head_pose  # noqa: F401 -- the world and camera use them from here
from ers7.validation import check_fields

from . import ers7_shape as shape

if compiled.ENABLED:
    from . import body_kernel

_NO_LOAD = (0.0,) * spec.LEG_JOINT_COUNT
_WEIGHT_N = spec.BODY_MASS_KG * spec.GRAVITY_M_S2
#: Per leg (spec.LEGS order): the kinematics' fore/aft and left/right mirror signs and the
#: lower leg's pad vector (forward, down) at knee = 0.
_LEGS = tuple((sx, sy) + tuple(pad) for sx, sy, pad in zip(
    (1.0, 1.0, -1.0, -1.0), (1.0, -1.0, 1.0, -1.0),
    (spec.FRONT_LOWER_LEG_MM, spec.FRONT_LOWER_LEG_MM, spec.HIND_LOWER_LEG_MM,
     spec.HIND_LOWER_LEG_MM)))




@dataclass(frozen=True)
class BodyParams:
    """Body-model constants (mm, s).  All modelling assumptions; raises ``ConfigError``.

    * ``contact_band_mm``: a foot this close to the floor bears weight (the pads are soft).
    * ``attitude_band_mm``: only feet this close to the lowest one set the body's attitude.
    * ``mu``: carpet-rubber traction; caps the planar acceleration at ``mu * g``.
    * ``slip_residual_mm``: stance-foot disagreement (rms, per step) at which traction halves.
    * ``single_foot_traction``: fraction of the stance motion one foot transmits (it pivots).
    * ``stability_margin_mm``: how far outside the support polygon the centre of mass may stray
      before it counts as unstable (a trot balances dynamically about its diagonal line).
    * ``fall_after_s``: unstable this long -> fall.  ``max_tilt_rad``: beyond this, fall at once.
    * ``get_up_after_s``: time lying down before the scripted get-up.
    * ``air_damping_per_s``: planar velocity loss while airborne (small).
    """

    contact_band_mm: float = 1.5
    attitude_band_mm: float = 0.5
    mu: float = 0.7
    slip_residual_mm: float = 1.5
    single_foot_traction: float = 0.5
    stability_margin_mm: float = 30.0
    fall_after_s: float = 0.4
    max_tilt_rad: float = math.radians(50.0)
    get_up_after_s: float = 3.0
    air_damping_per_s: float = 0.5

    def __post_init__(self) -> None:
        check_fields(self, ("contact_band_mm", "attitude_band_mm", "mu", "slip_residual_mm", "fall_after_s",
                            "max_tilt_rad", "get_up_after_s"), lo=0.0, lo_open=True)
        check_fields(self, ("stability_margin_mm", "air_damping_per_s"), lo=0.0)
        check_fields(self, ("single_foot_traction",), lo=0.0, hi=1.0)


class BodyStep(NamedTuple):
    """What one body step produced (robot frame: x forward along the heading, y left; mm, s).

    A named tuple rather than a frozen dataclass: one is built every physics step, and a frozen
    dataclass costs several microseconds to construct.
    """

    feet_body_mm: list             # 4 x [x, y, z] in the body frame, legs in spec.LEGS order
    contacts: tuple[bool, bool, bool, bool]
    height_mm: float               # body origin above the floor
    pitch_rad: float               # nose-down positive
    roll_rad: float                # right side down positive
    velocity_mm_s: tuple[float, float]  # planar, robot frame
    yaw_rate_rad_s: float
    accel_m_s2: tuple[float, float, float]  # accelerometer reading before noise and clipping
    airborne: bool
    fallen: bool
    com_outside_mm: float          # distance of the COM projection outside the support (0 inside)


class CompiledBodyModel:
    """The body's state on flat ground, advanced once per physics step from the true leg angles.

    State: ground plane in the body frame (slopes), height and vertical speed, planar velocity
    and yaw rate (robot frame), the stance feet of the last step, fall timers -- a float vector
    that :func:`fieldsim.body_kernel.step` advances (the model's arithmetic, compiled; this class
    is its Python face).  The pose in the field (x, y, heading) is *not* kept here: the field
    world integrates the velocities in pymunk, where walls can stop the body.
    """

    def __init__(self, params: BodyParams = BodyParams()) -> None:
        self.params = params
        body_kernel.warm()  # compiled or loaded once a process, its time recorded
        self._cst = body_kernel.constants()
        self._pp = np.array([float(getattr(params, n)) for n in body_kernel.PARAM_NAMES])
        self._out = np.zeros(body_kernel.N_OUT)
        self._st = body_kernel.new_state()
        self.reset()

    def reset(self) -> None:
        """Forget motion and support: the next step settles the body on its feet."""
        falls = self._st[body_kernel.FALLS]
        self._st[:] = body_kernel.new_state()
        self._st[body_kernel.FALLS] = falls
        self.last: BodyStep | None = None
        self._publish()
        #: Torque (N m) each leg joint delivers, from the last step (see the module doc, item 7).
        self.joint_load_nm = list(_NO_LOAD)

    @property
    def fallen(self) -> bool:
        """Lying on its side (after a fall, until the scripted get-up)."""
        return bool(self._st[body_kernel.FALLEN] != 0.0)

    @property
    def falls(self) -> int:
        """Falls since this model was made (a reset keeps the count)."""
        return int(self._st[body_kernel.FALLS])

    def _publish(self) -> None:
        """Copy the state's height and attitude axes out as plain floats (read every step)."""
        s = self._st.tolist()
        k = body_kernel.BASIS
        #: Body origin above the floor (mm).
        self.height_mm = s[body_kernel.HEIGHT]
        #: World up, the heading and left axes, as unit vectors in the body frame.
        self.basis = (tuple(s[k:k + 3]), tuple(s[k + 3:k + 6]), tuple(s[k + 6:k + 9]))

    # --- one step ----------------------------------------------------------------------------
    def step(self, leg_angles_rad, dt_s: float, mu: float | None = None) -> BodyStep:
        """Advance the body by ``dt_s`` given 12 true leg angles (rad); returns this step's result.

        ``mu`` is the carpet's friction under the robot this step (default ``params.mu``): it
        scales the traction cap and the stance-foot disagreement the pads absorb before they
        slip.  Raises ``ValueError`` for a bad angle vector or a non-positive dt.
        """
        if not dt_s > 0:
            raise ValueError(f"body step dt_s must be positive, got {dt_s!r}")
        q = np.ascontiguousarray(leg_angles_rad[: spec.LEG_JOINT_COUNT], dtype=np.float64)
        mu = self.params.mu if mu is None else mu
        if q.shape != (spec.LEG_JOINT_COUNT,) or body_kernel.step(q, float(dt_s), float(mu), self._st, self._pp,
                                                                  self._cst, self._out):
            raise ValueError(f"expected 12 finite leg angles in rad, got {q!r}")
        self._publish()
        o = self._out.tolist()
        self.joint_load_nm = o[body_kernel.OUT_LOADS:body_kernel.OUT_LOADS + spec.LEG_JOINT_COUNT]
        self.last = BodyStep([o[0:3], o[3:6], o[6:9], o[9:12]],
                             (o[12] != 0.0, o[13] != 0.0, o[14] != 0.0, o[15] != 0.0),
                             o[16], o[17], o[18], (o[19], o[20]), o[21], (o[22], o[23], o[24]),
                             o[25] != 0.0, o[26] != 0.0, o[27])
        return self.last


def _plane3(p, q, r):
    """Plane z = c + a x + b y through three points; None if they are (nearly) collinear."""
    ux, uy, uz = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    vx, vy, vz = r[0] - p[0], r[1] - p[1], r[2] - p[2]
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    if abs(nz) < 1e-6 * (abs(nx) + abs(ny) + 1e-9) or abs(nz) < 1e-9:
        return None
    a, b = -nx / nz, -ny / nz
    return a, b


#: Feet in counter-clockwise order around the body (LF, LH, RH, RF): any subset of a convex
#: quadrilateral taken in this order stays in convex order, so no hull sort is needed.
_CCW = (0, 2, 3, 1)


def _outside_distance(pt, poly):
    """Distance of 2-D point ``pt`` outside the convex polygon ``poly`` (0 when inside).

    ``poly`` lists 1 to 4 points in convex (either winding) order; 1 point or 2 are a point or
    a segment, whose "inside" is empty.
    """
    px, py = pt
    n = len(poly)
    if n == 0:
        return math.inf
    if n == 1:
        return math.hypot(px - poly[0][0], py - poly[0][1])
    if n == 2:
        edges = ((poly[0], poly[1]),)
    else:
        edges = tuple((poly[i], poly[(i + 1) % n]) for i in range(n))
        area = sum(ax * by - bx * ay for (ax, ay), (bx, by) in edges)
        sign = 1.0 if area >= 0 else -1.0
        if all(sign * ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) >= 0
               for (ax, ay), (bx, by) in edges):
            return 0.0
    best = math.inf
    for (ax, ay), (bx, by) in edges:
        ex, ey = bx - ax, by - ay
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / L2))
        d = math.hypot(px - ax - t * ex, py - ay - t * ey)
        if d < best:
            best = d
    return best


class InterpretedBodyModel:
    """The body model in plain Python floats: the arithmetic :mod:`fieldsim.body_kernel` compiles,
    run by the interpreter (``ERS7_COMPILED=0``; the tests compare the two bit for bit).

    The body's state on flat ground, advanced once per physics step from the true leg angles.

    State: ground plane in the body frame (slopes ``a``, ``b``), height and vertical speed,
    planar velocity and yaw rate (robot frame), the stance feet of the last step, fall timers.
    The pose in the field (x, y, heading) is *not* kept here: the field world integrates the
    velocities in pymunk, where walls can stop the body.
    """

    def __init__(self, params: BodyParams = BodyParams()) -> None:
        self.params = params
        self.falls = 0
        self.reset()

    def reset(self) -> None:
        """Forget motion and support: the next step settles the body on its feet."""
        self._a = self._b = 0.0
        self._settled = False
        self.height_mm = 0.0
        self._vz = 0.0
        self._vx = self._vy = self._wz = 0.0
        self._prev_h = None  # horizontal coords of each foot last step (None: not in contact)
        self._unstable_s = 0.0
        self.fallen = False
        self._fallen_s = 0.0
        self._fall_side = 1.0
        self.last: BodyStep | None = None
        self.basis = self._basis()
        #: Torque (N m) each leg joint delivers, from the last step (see the module doc, item 7).
        self.joint_load_nm = _NO_LOAD

    # --- attitude helpers -------------------------------------------------------------------
    def _basis(self):
        """World up and the horizontal heading axes, as unit vectors in the body frame."""
        a, b = self._a, self._b
        k = 1.0 / math.sqrt(1.0 + a * a + b * b)
        nx, ny, nz = -a * k, -b * k, k
        # heading: body x with its component along the up vector removed
        hx, hy, hz = 1.0 - nx * nx, -nx * ny, -nx * nz
        m = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
        hx, hy, hz = hx * m, hy * m, hz * m
        # left = up x heading
        lx, ly, lz = ny * hz - nz * hy, nz * hx - nx * hz, nx * hy - ny * hx
        return (nx, ny, nz), (hx, hy, hz), (lx, ly, lz)

    def _fit_attitude(self, feet, cand):
        pts = [feet[i] for i in cand]
        if len(pts) >= 3:
            ab = _plane3(*pts) if len(pts) == 3 else kinematics.plane_slopes(pts)
            if ab is not None:
                self._a, self._b = ab
        elif len(pts) == 2:
            (x1, y1, z1), (x2, y2, z2) = pts
            dx, dy, dz = x2 - x1, y2 - y1, z2 - z1
            d2 = dx * dx + dy * dy
            if d2 > 900.0:  # feet closer than 30 mm say nothing about attitude
                lam = (dz - (self._a * dx + self._b * dy)) / d2
                self._a += lam * dx
                self._b += lam * dy

    def _lowest_c(self, feet):
        a, b = self._a, self._b
        return min(z - a * x - b * y for x, y, z in feet)

    # --- one step ----------------------------------------------------------------------------
    def step(self, leg_angles_rad, dt_s: float, mu: float | None = None) -> BodyStep:
        """Advance the body by ``dt_s`` given 12 true leg angles (rad); returns this step's result.

        ``mu`` is the carpet's friction under the robot this step (default ``params.mu``): it
        scales the traction cap and the stance-foot disagreement the pads absorb before they
        slip.  Raises ``ValueError`` for a bad angle vector (from the kinematics) or a
        non-positive dt.
        """
        if not dt_s > 0:
            raise ValueError(f"body step dt_s must be positive, got {dt_s!r}")
        feet = kinematics.foot_positions_list(leg_angles_rad[: spec.LEG_JOINT_COUNT])
        mu = self.params.mu if mu is None else mu
        if self.fallen:
            self.joint_load_nm = _NO_LOAD
            return self._lying(feet, dt_s)
        if not self._settled:
            self._settle(feet)
        gaps, c = self._attitude(feet)
        vz_prev = self._vz
        airborne, contacts = self._vertical(gaps, c, dt_s)
        h = self.height_mm

        up, fwd, left = self.basis = self._basis()
        fx, fy, fz = fwd
        lx, ly, lz = left
        horiz = [(x * fx + y * fy + z * fz, x * lx + y * ly + z * lz) for x, y, z in feet]

        vx0, vy0 = self._vx, self._vy
        tx, ty, tw = self._planar_velocity(horiz, contacts, airborne, vz_prev, dt_s, mu)
        self._vx, self._vy, self._wz = tx, ty, tw
        self._prev_h = [horiz[i] if contacts[i] else None for i in range(4)]
        self.joint_load_nm = self._joint_loads(leg_angles_rad, contacts, up)

        pitch = math.atan2(-up[0], up[2])  # nose-down positive: up tilts back in the body frame
        roll = math.atan2(up[1], up[2])  # right side down positive
        outside, fell = self._balance(horiz, contacts, airborne, fwd, left, pitch, roll, dt_s)
        if fell:
            return self._lying(feet, 0.0)
        acc = self._accelerometer(tx - vx0, ty - vy0, vz_prev, up, fwd, left, dt_s)
        self.last = BodyStep(feet, contacts, h, pitch, roll, (tx, ty), tw, acc, airborne, False,
                             outside)
        return self.last

    def _settle(self, feet) -> None:
        """After a reset or a get-up: the ground is the plane through the feet, the lowest on it."""
        ab = kinematics.plane_slopes(feet)
        self._a, self._b = ab if ab is not None else (0.0, 0.0)
        c = self._lowest_c(feet)
        self.height_mm = -c / math.sqrt(1 + self._a ** 2 + self._b ** 2)
        self._settled = True

    def _attitude(self, feet):
        """Fit the ground plane to the feet that bear the body; returns each foot's gap above the
        plane (along the body's z, mm) and the smallest gap."""
        a, b = self._a, self._b
        gaps = [z - a * x - b * y for x, y, z in feet]
        c = min(gaps)
        cand = self._attitude_feet(feet, gaps, c)
        if len(cand) >= 2:
            self._fit_attitude(feet, cand)
            a, b = self._a, self._b
            gaps = [z - a * x - b * y for x, y, z in feet]
            c = min(gaps)
        return gaps, c

    def _attitude_feet(self, feet, gaps, c):
        """Indices of the feet that set the attitude: those pressed onto the ground, or the ones
        the body tips onto when they cannot carry it."""
        p = self.params
        # only feet pressed onto the ground set the attitude; a foot lifting off (still inside the
        # contact band) must leave the ground, not tilt the body after it
        fit = p.attitude_band_mm
        cand = [i for i in range(4) if gaps[i] - c <= fit]
        # tipping (quasi-static): one foot cannot carry the body, and two carry it only while
        # the mass centre stays near their line -- otherwise the body tips onto the next-lowest
        # foot.  Sustained loss of support is still caught by the fall timer (:meth:`_balance`).
        if len(cand) < 3:
            order = sorted(range(4), key=gaps.__getitem__)
            if len(cand) == 1:
                cand = order[:2]
            if len(cand) == 2:
                (x1, y1, _), (x2, y2, _) = feet[cand[0]], feet[cand[1]]
                cx, cy, _ = shape.COM_BODY_MM
                if _outside_distance((cx, cy), [(x1, y1), (x2, y2)]) > p.stability_margin_mm:
                    cand = order[:3]
        return cand

    def _vertical(self, gaps, c, dt_s: float):
        """Height and vertical speed: kinematic support, or ballistic when the legs pull away
        faster than gravity.  Returns (airborne, the feet in contact)."""
        # Feet push on the floor but cannot pull on it, so the body never sinks faster than free
        # fall: when the stance legs retract faster than that (a trot's lift-off under servo lag)
        # the feet unload at once and the body falls onto whichever feet come down next, keeping
        # its forward momentum (a retracting pair must not drag it down, nor brake it).
        a, b = self._a, self._b
        h_kin = -c / math.sqrt(1.0 + a * a + b * b)
        band = self.params.contact_band_mm
        vz_prev = self._vz
        h_free = self.height_mm + vz_prev * dt_s - 0.5 * spec.GRAVITY_MM_S2 * dt_s * dt_s
        if h_free > h_kin:
            airborne = True
            h = h_free
            self._vz = vz_prev - spec.GRAVITY_MM_S2 * dt_s
            contacts = (False, False, False, False)
        else:
            airborne = False
            h = h_kin
            self._vz = (h_kin - self.height_mm) / dt_s
            contacts = (gaps[0] - c <= band, gaps[1] - c <= band, gaps[2] - c <= band,
                        gaps[3] - c <= band)
        self.height_mm = h
        return airborne, contacts

    def _planar_velocity(self, horiz, contacts, airborne: bool, vz_prev: float, dt_s: float, mu: float):
        """This step's planar velocity and yaw rate (robot frame) from the stance feet that stayed
        down over the step, as far as traction allows; in the air (or with no such foot) the
        body coasts."""
        p = self.params
        vx0, vy0, wz0 = self._vx, self._vy, self._wz
        prev = self._prev_h
        stance = [] if prev is None else [i for i in range(4) if contacts[i] and prev[i] is not None]
        if airborne or not stance:
            damp = math.exp(-p.air_damping_per_s * dt_s)
            return vx0 * damp, vy0 * damp, wz0 * damp
        dx, dy, dth, resid = self._rigid_fit([horiz[i] for i in stance], [prev[i] for i in stance])
        if len(stance) == 1:
            traction = p.single_foot_traction
            dth = 0.0
        else:
            # the pads' shear give before they slide is mu N / k: grippier carpet absorbs
            # more disagreement between the stance feet
            traction = 1.0 / (1.0 + (resid * p.mu / (p.slip_residual_mm * mu)) ** 2)
        inv = traction / dt_s
        keep = 1.0 - traction
        ddx = dx * inv + keep * vx0 - vx0
        ddy = dy * inv + keep * vy0 - vy0
        dw = dth * inv + keep * wz0 - wz0
        ddx, ddy, dw = self._friction_cap(ddx, ddy, dw, vz_prev, dt_s, mu)
        return vx0 + ddx, vy0 + ddy, wz0 + dw

    def _friction_cap(self, ddx: float, ddy: float, dw: float, vz_prev: float, dt_s: float, mu: float):
        """The velocity changes (mm/s, rad/s) the feet's friction can deliver this step."""
        # Coulomb: the feet's friction is mu times their normal load, and the load is what
        # the vertical motion needs, m (g + z''): an unloading body (sinking as the legs
        # retract) has little traction, a landing (an upward velocity jump) has more -- the
        # friction impulse is at most mu times the normal impulse.
        load_g = max(0.0, 1.0 + (self._vz - vz_prev) / (dt_s * spec.GRAVITY_MM_S2))
        amax = mu * spec.GRAVITY_MM_S2 * load_g * dt_s
        dv = math.hypot(ddx, ddy)
        if dv > amax:
            ddx, ddy = ddx * amax / dv, ddy * amax / dv
        # yaw acceleration cap: the same traction at a 100 mm lever (half the stance width)
        wmax = amax / 100.0
        dw = wmax if dw > wmax else (-wmax if dw < -wmax else dw)
        return ddx, ddy, dw

    def _balance(self, horiz, contacts, airborne: bool, fwd, left, pitch: float, roll: float, dt_s: float):
        """The centre of mass projected along gravity against the support polygon: returns its
        distance outside (mm, 0 inside) and whether the body fell this step (then it lies)."""
        p = self.params
        fx, fy, fz = fwd
        lx, ly, lz = left
        cx, cy, cz = shape.COM_BODY_MM
        com_h = (cx * fx + cy * fy + cz * fz, cx * lx + cy * ly + cz * lz)
        support = [horiz[i] for i in _CCW if contacts[i]]
        outside = 0.0 if airborne else _outside_distance(com_h, support)
        if outside > p.stability_margin_mm:
            self._unstable_s += dt_s
        else:
            self._unstable_s = 0.0
        if self._unstable_s > p.fall_after_s or max(abs(pitch), abs(roll)) > p.max_tilt_rad:
            side = com_h[1] - sum(q[1] for q in support) / len(support) if support else roll
            self._fall(side)
            return outside, True
        return outside, False

    def _accelerometer(self, dvx: float, dvy: float, vz_prev: float, up, fwd, left, dt_s: float):
        """Specific force (acceleration minus gravity) in the body frame, m/s^2, from this step's
        planar velocity change (mm/s) and the vertical speed before it."""
        fx, fy, fz = fwd
        lx, ly, lz = left
        ax = dvx / dt_s
        ay = dvy / dt_s
        az = (self._vz - vz_prev) / dt_s + spec.GRAVITY_MM_S2
        return ((ax * fx + ay * lx + az * up[0]) * 1e-3, (ax * fy + ay * ly + az * up[1]) * 1e-3,
                (ax * fz + ay * lz + az * up[2]) * 1e-3)

    @staticmethod
    def _joint_loads(q, contacts, up):
        """Quasi-static leg-joint load torques (N m, positive towards larger angles): each contact
        foot carries an equal share F of the body's weight, pushing straight up, and the torque
        on joint j is F times the upward component of d(foot)/d(q_j) -- the horizontal lever arm
        from the joint's axis to the foot, with its sign (virtual work, tau = J^T F)."""
        n = contacts[0] + contacts[1] + contacts[2] + contacts[3]
        if n == 0:
            return _NO_LOAD
        f = _WEIGHT_N / n * 1e-3  # N per mm of lever -> N m
        nx, ny, nz = up
        L1 = spec.UPPER_LEG_MM
        out = [0.0] * spec.LEG_JOINT_COUNT
        for i in range(4):
            if not contacts[i]:
                continue
            sx, sy, pf, pd = _LEGS[i]
            r, ab, k = float(q[3 * i]), float(q[3 * i + 1]), float(q[3 * i + 2])
            sr, cr = math.sin(r), math.cos(r)
            st, ct = math.sin(r + k), math.cos(r + k)
            sa, ca = math.sin(ab), math.cos(ab)
            z = -L1 * cr + pf * st - pd * ct          # foot in the leg plane (see kinematics)
            du_k = -pf * st + pd * ct                 # d u / d knee
            dz_k = pf * ct + pd * st                  # d z / d knee
            du_r, dz_r = du_k + L1 * cr, dz_k + L1 * sr
            # body-frame foot = (hx + sx u, hy - sy z sin(ab), z cos(ab)); its upward derivative
            out[3 * i] = f * (nx * sx * du_r - ny * sy * dz_r * sa + nz * dz_r * ca)
            out[3 * i + 1] = f * (-ny * sy * z * ca - nz * z * sa)
            out[3 * i + 2] = f * (nx * sx * du_k - ny * sy * dz_k * sa + nz * dz_k * ca)
        return out

    @staticmethod
    def _rigid_fit(cur, prev):
        """Body motion (dx, dy, dtheta) in the old robot frame that keeps the feet fixed on the
        ground, and the fit's rms residual (mm).  Feet move cur <- prev in the body frame; the
        body moves by the transform taking cur onto prev."""
        n = len(cur)
        cxc = sum(q[0] for q in cur) / n
        cyc = sum(q[1] for q in cur) / n
        cxp = sum(q[0] for q in prev) / n
        cyp = sum(q[1] for q in prev) / n
        if n == 1:
            return cxp - cxc, cyp - cyc, 0.0, 0.0
        s_dot = s_cross = 0.0
        for (ux, uy), (vx, vy) in zip(cur, prev):
            ux, uy, vx, vy = ux - cxc, uy - cyc, vx - cxp, vy - cyp
            s_dot += ux * vx + uy * vy
            s_cross += ux * vy - uy * vx
        th = math.atan2(s_cross, s_dot)
        cth, sth = math.cos(th), math.sin(th)
        dx = cxp - (cth * cxc - sth * cyc)
        dy = cyp - (sth * cxc + cth * cyc)
        r2 = 0.0
        for (ux, uy), (vx, vy) in zip(cur, prev):
            ex = cth * ux - sth * uy + dx - vx
            ey = sth * ux + cth * uy + dy - vy
            r2 += ex * ex + ey * ey
        return dx, dy, th, math.sqrt(r2 / n)

    def _fall(self, side: float) -> None:
        self.fallen = True
        self.falls += 1
        self._fallen_s = 0.0
        self._fall_side = 1.0 if side >= 0 else -1.0
        self._vx = self._vy = self._wz = self._vz = 0.0
        self._unstable_s = 0.0
        self.joint_load_nm = _NO_LOAD

    def _lying(self, feet, dt_s: float) -> BodyStep:
        """The robot on its side: no contacts, no motion, gravity along the body's y axis."""
        self._fallen_s += dt_s
        if self._fallen_s >= self.params.get_up_after_s:
            # scripted get-up: it stands back on its feet where it lies
            self.fallen = False
            self._settled = False
            self._prev_h = None
        g = spec.GRAVITY_M_S2
        lying_on = self._fall_side  # +1: fell to its left, the left side is down
        roll = -lying_on * math.pi / 2
        self.last = BodyStep(feet, (False, False, False, False),
                             shape.TORSO_HALF_WIDTH_MM, 0.0, roll, (0.0, 0.0), 0.0,
                             (0.0, -lying_on * g, 0.0), False, True, 0.0)
        return self.last


#: The body model the world steps: compiled unless ``ERS7_COMPILED=0`` (:mod:`ers7.compiled`).
BodyModel = CompiledBodyModel if compiled.ENABLED else InterpretedBodyModel
