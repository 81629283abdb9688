"""The Kohl & Stone half-elliptical trot (seed 002 section II): parameters, gait files, foot loci.

Twelve parameters define the gait (:class:`GaitParams`, mm / s / fraction).  Our geometric
reading of the paper's terse list, with the places we interpret marked (see ``docs/gait.md``):

* The **ground frame** has its origin on the ground under the body centre, X forward along the
  ground, Y left, Z up.  ``front_height_mm`` / ``rear_height_mm`` are the heights of the front
  (shoulder) and rear (hip) J1 axes above the plane of the foot pad centres; they set the body
  pitch, sin(pitch) = (rear - front) / 130 mm (nose down positive).
* Each foot has a **locus**: a half ellipse standing on a flat bottom of length
  ``locus_length_mm``.  Its centre sits ``*_locus_y_mm`` ahead of the J1 axis's ground projection
  and ``*_locus_x_mm`` outward of it.  *Interpretation:* the paper's "x" is sideways and "y" is
  fore-aft, because the other reading puts the Fig 7 hind feet 28 mm inside the hips, beyond the
  abductor's -10 degree limit, whereas this one gives front feet ahead of the shoulders and hind
  feet behind the hips, the usual Aibo stance.  ``*_locus_height_mm`` is the ellipse's height.
* One cycle takes ``locus_time_s``; a foot spends ``ground_fraction`` of it on the flat bottom,
  moving back at constant speed, and the rest in the air along the half ellipse.  Diagonal pairs
  (lf+rh, rf+lh) are in phase, the pairs half a cycle apart.  Hence the no-slip speed
  ``locus_length / (locus_time * ground_fraction)`` (:func:`expected_speed_mm_s`).
* ``skew_multiplier`` (*interpretation:* mm of sideways stroke per degree of requested heading)
  skews all four loci in the ground plane: front strokes sideways one way, hind the other, by
  ``skew_multiplier * turn_deg`` -- "the product of the angle at which the Aibo wishes to move and
  this skew multiplier".  The paper gives it in cm (Fig 7: 0.035); we store mm (0.35).

>>> p = GaitParams.kohl_stone_initial()
>>> round(expected_speed_mm_s(p))
139
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Iterable, Mapping

from ers7 import spec
from ers7.errors import ConfigError

GAITS_DIR = Path(__file__).with_name("gaits")
#: the shipped gaits' names (``GAITS_DIR/<name>.toml``), the one home of these strings:
#: seed 002 Fig 7's initial and learned policies, and the three steerable L1 gaits of issue 11
FIG7_INITIAL = "kohl_stone_initial"
FIG7_LEARNED = "kohl_stone_learned"
L1_GAITS = ("l1_a", "l1_b", "l1_c")


@dataclass(frozen=True)
class ParamBound:
    """Unit, policy bounds and the paper's perturbation step (Fig 7's epsilon, converted)."""

    unit: str
    lo: float
    hi: float
    epsilon: float


#: Policy bounds (ours: the paper gives none).  Each spans many epsilons around both Fig 7
#: policies and stays inside what the leg geometry can express; most of the box walks badly.
PARAM_BOUNDS: dict[str, ParamBound] = {
    "front_locus_height_mm": ParamBound("mm", 0.0, 80.0, 3.5),
    "front_locus_x_mm": ParamBound("mm", -30.0, 60.0, 3.5),
    "front_locus_y_mm": ParamBound("mm", -20.0, 100.0, 3.5),
    "rear_locus_height_mm": ParamBound("mm", 0.0, 90.0, 3.5),
    "rear_locus_x_mm": ParamBound("mm", -30.0, 60.0, 3.5),
    "rear_locus_y_mm": ParamBound("mm", -90.0, 30.0, 3.5),
    "locus_length_mm": ParamBound("mm", 0.0, 120.0, 3.5),
    "skew_multiplier": ParamBound("mm/deg", -3.5, 3.5, 1.75),
    # Shoulder/hip heights: up to the straight leg's reach (146 mm front, 149 mm hind).
    "front_height_mm": ParamBound("mm", 40.0, 145.0, 3.5),
    "rear_height_mm": ParamBound("mm", 40.0, 148.0, 3.5),
    "locus_time_s": ParamBound("s", 0.2, 2.0, 0.016),
    # Open at both ends in practice: a foot must spend some time on the ground and in the air.
    "ground_fraction": ParamBound("fraction", 0.1, 0.9, 0.05),
}

#: The 12 parameter names in the paper's order (the order of a policy vector).
GAIT_PARAM_NAMES: tuple[str, ...] = tuple(PARAM_BOUNDS)


@dataclass(frozen=True)
class GaitParams:
    """One gait: the seed 002 parameters in mm, s and fractions; validated against the bounds.

    Raises :class:`ers7.errors.ConfigError` (a ``ValueError``) naming the parameter, its value and
    the bound it breaks.
    """

    front_locus_height_mm: float
    front_locus_x_mm: float
    front_locus_y_mm: float
    rear_locus_height_mm: float
    rear_locus_x_mm: float
    rear_locus_y_mm: float
    locus_length_mm: float
    skew_multiplier: float
    front_height_mm: float
    rear_height_mm: float
    locus_time_s: float
    ground_fraction: float

    def __post_init__(self) -> None:
        for name in GAIT_PARAM_NAMES:
            check_param(name, getattr(self, name))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], where: str = "gait") -> "GaitParams":
        """Build from ``{name: value}``; refuses missing, unknown and non-numeric entries."""
        unknown = sorted(set(values) - set(GAIT_PARAM_NAMES))
        if unknown:
            raise ConfigError(f"{where}: unknown parameter(s) {', '.join(unknown)}; "
                              f"valid: {', '.join(GAIT_PARAM_NAMES)}")
        missing = [n for n in GAIT_PARAM_NAMES if n not in values]
        if missing:
            raise ConfigError(f"{where}: missing parameter(s) {', '.join(missing)}")
        kw = {}
        for name in GAIT_PARAM_NAMES:
            v = values[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"{where}: {name} = {v!r} is not a number "
                                  f"({PARAM_BOUNDS[name].unit})")
            kw[name] = float(v)
        try:
            return cls(**kw)
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}") from None

    @classmethod
    def from_vector(cls, vector) -> "GaitParams":
        """Build from 12 numbers in :data:`GAIT_PARAM_NAMES` order (a policy vector)."""
        values = [float(v) for v in vector]
        if len(values) != len(GAIT_PARAM_NAMES):
            raise ValueError(f"expected {len(GAIT_PARAM_NAMES)} gait parameters, got {len(values)}")
        return cls(**dict(zip(GAIT_PARAM_NAMES, values)))

    def as_vector(self) -> tuple[float, ...]:
        """The 12 values in :data:`GAIT_PARAM_NAMES` order."""
        return tuple(getattr(self, n) for n in GAIT_PARAM_NAMES)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def kohl_stone_initial(cls) -> "GaitParams":
        """Seed 002 Fig 7's initial policy (from the shipped gait file)."""
        return load_gait(GAITS_DIR / f"{FIG7_INITIAL}.toml")

    @classmethod
    def kohl_stone_learned(cls) -> "GaitParams":
        """Seed 002 Fig 7's best learned policy, 291 mm/s on the ERS-210 (shipped gait file)."""
        return load_gait(GAITS_DIR / f"{FIG7_LEARNED}.toml")


