"""The ERS-7's body on flat ground: feet from the true joint angles, support, attitude, locomotion.

Each physics step :meth:`BodyModel.step` takes the servos' *true* leg angles and

1. runs the leg forward kinematics (:func:`ers7.kinematics_kernel.feet_into`, which
   :func:`ers7.kinematics.foot_positions_list` calls too);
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

One implementation: the arithmetic is :func:`fieldsim.body_kernel.step`, compiled by numba, or
run as plain Python under ``ERS7_COMPILED=0`` (:mod:`ers7.compiled`) with the same bits; a
recorded digest in ``tests/fieldsim/test_body_kernel.py`` holds both to the model's trajectory.
Modelling assumptions are stated in :class:`BodyParams` and ``docs/field.md``.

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

from ers7 import kinematics_kernel as _kk
from ers7 import spec
from ers7.kinematics import head_point, head_pose  # noqa: F401 -- the world and camera use them from here
from ers7.validation import check_fields

from . import body_kernel
from .tolerances import BodyTolerances

_TILT1_AXIS_MM = tuple(float(v) for v in spec.NECK_TILT1_AXIS_MM)


def true_head_pose(tilt1_rad: float, pan_rad: float, tilt2_rad: float, neck_length_mm: float):
    """:func:`ers7.kinematics.head_pose` on a robot whose neck is ``neck_length_mm`` long (its
    true one, :attr:`fieldsim.tolerances.BodyTolerances.neck_length_mm`); the same bits as
    ``head_pose`` at the nominal length."""
    o, x_ax, y_ax, z_ax = _kk.head_pose(tilt1_rad, pan_rad, tilt2_rad, neck_length_mm, *_TILT1_AXIS_MM)
    return o, (x_ax, y_ax, z_ax)

_NO_LOAD = (0.0,) * spec.LEG_JOINT_COUNT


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


class BodyModel:
    """The body's state on flat ground, advanced once per physics step from the true leg angles.

    State: ground plane in the body frame (slopes), height and vertical speed, planar velocity
    and yaw rate (robot frame), the stance feet of the last step, fall timers -- a float vector
    that :func:`fieldsim.body_kernel.step` advances (the model's arithmetic, compiled unless
    ``ERS7_COMPILED=0``; this class is its Python face).  ``tolerances``
    (:class:`fieldsim.tolerances.BodyTolerances`) gives the robot's true lower legs (None:
    nominal).  The pose in the field (x, y, heading) is *not* kept here: the field world
    integrates the velocities in pymunk, where walls can stop the body.
    """

    def __init__(self, params: BodyParams = BodyParams(), tolerances: BodyTolerances | None = None) -> None:
        self.params = params
        body_kernel.warm()  # compiled or loaded once a process, its time recorded
        k = body_kernel
        cst = k.constants()
        # the robot's true legs (fieldsim.tolerances): the body stands and walks on them, while the
        # runtime's kinematics use the nominal ones
        self._cst = k.vector(cst if tolerances is None else tolerances.leg_constants(cst))
        self._pp = k.vector(np.array([float(getattr(params, n)) for n in k.PARAM_NAMES]))
        self._out = k.vector(np.zeros(k.N_OUT))
        self._st = k.vector(k.new_state())
        self.reset()

    def reset(self) -> None:
        """Forget motion and support: the next step settles the body on its feet."""
        falls = self._st[body_kernel.FALLS]
        self._st[:] = body_kernel.new_state().tolist()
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
        s = body_kernel.floats(self._st)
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
        o, k = body_kernel.floats(self._out), body_kernel
        self.joint_load_nm = o[k.OUT_LOADS:k.OUT_LOADS + spec.LEG_JOINT_COUNT]
        f, c, v, a = k.OUT_FEET, k.OUT_CONTACTS, k.OUT_VELOCITY, k.OUT_ACCEL
        self.last = BodyStep([o[f:f + 3], o[f + 3:f + 6], o[f + 6:f + 9], o[f + 9:f + 12]],
                             (o[c] != 0.0, o[c + 1] != 0.0, o[c + 2] != 0.0, o[c + 3] != 0.0),
                             o[k.OUT_HEIGHT], o[k.OUT_PITCH], o[k.OUT_ROLL], (o[v], o[v + 1]), o[k.OUT_YAW_RATE],
                             (o[a], o[a + 1], o[a + 2]), o[k.OUT_AIRBORNE] != 0.0, o[k.OUT_FALLEN] != 0.0,
                             o[k.OUT_COM_OUTSIDE])
        return self.last
