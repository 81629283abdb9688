"""How one ERS-7's camera departs from an ideal one: vignetting with its colour cast, sensor noise,
its colour response, the lighting of a run and the shading of the ball.

Every departure is sourced or a declared assumption with its range (``docs/sensing.md``, "The
camera (issue 28, item 1)"), and every one is multiplied by the unit's ``error_scale``
(:class:`fieldsim.unit.RobotUnit`): scale 0 is a clean camera (no vignette, no noise, the identity
colour response, uniform lighting, a flat ball), scale 1 the sourced magnitudes.

Sources: RU05 = rUNSWift's 2005 code (repo ``anorth/runswift-2005``); OPEN-R's image bands are Y,
Cr, Cb in that order (``OFbkImage.h``: band 1 = Cr, band 2 = Cb) and rUNSWift's ``uplane`` is
band 1, so rUNSWift's "U" is Cr, our **V**, and its "V" is Cb, our **U** (``rgb_to_yuv``: U = Cb).

>>> from fieldsim.unit import RobotUnit
>>> ColourResponse.sample(RobotUnit(0, error_scale=0.0)).is_identity
True
>>> noise = SensorNoise.sample(RobotUnit(2))
>>> all(0.8 <= s <= 4.9 for s in noise.sigma)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ers7.compiled import jit, warm_once
from ers7.validation import check_fields

# --- vignetting: rUNSWift's ring correction, inverted and fitted ---------------------------------
#: Per plane (Y, U = Cb, V = Cr): the image point (x, y px, pixel indices) the ring correction is
#: centred on (RU05 ``robot/vision/ring.h``: cyx 110, cvx 97 (its V = Cb), cux 105 (its U = Cr);
#: y = HEIGHT / 2 = 80, ``correctRing.java``).
VIGNETTE_CENTRE_PX = ((110.0, 80.0), (97.0, 80.0), (105.0, 80.0))
#: Y reads g(rho) = 1 + a rho^2 + b rho^4 of the centre's value, rho = distance / 100 px: a
#: least-squares fit, over every distance 0..136 px of the tables, of the raw value the ring
#: correction maps to a corrected 128 (``ring.h`` ``sliceY`` inverted); the fit is within 0.006
#: of the table everywhere (Y 128 reads 112 top-centre, 96 mid-edge, 78-79 in a corner). The
#: table bends a little with the level as well (up to ~8 levels at Y 224 in a corner): ignored,
#: a multiplicative falloff is what the lens does.
VIGNETTE_Y = (-0.18581, -0.01312)
#: Chroma (U = Cb, V = Cr) reads n(rho) + k(rho) (c - 128): compressed by k toward a neutral
#: point n that drifts toward blue. k: the least-squares slope of the inverted ``sliceV`` (Cb) and
#: ``sliceU`` (Cr) over corrected values 24..232, n: the raw value of a corrected 128, each then
#: fitted as 1 + a rho^2 + b rho^4 (k, within 0.006) and 128 + a rho^2 + b rho^4 (n, within 0.6
#: levels).  In a corner neutral grey reads U 147, V 129 and chroma keeps 36-42 % of its offset.
VIGNETTE_K = ((-0.26542, -0.02494), (-0.31679, -0.02893))
VIGNETTE_N = ((10.79606, 0.79413), (0.24507, 0.29045))


def vignette_maps(width_px: int, height_px: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel and plane, the affine map of the vignette at ``scale`` (0: none): a pixel of
    value c reads ``A c + B``.  Two (H, W, 3) float32 arrays."""
    yy, xx = np.mgrid[0:height_px, 0:width_px].astype(np.float64)
    A = np.empty((height_px, width_px, 3))
    B = np.empty((height_px, width_px, 3))
    for p, (cx, cy) in enumerate(VIGNETTE_CENTRE_PX):
        r2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / 100.0 ** 2
        if p == 0:
            a, b = VIGNETTE_Y
            A[..., 0] = 1.0 + scale * (a * r2 + b * r2 * r2)
            B[..., 0] = 0.0
        else:
            (ka, kb), (na, nb) = VIGNETTE_K[p - 1], VIGNETTE_N[p - 1]
            k = 1.0 + scale * (ka * r2 + kb * r2 * r2)
            n = 128.0 + scale * (na * r2 + nb * r2 * r2)
            A[..., p] = k
            B[..., p] = n - 128.0 * k
    return A.astype(np.float32), B.astype(np.float32)


