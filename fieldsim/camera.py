"""The ERS-7 head camera: 208x160 YUV frames of the RoboCup field from the camera's pose.

:class:`CameraRenderer` composes the camera's parts, one module each: where it is
(:mod:`fieldsim.camera_pose`), the scene drawn back to front into an object-id image
(:mod:`fieldsim.raster`, the ball in shading bands), the ground truth per object
(:mod:`fieldsim.camera_truth`) and how this robot's camera errs (:mod:`fieldsim.camera_response`).
Here an object-id image becomes YUV through a palette (the run's lighting where the camera looks,
the ball's shading, the unit's colour response), is smeared along the image motion of the
exposure (1/100 s) and then gets the unit's vignette (darker and bluer toward the corners) and
sensor noise, in one pass.  Everything the unit adds is scaled by its ``error_scale``; without a
unit the camera is clean.

Departures from a real camera (modelling choices): motion blur is one linear kernel from the
image motion at the image centre (a rolling head smears the edges more than this); lighting
varies per frame with where the camera looks, not per pixel; the noise is independent of the
signal level.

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

from . import camera_pose, camera_response, raster_kernel
from .camera_pose import CameraPoseField
from .camera_response import (HIGHLIGHT_WHITE, ColourResponse, LightingField, SensorNoise, ball_band_factors,
                              vignette_maps)
from .camera_truth import ObjectTruth, object_truth
from .field import COLOURS, FieldGeometry, FieldSpec
from .raster import BALL_BAND_MID_NL, Rasteriser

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
    """The exposure: ``exposure_s``, the shutter time the motion blur integrates (Sony's default
    1/100 s, which rUNSWift ran in games; RU05 ``robot/vision/Vision.cc``).  The image's other
    faults are the unit's (:mod:`fieldsim.camera_response`)."""

    exposure_s: float = EXPOSURE_S

    def __post_init__(self) -> None:
        check_fields(self, ("exposure_s",), lo=0.0)


@dataclass(frozen=True)
class RenderedFrame:
    """A rendered frame: ``yuv`` (H, W, 3) uint8, and ground truth when it was asked for
    (``object_ids`` with the ball's shading bands as ``BALL``)."""

    yuv: np.ndarray
    object_ids: np.ndarray | None = None
    truth: dict[str, ObjectTruth] | None = None


