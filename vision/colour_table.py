"""Colour tables: quantised YUV -> colour class, and their file format.

A table maps each cell of a ``2^y_bits x 2^u_bits x 2^v_bits`` grid over YUV (the league's
practice: Tekkotsu 16x64x64, GermanTeam 64^3) to a class index; class 0 is ``none``.  The file
(``.ctab``) is::

    magic "ERS7CTAB" | version u16 | y_bits u8 | u_bits u8 | v_bits u8 | meta_len u32
    | meta (UTF-8 JSON: {"classes": [{"name": ..., "display_rgb": [r, g, b]}, ...]})
    | table (2^(y+u+v) bytes, class indices) | crc32 u32 of everything before it

A file of the wrong size, version, magic or checksum, or with a class index beyond its class
list, is refused with :class:`ColourTableError` saying which.  Importing this module loads no
OpenCV; :meth:`ColourTable.classify` imports it on first use.

>>> t = ColourTable.uniform(("none", "orange"), {"none": (0, 0, 0), "orange": (255, 128, 0)})
>>> t.classify(np.zeros((2, 2, 3), np.uint8)).tolist()
[[0, 0], [0, 0]]
"""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ers7 import compiled
from ers7.errors import ConfigError

from . import colour_kernel

MAGIC = b"ERS7CTAB"
VERSION = 1
_HEAD = struct.Struct("<8sHBBBI")
#: The class list the recognisers expect (indices are stable: percepts refer to them by name).
CLASSES = ("none", "carpet", "white", "yellow", "sky_blue", "pink", "orange")
DISPLAY_RGB = {"none": (0, 0, 0), "carpet": (0, 140, 0), "white": (255, 255, 255),
               "yellow": (255, 220, 0), "sky_blue": (80, 170, 255), "pink": (255, 90, 200),
               "orange": (255, 130, 0)}
DEFAULT_TABLE_PATH = Path(__file__).with_name("default.ctab")


class ColourTableError(ConfigError):
    """A colour-table file is malformed; the message says how."""


