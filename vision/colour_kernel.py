"""Colour classification compiled: :meth:`vision.colour_table.ColourTable.classify` as one pass.

Its numpy twin classifies a frame by OpenCV's ``cvtColor`` (each pixel's bytes padded to a
32-bit word), a mask of that word to its cell's corner and numpy's ``take`` from a 16 MB table
by whole colour: three passes over the frame and ~0.5 MB of temporaries, ~80-130 us a frame when
the rest of a trial has cooled the caches.  Here each pixel's cell index is made from its three
bytes and looked up in the table itself (``2^(y+u+v bits)`` bytes: 256 KB for the shipped
6-6-6 table), one pass, ~55-75 us.  The class of a pixel is the table's entry at its cell either
way, an integer computation: ``tests/twins.py`` classifies every one of the 2^24 colours both
ways (the numpy way, :meth:`vision.colour_table.ColourTable.classify_numpy`, runs where this
loop would run as Python, ``ERS7_COMPILED=0``).
"""

from __future__ import annotations

import numpy as np

from ers7.compiled import jit, warm_once


@jit
def classify(yuv, table, y_shift, u_shift, v_shift, u_bits, v_bits, out):
    """The class of each pixel of the (H, W, 3) uint8 ``yuv`` into the (H, W) uint8 ``out``:
    ``table`` (flat) at the cell ``(y >> y_shift) << (u_bits + v_bits) | (u >> u_shift) << v_bits
    | v >> v_shift``."""
    src = yuv.reshape(-1)
    dst = out.reshape(-1)
    uv_bits = u_bits + v_bits
    for i in range(dst.size):
        y = np.uint32(src[3 * i])
        u = np.uint32(src[3 * i + 1])
        v = np.uint32(src[3 * i + 2])
        dst[i] = table[((y >> y_shift) << uv_bits) | ((u >> u_shift) << v_bits) | (v >> v_shift)]


@warm_once(classify)
def warm() -> dict:
    """Compile (or load) the kernel with perception's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call (see :func:`fieldsim.body_kernel.warm`)."""
    classify(np.zeros((2, 2, 3), np.uint8), np.zeros(1 << 18, np.uint8), 2, 2, 2, 6, 6, np.zeros((2, 2), np.uint8))