class CameraRenderer:
    """Renders :class:`RenderedFrame` s of a field (see the module docstring): ``raster`` (a
    :class:`~fieldsim.raster.Rasteriser`) draws the scene, this turns it into a YUV frame.

    ``unit`` (a :class:`~fieldsim.unit.RobotUnit`) is the robot whose camera this is: its
    vignette, noise, colour response and the ball's shading, scaled by its ``error_scale``; None
    is the clean camera (every error at scale 0).  ``lighting_rng`` (the run's
    ``Stream.LIGHTING``) draws the run's lighting field; None is uniform nominal light.
    Deterministic: per-frame noise comes from the generator passed to :meth:`render`.  Raises
    ``ConfigError`` for bad parameters.
    """

    def __init__(self, geometry: FieldGeometry | None = None, params: CameraParams = CameraParams(),
                 width_px: int = spec.CAMERA_WIDTH_PX, height_px: int = spec.CAMERA_HEIGHT_PX,
                 noise_seed: int = 12345, ball_radius_mm: float = 42.0, unit=None,
                 lighting_rng: np.random.Generator | None = None, tolerances=None) -> None:
        self.geometry = geometry if geometry is not None else FieldGeometry.build(FieldSpec())
        self.params = params
        self.unit = unit
        self.W, self.H = width_px, height_px
        # tolerances: the robot's true camera (fieldsim.tolerances.BodyTolerances; None: nominal)
        intr = None if tolerances is None or tolerances.nominal else tolerances.intrinsics(width_px, height_px)
        self.raster = Rasteriser(self.geometry, width_px, height_px, ball_radius_mm, intr)
        camera_pose.warm_kernel()  # loaded now, not inside the first frame
        camera_response.warm()
        scale = 0.0 if unit is None else float(unit.error_scale)
        self.scale = scale
        self.response = ColourResponse() if unit is None else ColourResponse.sample(unit)
        self.noise = SensorNoise() if unit is None else SensorNoise.sample(unit)
        s = self.geometry.spec
        self.lighting = LightingField.sample(lighting_rng, scale, s.length_mm, s.width_mm)
        rgb = dict(COLOURS, room=ROOM_RGB)
        yuv0 = np.array([rgb_to_yuv(rgb[m]) for m in self.raster.materials], dtype=np.float64)
        # the ball's shading bands: darker toward the underside, the highlight toward white
        top, up, low, under, spot = self.raster.ball_ids
        f = ball_band_factors(BALL_BAND_MID_NL, scale)
        orange = yuv0[top].copy()
        for oid, k in zip((top, up, low, under), f):
            yuv0[oid] = (orange[0] * k, 128.0 + (orange[1] - 128.0) * k, 128.0 + (orange[2] - 128.0) * k)
        w = scale * HIGHLIGHT_WHITE
        yuv0[spot] = (orange[0] + w * (255.0 - orange[0]), 128.0 + (orange[1] - 128.0) * (1.0 - w),
                      128.0 + (orange[2] - 128.0) * (1.0 - w))
        self._yuv0 = yuv0.astype(np.float32)  # the scene's colours at nominal light
        self._respond = not self.response.is_identity  # the unit's colour response, per plane
        self._gain = np.asarray(self.response.gain, dtype=np.float32)
        self._offset = np.asarray(self.response.offset, dtype=np.float32)
        self._lut = np.zeros(256, dtype=np.uint32)
        # vignette (affine per pixel and plane) and the noise bank, applied in one pass
        A, B = vignette_maps(width_px, height_px, scale)
        self._A, self._B = A.ravel(), B.ravel()  # flat, as the finishing pass reads them
        self._finish = scale > 0 and (np.any(self._A != 1) or np.any(self._B != 0) or any(self.noise.sigma))
        # A bank of Gaussian noise, drawn once; each frame takes a window at a random offset
        # (drawing 100k normals per frame would cost more than the whole render).
        nrng = np.random.default_rng(noise_seed)
        n = height_px * width_px * 3
        bank = nrng.normal(0.0, 1.0, (2 * n,)).reshape(-1, 3) * np.array(self.noise.sigma)
        self._noise = np.clip(np.round(bank), -127, 127).astype(np.int8).ravel()

    def light_factor(self, pose: CameraPoseField) -> float:
        """The run's lighting where the camera looks: at the optical axis' floor point within
        3 m, else under the camera (one factor a frame)."""
        c, R = pose.position_mm, pose.rotation
        x, y = float(c[0]), float(c[1])
        dz = float(R[2][0])
        if dz < -1e-3:
            t = min(-float(c[2]) / dz, 3000.0)
            x, y = x + t * float(R[0][0]), y + t * float(R[1][0])
        return self.lighting.factor_at(x, y)

    def palette(self, light: float) -> np.ndarray:
        """The (n_materials, 3) uint8 colours of the object ids under a lighting factor: the
        scene's colours scaled by the light (with the shutter and gain fixed, luma and chroma
        alike), then the unit's colour response."""
        return camera_response.palette_numpy(self._yuv0, np.float32(light), np.float32(128.0 * (1.0 - light)),
                                             self._gain, self._offset, self._respond)

    def render(self, pose: CameraPoseField, robot, ball_mm, rng: np.random.Generator,
               blur_px=(0.0, 0.0), truth: bool = False) -> RenderedFrame:
        """Render one frame.

        ``robot`` = (x_mm, y_mm, heading_rad) (only for ground-truth distance and bearing);
        ``ball_mm`` = ball centre (x, y) on the carpet; ``blur_px`` = image motion (du, dv) in
        pixels over the exposure.  Raises ``ValueError`` for a non-finite pose.
        """
        img_ids, beacon_whole, ball_whole = self.raster.object_ids(pose, ball_mm)
        H, W = self.H, self.W
        # colour: the palette under the run's light and the unit's response, blur, then the
        # vignette and the sensor noise in one pass
        lut = self._lut
        light = self.light_factor(pose)
        if self.raster.compiled:
            camera_response.palette_words(self._yuv0, np.float32(light), np.float32(128.0 * (1.0 - light)),
                                          self._gain, self._offset, self._respond, lut)
        else:
            pal = self.palette(light).astype(np.uint32)
            lut[:len(pal)] = pal[:, 0] | (pal[:, 1] << 8) | (pal[:, 2] << 16)
        # one lookup of the 32-bit palette, read as four bytes a pixel and the fourth dropped
        words = cv2.LUT(img_ids, lut.view(np.int32))
        yuv = cv2.cvtColor(words.view(np.uint8).reshape(H, W, 4), cv2.COLOR_RGBA2RGB)
        yuv = self._blur(yuv, blur_px)
        off = int(rng.integers(0, self._noise.size - H * W * 3 + 1) // 3 * 3)
        if self._finish:
            flat = yuv.reshape(-1)  # a view: the passes write the frame in place
            if self.raster.compiled:
                camera_response.finish(flat, self._A, self._B, self._noise, off)
            else:
                camera_response.finish_numpy(flat, self._A, self._B, self._noise, off)
        if not truth:
            return RenderedFrame(yuv)
        ids = self.raster.unshaded(img_ids)
        return RenderedFrame(yuv, ids, object_truth(ids, self.geometry, robot, ball_mm, beacon_whole, ball_whole))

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