# --- sensor noise ---------------------------------------------------------------------------------
#: Per-pixel noise, 1 sigma in levels, (low, median, high) per plane (Y, U = Cb, V = Cr): from
#: rUNSWift's 1,000-pixel samples of a uniform card per robot (RU05
#: ``base/colour/linearShifts/shifts-14-06-2005/*.csv``, derived in ``REFERENCE.md``: Y 0.8-3.0
#: median 1.7, Cb 1.4-4.9 (3.0), Cr 1.3-2.5 (1.8)).
NOISE_SIGMA = ((0.8, 1.7, 3.0), (1.4, 3.0, 4.9), (1.3, 1.8, 2.5))


@dataclass(frozen=True)
class SensorNoise:
    """One camera's Gaussian pixel noise: ``sigma`` = (Y, U, V) levels, 1 sigma.  Raises
    ``ConfigError`` for a negative one."""

    sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if len(self.sigma) != 3 or not all(math.isfinite(s) and s >= 0 for s in self.sigma):
            from ers7.errors import ConfigError
            raise ConfigError(f"SensorNoise sigma must be three levels >= 0, got {self.sigma!r}")

    @classmethod
    def sample(cls, unit) -> "SensorNoise":
        """The unit's noise: each plane's sigma drawn within rUNSWift's range (a triangular
        distribution with its mode at the median; the shape is an assumption), times
        ``error_scale``."""
        rng = unit.unit_rng("camera noise")
        return cls(tuple(float(unit.error_scale * rng.triangular(lo, med, hi)) for lo, med, hi in NOISE_SIGMA))


# --- the colour response (rUNSWift's linear shifts) -----------------------------------------------
#: Per plane (Y, U = Cb, V = Cr) the gain range and the range of the shift at level 128 over
#: rUNSWift's 16 robots' linear shifts, both tables (RU05 ``robot/vision/LinearShifts.h``): gains
#: Y 0.93-1.05, Cb (its V) 0.96-1.03, Cr (its U) 0.90-1.12; offsets Y -5.0..+5.0, Cb -6.9..+7.0,
#: Cr -13.6..+10.1.  The chroma gains and offsets are strongly anti-correlated there (r = -0.83
#: Cb, -0.97 Cr: each line pivots near the middle), so chroma draws the gain and the shift at 128
#: (Cb -6.2..+3.7, Cr -3.0..+2.5) and keeps the offset within its range; Y (r = 0.23) draws gain
#: and offset independently.
RESPONSE_GAIN = ((0.93, 1.05), (0.96, 1.03), (0.90, 1.12))
RESPONSE_OFFSET = ((-5.0, 5.0), (-6.93, 6.99), (-13.56, 10.09))
RESPONSE_SHIFT_AT_128 = (None, (-6.24, 3.70), (-2.97, 2.53))


@dataclass(frozen=True)
class ColourResponse:
    """One camera's colour response, per plane (Y, U, V): a value y reads ``gain y + offset``
    (rUNSWift's y' = M y + C).  Raises ``ConfigError`` for a gain that is not positive."""

    gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        ok = (len(self.gain) == 3 and len(self.offset) == 3 and all(math.isfinite(g) and g > 0 for g in self.gain)
              and all(math.isfinite(c) for c in self.offset))
        if not ok:
            from ers7.errors import ConfigError
            raise ConfigError(f"ColourResponse wants three gains > 0 and three finite offsets, got "
                              f"gain={self.gain!r} offset={self.offset!r}")

    @property
    def is_identity(self) -> bool:
        return self.gain == (1.0, 1.0, 1.0) and self.offset == (0.0, 0.0, 0.0)

    @classmethod
    def sample(cls, unit) -> "ColourResponse":
        """The unit's response, drawn within rUNSWift's ranges from ``unit.unit_rng("colour")``
        (uniform), its departure from the identity times ``unit.error_scale``."""
        rng = unit.unit_rng("colour")
        s = float(unit.error_scale)
        gains, offsets = [], []
        for p in range(3):
            m = float(rng.uniform(*RESPONSE_GAIN[p]))
            if RESPONSE_SHIFT_AT_128[p] is None:
                c = float(rng.uniform(*RESPONSE_OFFSET[p]))
            else:
                c = 128.0 + float(rng.uniform(*RESPONSE_SHIFT_AT_128[p])) - 128.0 * m
                c = min(max(c, RESPONSE_OFFSET[p][0]), RESPONSE_OFFSET[p][1])
            gains.append(1.0 + s * (m - 1.0))
            offsets.append(s * c)
        return cls(tuple(gains), tuple(offsets))

    def apply(self, yuv: np.ndarray) -> np.ndarray:
        """``gain yuv + offset`` per plane (float, unclipped) of an (..., 3) array."""
        return yuv * np.asarray(self.gain, dtype=yuv.dtype) + np.asarray(self.offset, dtype=yuv.dtype)