def check_param(name: str, value: float) -> None:
    """Raise ``ConfigError`` unless ``value`` is a finite number inside ``name``'s bounds."""
    b = PARAM_BOUNDS.get(name)
    if b is None:
        raise ConfigError(f"unknown gait parameter {name!r}; valid: {', '.join(GAIT_PARAM_NAMES)}")
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ConfigError(f"gait parameter {name} = {value!r} is not a finite number ({b.unit})")
    if value < b.lo:
        raise ConfigError(f"gait parameter {name} = {value} {b.unit} is below its lower bound "
                          f"{b.lo} (bounds [{b.lo}, {b.hi}])")
    if value > b.hi:
        raise ConfigError(f"gait parameter {name} = {value} {b.unit} is above its upper bound "
                          f"{b.hi} (bounds [{b.lo}, {b.hi}])")


#: Keys a gait file may carry besides the ``[gait]`` table (documentation only).
_FILE_META_KEYS = frozenset({"name", "description", "source", "units"})


def gait_file_text(gait: GaitParams, *, name: str, source: str = "", description: str = "",
                   comments: Iterable[str] = ()) -> str:
    """A gait file that :func:`load_gait` reads back to an equal ``GaitParams``: ``comments`` as
    ``#`` lines, the metadata keys, then the ``[gait]`` table (each float as its shortest repr,
    which reads back as the same float)."""
    def text(v: str) -> str:
        return json.dumps(v)  # a TOML basic string: JSON's escapes are TOML's

    out = [f"# {c}".rstrip() for c in comments]
    out.append(f"name = {text(name)}")
    if source:
        out.append(f"source = {text(source)}")
    if description:
        out.append(f"description = {text(description)}")
    out += ['units = "mm, mm/deg (skew_multiplier), s, fraction"', "", "[gait]"]
    out += [f"{k} = {float(v)!r}" for k, v in gait.as_dict().items()]
    return "\n".join(out) + "\n"


