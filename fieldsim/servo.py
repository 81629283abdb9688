"""The ERS-7's 15 PID servos as one vectorised model: limits, speed caps, first-order lag, noise.

The per-step loops over the joints are :mod:`fieldsim.servo_kernel`'s (compiled, or plain Python
under ``ERS7_COMPILED=0``, with the same bits).

Each servo follows its setpoint with a first-order lag (time constant ``lag_s``), never faster
than Sony's recommended maximum speed for that joint, inside the joint's software limits.  A
command outside the limits is clamped and raises that joint's fault bit (it stays up while the
commands stay outside).  The world may block a joint (a ball under the chin stops the head-tilt
servo short of its command); a blocked or speed-capped joint raises its saturated bit.  The
measured angle carries Gaussian sensor noise from the generator passed in, and the joint
sensor's fixed offset of the robot as built (``sensor_offset_rad``, :mod:`fieldsim.tolerances`):
the servo closes its loop on its sensor, so a joint settles at its command less the offset, the
reading shows the command, and the true angle is the reading less the offset.

Modelling assumptions (no public source gives the ERS-7's servo dynamics): ``lag_s`` = 24 ms
(three motion frames; the seeds note real loci lag and deviate from commands), measurement noise
0.3 mrad (the position sensors resolve well under a milliradian).  An optional tracking
disturbance (``tracking_noise_rad``, off by default) moves the true joints a little off their
commands, slowly varying; the landscape benchmark turns it on for stride-to-stride variation.

Load and supply (:meth:`ServoBank.set_load`): a DC servo's top speed falls linearly with the
torque it delivers and rises with its supply voltage, ``w_max = w0 * min(1, V / V_ref - tau /
tau_stall)`` (the motor's torque-speed line, whose slope does not depend on V; ``tau`` the
torque the motor must deliver in the direction of motion, so a joint moving with its load is
not slowed), never below 0.  ``w0`` is Sony's recommended maximum, kept as a ceiling (the
software limit); ``V_ref`` = 7.4 V, the pack's nominal voltage, is where the unloaded motor just
reaches it.  ``tau_stall`` (``stall_torque_nm``, 0.85 N m, every joint) is an assumption -- no
public source gives the ERS-7's servo torque; with it a stance leg carrying half of the 1.6 kg
body at a 60 mm lever, on a nominal pack, runs at ~45 % of ``w0``.  The world sets the loads
every physics step (the stance legs carry the body); a bank whose loads are never set runs at
``w0``, as before.

>>> import numpy as np
>>> bank = ServoBank(np.random.default_rng(0))
>>> bank.command(np.zeros(15))
>>> bank.step(0.008)
>>> bank.measured_rad().shape
(15,)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import compress

import numpy as np

from ers7 import spec
from ers7.validation import check_fields

from . import servo_kernel

#: bit i of a joint mask's bus field, per joint (:meth:`ServoBank.bits`)
_BIT_WEIGHTS = tuple(1 << i for i in range(spec.JOINT_COUNT))

try:  # np.clip's own ufunc: the np.clip wrapper costs ~1.7 us a call, four calls a tick
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover -- numpy < 2
    _clip = np.clip


@dataclass(frozen=True)
class ServoParams:
    """Servo dynamics shared by all joints (seconds, radians); raises ``ConfigError`` for a bad value."""

    lag_s: float = 0.024
    noise_rad: float = 0.0003
    #: Tracking disturbance (off by default): gear backlash and a load-dependent PID error make a
    #: real joint settle a little off its command, differently from one stride to the next.
    #: Modelled as a slowly varying offset of the setpoint each joint follows -- an AR(1) process
    #: per joint with this standard deviation and correlation time.
    tracking_noise_rad: float = 0.0
    tracking_corr_s: float = 0.1
    #: Torque at which a joint stalls at the reference supply (N m); the top speed falls
    #: linearly to 0 there.  Assumption (no public figure); see the module doc.
    stall_torque_nm: float = 0.85
    #: Supply at which the unloaded motor just reaches Sony's recommended maximum (the pack's
    #: nominal 7.4 V; a full pack gives loaded joints ~13 % more headroom, an empty one ~5 % less).
    reference_mv: float = 7400.0

    def __post_init__(self) -> None:
        check_fields(self, ("lag_s", "tracking_corr_s", "stall_torque_nm", "reference_mv"), lo=0.0,
                     lo_open=True)
        check_fields(self, ("noise_rad", "tracking_noise_rad"), lo=0.0)


class ServoBank:
    """All 15 joints in :data:`ers7.spec.JOINT_NAMES` order; the per-step loops are
    :mod:`fieldsim.servo_kernel`'s."""

    def __init__(self, rng: np.random.Generator, params: ServoParams = ServoParams(),
                 initial_rad=None, sensor_offset_rad=None) -> None:
        self._rng = rng
        self.params = params
        self.min_rad = np.array(spec.JOINT_MIN_RAD)
        self.max_rad = np.array(spec.JOINT_MAX_RAD)
        self.max_speed_rad_s = np.array(spec.JOINT_MAX_SPEED_RAD_S)
        #: Each joint sensor's reading less the true angle (rad; zeros: exact sensors).
        self.sensor_offset_rad = np.zeros(spec.JOINT_COUNT)
        self._offset = False  # any offset: the step's goal and the readings shift by it
        if sensor_offset_rad is not None:
            off = np.asarray(sensor_offset_rad, dtype=float)
            if off.shape != (spec.JOINT_COUNT,) or not np.all(np.isfinite(off)):
                raise ValueError(f"expected {spec.JOINT_COUNT} finite sensor offsets in rad, got {sensor_offset_rad!r}")
            self.sensor_offset_rad = off.copy()
            self._offset = bool(np.any(off != 0))
        start = np.zeros(spec.JOINT_COUNT) if initial_rad is None else np.asarray(initial_rad, float)
        # the start pose is a reading (the runtime's pose); the joint stands at it less the offset
        self.angle_rad = np.clip(start - self.sensor_offset_rad if self._offset else start, self.min_rad,
                                 self.max_rad)
        self.setpoint_rad = np.clip(start, self.min_rad, self.max_rad)
        self.velocity_rad_s = np.zeros(spec.JOINT_COUNT)
        self.fault = np.zeros(spec.JOINT_COUNT, dtype=bool)
        self.saturated = np.zeros(spec.JOINT_COUNT, dtype=bool)
        self.clamped_commands = 0  # commands (per joint) clamped since start
        self._block_lo = np.full(spec.JOINT_COUNT, -np.inf)
        self._block_hi = np.full(spec.JOINT_COUNT, np.inf)
        self._blocking = False  # no finite block: the step's block clip would change nothing
        self._track_rad = np.zeros(spec.JOINT_COUNT)
        self._w0 = self.max_speed_rad_s.copy()
        # this step's top speeds per joint, towards larger and towards smaller angles
        self.speed_up_rad_s = self.max_speed_rad_s.copy()
        self.speed_down_rad_s = self.max_speed_rad_s.copy()
        self.load_nm = np.zeros(spec.JOINT_COUNT)
        self.supply_mv = params.reference_mv
        self._alpha_dt_s = self._alpha_lag_s = math.nan  # the cached lag factor's dt and lag (none yet)
        self._alpha = 0.0
        self._no_noise = np.zeros(spec.JOINT_COUNT)  # read_state's noise when the sensors have none

    def command(self, setpoint_rad) -> None:
        """Take new setpoints; out-of-limit values are clamped and flagged as faults."""
        sp = np.ascontiguousarray(setpoint_rad, dtype=np.float64)
        if sp.shape != (spec.JOINT_COUNT,):
            raise ValueError(f"expected {spec.JOINT_COUNT} setpoints, got shape {sp.shape}")
        # new arrays each command: a caller may hold the last ones
        clipped, self.fault = np.empty(spec.JOINT_COUNT), np.empty(spec.JOINT_COUNT, dtype=bool)
        self.clamped_commands += servo_kernel.command(sp, self.min_rad, self.max_rad, clipped, self.fault)
        self.setpoint_rad = clipped

    def block(self, joint: int, lo_rad: float = -np.inf, hi_rad: float = np.inf) -> None:
        """Stop a joint from moving outside [lo, hi] until :meth:`unblock` (a contact)."""
        self._block_lo[joint], self._block_hi[joint] = lo_rad, hi_rad
        self._blocking = self._any_block()

    def unblock(self, joint: int | None = None) -> None:
        if joint is None:
            self._block_lo[:], self._block_hi[:] = -np.inf, np.inf
        else:
            self._block_lo[joint], self._block_hi[joint] = -np.inf, np.inf
        self._blocking = self._any_block()

    def _any_block(self) -> bool:
        """Whether any joint has a finite block (only then does :meth:`step` clip to the blocks)."""
        return bool((self._block_lo > -np.inf).any() or (self._block_hi < np.inf).any())

    def set_load(self, torque_nm, supply_mv: float | None = None) -> None:
        """Set the external load on each joint and optionally the supply voltage (mV).

        ``torque_nm``: the torque (N m) the load applies to each of the first ``len(torque_nm)``
        joints in :data:`ers7.spec.JOINT_NAMES` order, positive towards larger angles; the rest
        are unloaded.  A joint moving against its load (the motor delivering power) has its top
        speed cut along the torque-speed line; moving with it (the motor braking) it keeps the
        supply's no-load speed.  Sets the top speeds of the following :meth:`step` calls (one
        kernel call: the world calls this every physics step).  Raises ``ValueError`` for more than 15
        torques or a supply that is not positive.
        """
        n = len(torque_nm)
        if n > spec.JOINT_COUNT:
            raise ValueError(f"expected at most {spec.JOINT_COUNT} joint torques, got {n}")
        if supply_mv is not None:
            if not supply_mv > 0:
                raise ValueError(f"servo supply_mv must be positive, got {supply_mv!r}")
            self.supply_mv = float(supply_mv)
        v = self.supply_mv / self.params.reference_mv
        inv = 1.0 / self.params.stall_torque_nm
        # reads only the first n torques; writes load_nm too
        servo_kernel.set_load(np.ascontiguousarray(torque_nm, dtype=np.float64), n, v, inv, self._w0,
                              self.speed_up_rad_s, self.speed_down_rad_s, self.load_nm)

    def step(self, dt_s: float) -> None:
        """Advance the servos by ``dt_s`` seconds (exact first-order response, then the caps)."""
        p = self.params
        if dt_s != self._alpha_dt_s or p.lag_s != self._alpha_lag_s:  # the physics dt never changes: exp once
            self._alpha_dt_s, self._alpha_lag_s = dt_s, p.lag_s
            # the C library's exp: numpy's differs from it in the last bit on AVX-512 CPUs
            self._alpha = 1.0 - math.exp(-dt_s / p.lag_s)
        alpha = self._alpha
        goal = self.setpoint_rad
        if self._offset:  # the loop closes on the sensor: the joint goes to the command less the offset
            goal = _clip(goal - self.sensor_offset_rad, self.min_rad, self.max_rad)
        if p.tracking_noise_rad > 0:
            rho = math.exp(-dt_s / p.tracking_corr_s)
            self._track_rad = (rho * self._track_rad + math.sqrt(1.0 - rho * rho)
                               * p.tracking_noise_rad * self._rng.standard_normal(spec.JOINT_COUNT))
            goal = _clip(goal + self._track_rad, self.min_rad, self.max_rad)
        new, self.velocity_rad_s = np.empty(spec.JOINT_COUNT), np.empty(spec.JOINT_COUNT)
        self.saturated = np.empty(spec.JOINT_COUNT, dtype=bool)
        # new arrays each step: a caller may hold the last angles
        servo_kernel.step(goal, self.angle_rad, self.speed_up_rad_s, self.speed_down_rad_s, self._block_lo,
                          self._block_hi, self._blocking, float(alpha), float(dt_s), new, self.velocity_rad_s,
                          self.saturated)
        self.angle_rad = new

    def measured_rad(self) -> np.ndarray:
        """What the joint position sensors read: the true angle plus the sensor's offset and noise."""
        angle = self.angle_rad + self.sensor_offset_rad if self._offset else self.angle_rad
        if self.params.noise_rad == 0:
            return angle.copy()
        return angle + self._rng.normal(0.0, self.params.noise_rad, spec.JOINT_COUNT)

    def read_state(self, row: np.ndarray, lo_rad: np.ndarray, hi_rad: np.ndarray) -> None:
        """Write one frame's ``JointState`` readings into ``row`` (a float row of the message's
        data signals; ``row[0]``, the tick, is the caller's): :meth:`measured_rad` clipped to
        [lo, hi] into ``row[1:16]`` (with the sensors' offsets), the fault and saturation bits (:meth:`bits`) into
        ``row[16]`` and ``row[17]``. One kernel call; the noise is drawn from the bank's generator
        exactly as :meth:`measured_rad` draws it."""
        noisy = self.params.noise_rad != 0
        noise = self._rng.normal(0.0, self.params.noise_rad, spec.JOINT_COUNT) if noisy else self._no_noise
        angle = self.angle_rad + self.sensor_offset_rad if self._offset else self.angle_rad
        servo_kernel.read_state(angle, noisy, noise, lo_rad, hi_rad, self.fault, self.saturated, row)

    @staticmethod
    def bits(mask: np.ndarray) -> int:
        """Pack a per-joint boolean mask into the bus's bit field (bit i = joint i)."""
        if isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (spec.JOINT_COUNT,):
            # the servos' own masks, twice a frame: the weights of the set bits, summed in plain
            # Python (a third of packbits' cost on 15 bits)
            return sum(compress(_BIT_WEIGHTS, mask.tolist()))
        return int.from_bytes(np.packbits(np.asarray(mask, dtype=bool), bitorder="little").tobytes(), "little")