# --- lighting ---------------------------------------------------------------------------------------
#: Lighting between runs and across the field (assumptions: UT Austin Villa call their lab's
#: lighting "constant and reasonably uniform" and give no lux figures): a run's overall level is
#: uniform within +-LIGHT_RUN of nominal (range 0-10 %: a venue's lamps, daylight through windows
#: from day to day, with the shutter and gain fixed as teams ran them), and across the field it
#: varies smoothly by up to +-LIGHT_FIELD (range 0-15 %: lamps over the field's middle, darker
#: corners), both times ``error_scale``.
LIGHT_RUN = 0.05
LIGHT_FIELD = 0.08
_LIGHT_MODES = 3  # smooth modes of the across-field pattern, 0.5-1.5 cycles across the field


@dataclass(frozen=True)
class LightingField:
    """A run's lighting: the brightness factor at a field point (x, y mm).  ``level`` is the
    run's overall factor; ``modes`` (kx, ky rad/mm, phase, weight) a smooth pattern whose
    largest deviation on the field is ``amplitude``.  The default is uniform nominal light."""

    level: float = 1.0
    amplitude: float = 0.0
    modes: tuple = ()

    def __post_init__(self) -> None:
        check_fields(self, ("level",), lo=0.0, lo_open=True)
        check_fields(self, ("amplitude",), lo=0.0, hi=0.5)

    @classmethod
    def sample(cls, rng: np.random.Generator | None, scale: float, length_mm: float = 5400.0,
               width_mm: float = 3600.0) -> "LightingField":
        """A run's lighting drawn from its ``rng`` (``Stream.LIGHTING``); uniform nominal light
        when ``rng`` is None or ``scale`` is 0."""
        if rng is None or scale == 0:
            return cls()
        level = 1.0 + scale * LIGHT_RUN * float(rng.uniform(-1.0, 1.0))
        modes = []
        for _ in range(_LIGHT_MODES):
            cycles, angle = rng.uniform(0.5, 1.5), rng.uniform(0.0, math.pi)
            k = 2.0 * math.pi * cycles
            modes.append((k * math.cos(angle) / length_mm, k * math.sin(angle) / width_mm,
                          float(rng.uniform(0.0, 2.0 * math.pi)), float(rng.uniform(0.3, 1.0))))
        # normalised so that its largest deviation over the field is the amplitude
        gx, gy = np.meshgrid(np.linspace(-length_mm / 2, length_mm / 2, 55), np.linspace(-width_mm / 2, width_mm / 2, 37))
        f = sum(w * np.cos(kx * gx + ky * gy + ph) for kx, ky, ph, w in modes)
        norm = float(np.abs(f).max()) or 1.0
        modes = tuple((kx, ky, ph, w / norm) for kx, ky, ph, w in modes)
        return cls(level, scale * LIGHT_FIELD, modes)

    def factor_at(self, x_mm: float, y_mm: float) -> float:
        """The brightness factor at a field point."""
        f = 0.0
        for kx, ky, ph, w in self.modes:
            f += w * math.cos(kx * x_mm + ky * y_mm + ph)
        return self.level * (1.0 + self.amplitude * f)


# --- the ball's shading ---------------------------------------------------------------------------
#: Lit from overhead, straight down (assumption: the field's lamps hang above it; range 0-30 deg off
#: vertical), the ball is Lambertian plus a highlight.  AMBIENT: the share of its light that is
#: diffuse, from the room above (range 0.25-0.55); CARPET_ALBEDO: the green carpet's reflectance,
#: lighting the underside (range 0.2-0.4); HIGHLIGHT_DEG: the angular radius of the specular spot
#: of the glossy plastic (range 8-20 deg, about the half-vector); HIGHLIGHT_WHITE: how far the spot
#: goes toward white (range 0.3-0.8).  All assumptions; no team measured its ball's shading.
AMBIENT = 0.4
CARPET_ALBEDO = 0.3
HIGHLIGHT_DEG = 12.0
HIGHLIGHT_WHITE = 0.5