def load_gait(path: str | Path) -> GaitParams:
    """Read a gait TOML file: metadata keys plus a ``[gait]`` table with exactly the 12 parameters.

    Raises ``ConfigError`` naming the file and the parameter for an unreadable file, bad TOML, a
    missing / unknown / non-numeric parameter, or a value outside :data:`PARAM_BOUNDS`.
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise ConfigError(f"gait file {path}: cannot read it ({e.strerror or e})") from e
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"gait file {path}: invalid TOML ({e})") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"gait file {path}: byte offset {e.start} is not UTF-8 (TOML files are UTF-8)") from None
    extra = sorted(set(doc) - _FILE_META_KEYS - {"gait"})
    if extra:
        raise ConfigError(f"gait file {path}: unknown key(s) {', '.join(extra)}; expected a [gait] "
                          f"table and optionally {', '.join(sorted(_FILE_META_KEYS))}")
    table = doc.get("gait")
    if not isinstance(table, dict):
        raise ConfigError(f"gait file {path}: missing the [gait] table of the 12 parameters")
    return GaitParams.from_mapping(table, where=f"gait file {path}")


def expected_speed_mm_s(params: GaitParams) -> float:
    """No-slip forward speed of the straight trot, mm/s: locus length / (time x ground fraction).

    A stance foot moves back ``locus_length_mm`` in ``locus_time_s * ground_fraction`` seconds;
    with no slip the body moves forward at that foot speed.  Servo lag, slip and body motion make
    the real speed differ.
    """
    return params.locus_length_mm / (params.locus_time_s * params.ground_fraction)


# --- the locus ---------------------------------------------------------------------------

#: Per leg (spec.LEGS order): fore/aft sign, left/right sign, diagonal-pair phase offset.
LEG_X_SIGN = (1.0, 1.0, -1.0, -1.0)
LEG_Y_SIGN = (1.0, -1.0, 1.0, -1.0)
LEG_PHASE = (0.0, 0.5, 0.5, 0.0)  # lf+rh in phase, rf+lh half a cycle later


def locus_point(leg_phase: float, ground_fraction: float, cx: float, cy: float,
                sx: float, sy: float, lift_mm: float) -> tuple[float, float, float]:
    """Foot position (X, Y, Z) in the ground frame, mm, at ``leg_phase`` in [0, 1) of its cycle.

    The locus is centred at (cx, cy) with stroke (sx, sy): touch down at centre + stroke/2, slide
    to centre - stroke/2 at constant speed during the first ``ground_fraction`` of the cycle, then
    return through the air on a half ellipse of height ``lift_mm`` over the stroke.
    """
    if leg_phase < ground_fraction:
        s = leg_phase / ground_fraction
        k = 0.5 - s                              # +1/2 at touch-down, -1/2 at lift-off
        return cx + k * sx, cy + k * sy, 0.0
    a = math.pi * (leg_phase - ground_fraction) / (1.0 - ground_fraction)
    k = -0.5 * math.cos(a)                       # -1/2 at lift-off to +1/2 at touch-down
    return cx + k * sx, cy + k * sy, lift_mm * math.sin(a)


def body_pitch(front_height_mm: float, rear_height_mm: float) -> tuple[float, float, float]:
    """(sin, cos) of the body pitch (nose down positive) and the body-centre height, mm."""
    s = (rear_height_mm - front_height_mm) / (2.0 * spec.HIP_X_MM)
    return s, math.sqrt(1.0 - s * s), 0.5 * (front_height_mm + rear_height_mm)


def locus_centres_mm(params: GaitParams) -> list[tuple[float, float]]:
    """Ground-frame (X, Y) locus centres of the four feet (spec.LEGS order), mm."""
    s, c, _ = body_pitch(params.front_height_mm, params.rear_height_mm)
    out = []
    for i in range(4):
        front = LEG_X_SIGN[i] > 0
        fwd = params.front_locus_y_mm if front else params.rear_locus_y_mm
        side = params.front_locus_x_mm if front else params.rear_locus_x_mm
        # J1 axis projected onto the ground: the pitched body shortens its fore-aft offset.
        out.append((LEG_X_SIGN[i] * spec.HIP_X_MM * c + fwd,
                    LEG_Y_SIGN[i] * (spec.HIP_Y_MM + side)))
    return out


def ground_to_body(X: float, Y: float, Z: float, sin_p: float, cos_p: float,
                   centre_height_mm: float) -> tuple[float, float, float]:
    """A ground-frame point (mm) in the pitched body frame (x forward, y left, z up)."""
    dz = Z - centre_height_mm
    return X * cos_p - dz * sin_p, Y, X * sin_p + dz * cos_p


def foot_targets_mm(params: GaitParams, cycle_phase: float, speed_fraction: float = 1.0,
                    turn_deg: float = 0.0) -> list[tuple[float, float, float]]:
    """Body-frame foot targets (mm, spec.LEGS order) of the steady trot at ``cycle_phase``.

    The reference, allocation-happy form of what :class:`runtime.motion.engine.MotionEngine` does
    each tick (the engine adds smoothing between requests).  ``speed_fraction`` scales the stroke
    (negative walks backward); ``turn_deg`` is the heading the robot wishes to move at, which
    skews the loci by ``skew_multiplier * turn_deg`` mm (front and hind feet opposite ways).
    """
    s, c, h = body_pitch(params.front_height_mm, params.rear_height_mm)
    skew = params.skew_multiplier * turn_deg
    out = []
    for i, (cx, cy) in enumerate(locus_centres_mm(params)):
        lift = params.front_locus_height_mm if LEG_X_SIGN[i] > 0 else params.rear_locus_height_mm
        ph = (cycle_phase + LEG_PHASE[i]) % 1.0
        X, Y, Z = locus_point(ph, params.ground_fraction, cx, cy,
                              speed_fraction * params.locus_length_mm, LEG_X_SIGN[i] * skew, lift)
        out.append(ground_to_body(X, Y, Z, s, c, h))
    return out