@dataclass(frozen=True)
class ColourTable:
    """A YUV colour table (see the module docstring).  Validates on construction."""

    classes: tuple[str, ...]
    display_rgb: tuple[tuple[int, int, int], ...]
    table: np.ndarray  # uint8, shape (2^y_bits, 2^u_bits, 2^v_bits)

    def __post_init__(self) -> None:
        if len(self.classes) < 1 or self.classes[0] != "none":
            raise ColourTableError(f"class 0 must be 'none', got classes {self.classes!r}")
        if len(set(self.classes)) != len(self.classes) or len(self.classes) > 255:
            raise ColourTableError(f"class names must be unique and at most 255, got {self.classes!r}")
        if len(self.display_rgb) != len(self.classes):
            raise ColourTableError(f"{len(self.display_rgb)} display colours for "
                                   f"{len(self.classes)} classes")
        t = self.table
        if t.dtype != np.uint8 or t.ndim != 3 or any(not 1 <= n.bit_length() - 1 <= 8 or n & (n - 1)
                                                     for n in t.shape):
            raise ColourTableError(f"table must be uint8 with power-of-two sides of 2..256, got "
                                   f"{t.dtype} {t.shape}")
        if int(t.max(initial=0)) >= len(self.classes):
            raise ColourTableError(f"table holds class index {int(t.max())}, but only "
                                   f"{len(self.classes)} classes are named")
        bits = tuple(n.bit_length() - 1 for n in t.shape)
        object.__setattr__(self, "_bits", bits)
        # a colour word's bits that select its cell (see classify)
        yb, ub, vb = ((0xFF << (8 - b)) & 0xFF for b in bits)
        object.__setattr__(self, "_corner_mask", yb << 16 | ub << 8 | vb)
        object.__setattr__(self, "_flat", np.ascontiguousarray(t).ravel())

    @classmethod
    def uniform(cls, classes, display: dict, bits=(6, 6, 6)) -> "ColourTable":
        """A table mapping every colour to ``none``."""
        return cls(tuple(classes), tuple(tuple(display[c]) for c in classes),
                   np.zeros(tuple(1 << b for b in bits), dtype=np.uint8))

    @property
    def bits(self) -> tuple[int, int, int]:
        return self._bits

    def index(self, name: str) -> int:
        """Class index of ``name``; raises ``ValueError`` naming the known classes."""
        try:
            return self.classes.index(name)
        except ValueError:
            raise ValueError(f"unknown colour class {name!r}; known: {', '.join(self.classes)}") from None

    def cell_index(self, yuv: np.ndarray) -> np.ndarray:
        """Flat table index of each pixel of an (H, W, 3) uint8 YUV image."""
        yb, ub, vb = self._bits
        y = yuv[..., 0] >> np.uint8(8 - yb)
        u = yuv[..., 1] >> np.uint8(8 - ub)
        v = yuv[..., 2] >> np.uint8(8 - vb)
        idx = y.astype(np.int32) << (ub + vb)
        idx |= u.astype(np.int32) << vb
        idx |= v
        return idx

    def classify(self, yuv: np.ndarray) -> np.ndarray:
        """(H, W) uint8 class image of an (H, W, 3) uint8 YUV image.  Raises ``ValueError``.

        The same classes as ``table`` at ``cell_index``, by one of two twins chosen by
        ``ers7.compiled.ENABLED`` (``tests/twins.py`` holds them equal): compiled, one pass over
        the pixels (:meth:`classify_kernel`); else numpy's (:meth:`classify_numpy`): the kernel's
        loop run as Python takes ~70 ms a frame, numpy's ~0.1.
        """
        if yuv.dtype != np.uint8 or yuv.ndim != 3 or yuv.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) uint8 YUV image, got {yuv.dtype} {yuv.shape}")
        if yuv.size == 0:
            return np.zeros(yuv.shape[:2], np.uint8)
        return self.classify_kernel(yuv) if compiled.ENABLED else self.classify_numpy(yuv)

    def classify_kernel(self, yuv: np.ndarray) -> np.ndarray:
        """:meth:`classify` of a non-empty image as one pass over the pixels (:mod:`vision.colour_kernel`)."""
        out = np.empty(yuv.shape[:2], np.uint8)
        yb, ub, vb = self._bits
        colour_kernel.classify(np.ascontiguousarray(yuv), self._flat, 8 - yb, 8 - ub, 8 - vb, ub, vb, out)
        return out

    def classify_numpy(self, yuv: np.ndarray) -> np.ndarray:
        """:meth:`classify` of a non-empty image as one ``take`` from :meth:`lookup` instead of six
        passes of index arithmetic: a pixel's bytes padded to four, read as one word and masked to
        its cell's corner, are its index there."""
        import cv2  # noqa: PLC0415 -- deferred: importing vision (and the runtime) needs no OpenCV

        # bytes (v, u, y, 255) read as a little-endian word: 255 << 24 | y << 16 | u << 8 | v
        packed = cv2.cvtColor(np.ascontiguousarray(yuv), cv2.COLOR_RGB2BGRA).view("<u4")[..., 0]
        return self.lookup().take(packed & self._corner_mask)

    def prepare(self) -> None:
        """Make what :meth:`classify` needs now rather than on the first frame: the compiled
        kernel (loaded or compiled), or else the 16 MB :meth:`lookup`."""
        if compiled.ENABLED:
            colour_kernel.warm()
        else:
            self.lookup()

    def lookup(self) -> np.ndarray:
        """The classes by whole colour: 16 MB indexed by y << 16 | u << 8 | v with each
        component's bits below the table's cleared (its cell's corner), built from ``table`` on
        the first call (a few ms).  Only the corners are filled in; a frame's colours then share
        few cache lines.
        """
        full = self.__dict__.get("_lookup")
        if full is None:
            ry, ru, rv = (1 << (8 - b) for b in self._bits)
            full = np.zeros(1 << 24, dtype=np.uint8)
            full.reshape(256, 256, 256)[::ry, ::ru, ::rv] = self.table
            object.__setattr__(self, "_lookup", full)
        return full

    # --- files ------------------------------------------------------------------------------
    def to_bytes(self) -> bytes:
        meta = json.dumps({"classes": [{"name": n, "display_rgb": list(c)}
                                       for n, c in zip(self.classes, self.display_rgb)]}).encode()
        body = _HEAD.pack(MAGIC, VERSION, *self._bits, len(meta)) + meta + self._flat.tobytes()
        return body + struct.pack("<I", zlib.crc32(body))

    def save(self, path: str | Path) -> None:
        """Write atomically (a crash never leaves half a table under the name)."""
        from ers7.files import atomic_write

        atomic_write(Path(path), self.to_bytes())

    @classmethod
    def from_bytes(cls, data: bytes, where: str = "colour table") -> "ColourTable":
        if len(data) < _HEAD.size + 4:
            raise ColourTableError(f"{where}: {len(data)} bytes is too short for a colour table "
                                   f"(header alone is {_HEAD.size + 4})")
        magic, version, yb, ub, vb, meta_len = _HEAD.unpack_from(data)
        if magic != MAGIC:
            raise ColourTableError(f"{where}: not a colour table (magic {magic!r}, expected {MAGIC!r})")
        if version != VERSION:
            raise ColourTableError(f"{where}: version {version} is not supported (this code reads "
                                   f"version {VERSION}); rebuild it with 'ers7 vision calibrate'")
        if not all(1 <= b <= 8 for b in (yb, ub, vb)):
            raise ColourTableError(f"{where}: bits {(yb, ub, vb)} out of range 1..8")
        n = 1 << (yb + ub + vb)
        want = _HEAD.size + meta_len + n + 4
        if len(data) != want:
            raise ColourTableError(f"{where}: wrong size: {len(data)} bytes, a {yb}/{ub}/{vb}-bit "
                                   f"table with {meta_len} bytes of metadata is {want}")
        (crc,) = struct.unpack_from("<I", data, want - 4)
        if crc != zlib.crc32(data[:want - 4]):
            raise ColourTableError(f"{where}: checksum mismatch (file corrupt)")
        try:
            meta = json.loads(data[_HEAD.size:_HEAD.size + meta_len].decode())
            classes = tuple(str(c["name"]) for c in meta["classes"])
            display = tuple(tuple(int(v) for v in c["display_rgb"]) for c in meta["classes"])
        except (ValueError, KeyError, TypeError) as e:
            raise ColourTableError(f"{where}: bad metadata: {e}") from e
        table = np.frombuffer(data, dtype=np.uint8, count=n, offset=_HEAD.size + meta_len)
        return cls(classes, display, table.reshape(1 << yb, 1 << ub, 1 << vb).copy())

    @classmethod
    def load(cls, path: str | Path) -> "ColourTable":
        """Read a ``.ctab`` file; raises :class:`ColourTableError` (also for a missing file)."""
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise ColourTableError(f"cannot read colour table {str(path)!r}: {e}") from e
        return cls.from_bytes(data, where=str(path))


def default_table() -> ColourTable:
    """The table that ships with the package (built by ``ers7 vision calibrate``)."""
    return ColourTable.load(DEFAULT_TABLE_PATH)