def lambert(nl: float) -> float:
    """Brightness of a surface whose normal has cosine ``nl`` with the overhead light: direct
    light plus a hemispherical ambient (room above, carpet below)."""
    up, down = (1.0 + nl) / 2.0, (1.0 - nl) / 2.0
    return AMBIENT * (up + CARPET_ALBEDO * down) + (1.0 - AMBIENT) * max(0.0, nl)


def ball_band_factors(band_mid_nl, scale: float) -> tuple[float, ...]:
    """Brightness of each shading band (its middle cosine ``band_mid_nl``), relative to the first
    (the lit top, which the palette's orange is), at ``scale`` (0: a flat ball)."""
    top = lambert(band_mid_nl[0])
    return tuple(1.0 + scale * (lambert(nl) / top - 1.0) for nl in band_mid_nl)


# --- the finishing pass: vignette and noise -------------------------------------------------------
@jit
def finish(yuv, A, B, noise, off):
    """In place: each byte c of ``yuv`` (a flat uint8 view of the frame) becomes ``A c + B +
    noise``, rounded (half up) and clipped to 0..255; ``A``, ``B`` flat float32, ``noise`` a flat
    int8 bank read from ``off``.  All float32, in :func:`finish_numpy`'s order (below 0 and from
    255 on the floor is the clip's either way, so a truncation stands in for it)."""
    half, lo, hi = np.float32(0.5), np.float32(0.0), np.float32(255.0)
    bank = noise[off:off + yuv.shape[0]]
    # branch-free (a clamp, then a truncation of a value in 0..255), so that numba vectorises the
    # loop: the same IEEE float32 arithmetic in the same order, ~4x faster than with branches
    for i in range(yuv.shape[0]):
        x = ((A[i] * np.float32(yuv[i]) + B[i]) + np.float32(bank[i])) + half
        yuv[i] = np.uint8(np.int32(min(max(x, lo), hi)))


def finish_numpy(yuv, A, B, noise, off):
    """:func:`finish` as numpy expressions (its twin, for ``ERS7_COMPILED=0``)."""
    n = yuv.size
    x = (A * yuv.astype(np.float32) + B) + noise[off:off + n].astype(np.float32)
    x = np.floor(x + np.float32(0.5))
    yuv[...] = np.clip(x, 0, 255).astype(np.uint8)


# --- the palette under a light: one small kernel a frame -----------------------------------------
@jit
def palette_words(yuv0, light, shift, gain, offset, respond, lut):
    """Into ``lut[:n]``: each material's colour under the light, as a 32-bit LUT word (Y | U << 8
    | V << 16).  ``yuv0`` (n, 3) float32 at nominal light; ``light`` and ``shift`` (the chroma's
    128 (1 - light)) float32; with ``respond``, ``gain`` and ``offset`` (3,) float32 per plane.
    The same float32 operations in the same order as :func:`palette_numpy` (its twin, and the
    ``ERS7_COMPILED=0`` path): a scale, the chroma shift, the response, round half to even, a
    clip to 0..255.  ~1 us, where the dozen numpy calls on a 17 x 3 array cost ~25."""
    for m in range(yuv0.shape[0]):
        word = np.uint32(0)
        for p in range(3):
            c = yuv0[m, p] * light
            if p > 0:
                c = c + shift
            if respond:
                c = c * gain[p] + offset[p]
            c = min(max(np.rint(c), np.float32(0.0)), np.float32(255.0))
            word |= np.uint32(np.uint8(np.int32(c))) << np.uint32(8 * p)
        lut[m] = word


def palette_numpy(yuv0, light, shift, gain, offset, respond) -> np.ndarray:
    """The (n, 3) uint8 palette: :func:`palette_words`' twin in numpy expressions."""
    c = yuv0 * light
    c[:, 1:] += shift
    if respond:
        c = c * gain + offset
    return np.clip(np.rint(c), 0, 255).astype(np.uint8)


@warm_once(finish, palette_words)
def warm() -> dict:
    """Compile (or load) the kernels once a process."""
    img = np.zeros(12, np.uint8)
    f = np.ones(12, np.float32)
    finish(img, f, f, np.zeros(12, np.int8), 0)
    g = np.ones(3, np.float32)
    palette_words(np.ones((2, 3), np.float32), np.float32(1.0), np.float32(0.0), g, g, True,
                  np.zeros(4, np.uint32))
