"""The ERS-7 head camera: 208x160 YUV frames of the RoboCup field from the camera's pose.

:class:`CameraRenderer` composes the camera's parts, one module each: where it is
(:mod:`fieldsim.camera_pose`), the scene drawn back to front into an object-id image
(:mod:`fieldsim.raster`) and the ground truth per object (:mod:`fieldsim.camera_truth`).  Here
an object-id image becomes YUV through a palette (with a per-frame lighting gain from the
camera's position on the field and a fixed vignette), is smeared along the image motion of the
exposure (1/100 s, Sony's default shutter) and gets Gaussian sensor noise.

Departures from a real camera (modelling choices): motion blur is one linear kernel from the
image motion at the image centre (a rolling head smears the edges more than this); lighting
varies per frame with the camera's field position, not per pixel.

Ground truth per object (visible pixels, box, true distance and bearing from the robot) comes
back only when ``truth=True``; it is never written into the frame.

>>> import numpy as np
>>> from fieldsim.camera_pose import CameraPoseField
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
from ers7.validation import check_fields

from . import camera_pose, raster_kernel
from .camera_pose import CameraPoseField
from .camera_truth import ObjectTruth, object_truth
from .field import COLOURS, FieldGeometry, FieldSpec
from .raster import Rasteriser

try:  # np.clip's own ufunc (fieldsim.servo does the same)
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover -- numpy < 2
    _clip = np.clip

#: Colour of whatever lies beyond the walls (the room): a dim warm grey (assumption).
ROOM_RGB = (85, 80, 72)
#: Sony's default shutter: the exposure over which camera motion smears the image.
EXPOSURE_S = 0.01
# image motion (px) up to which the blur is one direct filter2D; longer smears are halved first
_DIRECT_BLUR_PX = 8.0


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
class RenderedFrame:
    """A rendered frame: ``yuv`` (H, W, 3) uint8, and ground truth when it was asked for."""

    yuv: np.ndarray
    object_ids: np.ndarray | None = None
    truth: dict[str, ObjectTruth] | None = None


class CameraRenderer:
    """Renders :class:`RenderedFrame` s of a field (see the module docstring): ``raster`` (a
    :class:`~fieldsim.raster.Rasteriser`) draws the scene, this turns it into a YUV frame.

    Deterministic: noise comes from the generator passed to :meth:`render`.  Raises
    ``ConfigError`` for bad parameters.
    """

    def __init__(self, geometry: FieldGeometry | None = None, params: CameraParams = CameraParams(),
                 width_px: int = spec.CAMERA_WIDTH_PX, height_px: int = spec.CAMERA_HEIGHT_PX,
                 noise_seed: int = 12345, ball_radius_mm: float = 42.0, tolerances=None) -> None:
        self.geometry = geometry if geometry is not None else FieldGeometry.build(FieldSpec())
        self.params = params
        self.W, self.H = width_px, height_px
        # tolerances: the robot's true camera (fieldsim.tolerances.BodyTolerances; None: nominal)
        intr = None if tolerances is None or tolerances.nominal else tolerances.intrinsics(width_px, height_px)
        self.raster = Rasteriser(self.geometry, width_px, height_px, ball_radius_mm, intr)
        camera_pose.warm_kernel()  # loaded now, not inside the first frame
        rgb = dict(COLOURS, room=ROOM_RGB)
        self._yuv0 = np.array([rgb_to_yuv(rgb[m]) for m in self.raster.materials], dtype=np.float32)
        self._y0 = np.ascontiguousarray(self._yuv0[:, 0])  # the palette's Y, scaled by the lighting
        # the palette as one 32-bit word per object id, bytes (y, u, v, 0) little-endian; u and v
        # never change
        self._uv_word = np.zeros(256, dtype=np.uint32)
        self._uv_word[:len(self._yuv0)] = ((self._yuv0[:, 1].astype(np.uint32) << 8)
                                           | (self._yuv0[:, 2].astype(np.uint32) << 16))
        # a fixed vignette, subtracted from Y (the camera's lens and sensor, not the scene)
        cx, cy = width_px / 2, height_px / 2
        uu, vv = np.meshgrid(np.arange(width_px) + 0.5, np.arange(height_px) + 0.5)
        r2 = (((uu - cx) / cx) ** 2 + ((vv - cy) / cy) ** 2) / 2.0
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

    def render(self, pose: CameraPoseField, robot, ball_mm, rng: np.random.Generator,
               blur_px=(0.0, 0.0), truth: bool = False) -> RenderedFrame:
        """Render one frame.

        ``robot`` = (x_mm, y_mm, heading_rad) (only for ground-truth distance and bearing);
        ``ball_mm`` = ball centre (x, y) on the carpet; ``blur_px`` = image motion (du, dv) in
        pixels over the exposure.  Raises ``ValueError`` for a non-finite pose.
        """
        img_ids, beacon_whole, ball_whole = self.raster.object_ids(pose, ball_mm)
        H, W, s = self.H, self.W, self.geometry.spec
        N = H * W
        cx, cy = float(pose.position_mm[0]), float(pose.position_mm[1])
        # colour: palette with the field-position lighting gain, vignette, blur, noise
        p = self.params
        gain = 1.0 + p.light_gain * math.cos(math.pi * cx / s.length_mm * 2.0) * math.cos(
            math.pi * cy / s.width_mm)
        lut = self._uv_word.copy()
        # np.round and np.clip's own ufuncs (their Python wrappers cost ~1.5 us a call), in float32
        lut[:len(self._yuv0)] |= _clip(np.rint(self._y0 * gain), 0, 255).astype(np.uint32)
        # one lookup of the 32-bit palette, read as four bytes a pixel and the fourth dropped
        words = cv2.LUT(img_ids, lut.view(np.int32))
        yuv = cv2.cvtColor(words.view(np.uint8).reshape(H, W, 4), cv2.COLOR_RGBA2RGB)
        yuv = cv2.subtract(yuv, self._vignette)
        yuv = self._blur(yuv, blur_px)
        off = int(rng.integers(0, self._noise_pos.size - N * 3 + 1) // 3 * 3)
        yuv = cv2.add(yuv, self._noise_pos[off:off + N * 3].reshape(H, W, 3))
        yuv = cv2.subtract(yuv, self._noise_neg[off:off + N * 3].reshape(H, W, 3))
        if not truth:
            return RenderedFrame(yuv)
        return RenderedFrame(yuv, img_ids,
                             object_truth(img_ids, self.geometry, robot, ball_mm, beacon_whole, ball_whole))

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
        if self.raster.compiled:  # the same float32 updates, compiled (raster_kernel.blur_taps)
            raster_kernel.blur_taps(du, dv, half, samples, ker)
        else:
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
