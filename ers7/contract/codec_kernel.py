"""The codec's per-frame arithmetic for whole rows of frames: sealing a buffer's frames of one
message in one call, decoding a received frame into an array, checking a burst -- the one source
of :class:`ers7.contract.codec.RowCodec`'s arithmetic, compiled, or plain Python under
``ERS7_COMPILED=0``.

The generated straight-line code of :mod:`ers7.contract.codec` costs ~0.15 us a signal in the
interpreter (a range check, a ``round`` and a ``struct`` field each); a buffer's four
``JointState`` (18 data signals), four ``Sensors`` (11) and four ``JointCommand`` (16) frames
are ~180 of them on each side of the bus.  Here one call seals a buffer's rows of one message,
and one call decodes a frame into an array, bit for bit the generated code:

* encoding is ``round((v - offset) / scale)`` half to even -- ``np.rint`` of the same IEEE
  quotient, exact as an integer below 2**53 -- or ``round(v)`` for an identity signal, checked
  against ``[minimum, maximum]`` first (a NaN fails it) and against the field's raw range where
  the generator keeps that check;
* decoding is ``raw * scale + offset`` (a product, then a sum: numba contracts nothing into a
  fused multiply-add without fastmath), checked against ``[minimum, maximum]`` where the
  generator keeps that check;
* the CRC is ``binascii.crc_hqx``'s CRC-16/CCITT-FALSE, table-driven, from the message's
  initial value (:mod:`ers7.contract.e2e`);
* a received burst's frames of one message are checked (CRC, counter, ranges) and decoded in one
  call (:func:`check_rows`), for :meth:`ers7.contract.validate.FrameValidator.check_burst`.

A failure returns where it happened, and :class:`ers7.contract.codec.RowCodec` raises the
generated code's error for it. ``tests/ers7/test_codec_kernel.py`` compares the rows with the
generated code on random rows, out-of-range values, NaNs and every message of the contract, and
the uncompiled kernels' frames and values with the compiled ones'.  Compiled once a machine and
cached beside this file, like the other kernels (:mod:`ers7.compiled`).
"""

from __future__ import annotations

from binascii import crc_hqx

import numpy as np

from ers7 import compiled
from ers7.compiled import jit, warm_once  # numba's settings for every kernel (SVML off, cached, no fastmath)

#: CRC-16/CCITT-FALSE's table (polynomial 0x1021, MSB first): the CRC of each byte from 0
CRC_TABLE = np.zeros(256, dtype=np.uint16)
for _b in range(256):
    _c = _b << 8
    for _ in range(8):
        _c = ((_c << 1) ^ 0x1021) if _c & 0x8000 else _c << 1
    CRC_TABLE[_b] = _c & 0xFFFF
del _b, _c

#: result of a call that found nothing wrong
OK = -1


def _crc(data, n, init, table):
    """``binascii.crc_hqx(bytes(data[:n]), init)`` (``table``: :data:`CRC_TABLE`), for numba."""
    c = np.int64(init)
    for i in range(n):
        c = ((c << 8) & 0xFFFF) ^ np.int64(table[((c >> 8) ^ data[i]) & 0xFF])
    return c


def _crc_hqx(data, n, init, table):
    """``binascii.crc_hqx`` itself, of ``data[:n]`` from ``init``."""
    return crc_hqx(bytes(data[:n]), init)


#: the CRC: compiled, :func:`_crc`; as Python, ``binascii.crc_hqx`` itself (the function the
#: compiled one reproduces, and ~50x faster there than the table loop in Python)
crc = jit(_crc) if compiled.ENABLED else _crc_hqx


@jit
def _put(out, at, width, raw):
    """``raw`` as a little-endian integer of ``width`` bytes at ``out[at:]`` (two's complement).
    A row's signals are at most 4 bytes wide (:class:`~ers7.contract.codec.RowCodec` refuses
    64-bit ones), so ``raw`` as a Python int is exact."""
    at, width = int(at), int(width)  # Python ints when uncompiled (numba types them the same)
    u = int(raw) & ((1 << (8 * width)) - 1) if width < 8 else int(raw)
    for k in range(width):
        out[at + k] = (u >> (8 * k)) & 0xFF


#: columns of a message's integer layout (rows: its data signals in payload order)
AT, WIDTH, SIGNED, IDENT, RAW_CHECKED, CHECKED, RAW_LO, RAW_HI = range(8)
#: columns of its float layout
LO, HI, OFFSET, SCALE = range(4)


def layout(table: np.ndarray):
    """A message's integer or float layout (rows × columns) as the kernels take it: the array
    itself compiled; under ``ERS7_COMPILED=0`` its rows as lists, whose items Python reads ~3x
    faster than an array's (the kernels read ``table[i][column]``, the same values either way)."""
    return table if compiled.ENABLED else table.tolist()


@jit
def seal_rows(values, counter0, ints, floats, crc_at, crc_init, out):
    """Encode row ``j`` of ``values`` (data signals in payload order) into ``out[j]`` with
    end-to-end counter ``(counter0 + j) & 0xFFFF`` and its CRC over ``out[j, :crc_at]`` from
    ``crc_init``.  ``ints`` and ``floats`` are the message's layout, a row a signal (the columns
    above).  Returns :data:`OK`, or ``2 * (j * n + i) + kind`` for the first failing signal ``i``
    of row ``j`` in the generated code's order: ``kind`` 0 outside ``[lo, hi]``, 1 outside the
    raw range (then ``out`` holds part of the rows)."""
    rows, n = values.shape
    err = OK
    # signal by signal, its layout read once for all rows (as Python, reads cost most); the
    # first failure in the generated code's row-major order is the smallest code, and after one
    # in row j only the rows before it can hold an earlier one
    for i in range(n):
        lo, hi = float(floats[i][LO]), float(floats[i][HI])
        offset, scale = float(floats[i][OFFSET]), float(floats[i][SCALE])
        ident, raw_checked = ints[i][IDENT] != 0, ints[i][RAW_CHECKED] != 0
        raw_lo, raw_hi = int(ints[i][RAW_LO]), int(ints[i][RAW_HI])
        at, width = int(ints[i][AT]), int(ints[i][WIDTH])
        mask = (1 << (8 * width)) - 1  # a row's signals are at most 4 bytes wide (RowCodec)
        for j in range(rows if err == OK else (err // 2) // n):
            v = float(values[j, i])
            if not (lo <= v <= hi):  # also refuses NaN
                err = 2 * (j * n + i)
                break
            q = v if ident else (v - offset) / scale
            # round half to even: numba's round is the llvm.rint and conversion np.int64(np.rint(q))
            # compiles to; beyond the int64 range (refused by the raw check then) the integer
            # x86's conversion gives, where round would raise as Python
            r = round(q) if -9.2e18 < q < 9.2e18 else -9223372036854775808
            if raw_checked and not (raw_lo <= r <= raw_hi):
                err = 2 * (j * n + i) + 1
                break
            u = r & mask  # two's complement, little-endian
            for k in range(width):
                out[j, at + k] = (u >> (8 * k)) & 0xFF
    if err != OK:
        return err
    for j in range(rows):
        o = out[j]
        _put(o, crc_at - 2, 2, (counter0 + j) & 0xFFFF)
        _put(o, crc_at, 2, crc(o, crc_at, crc_init, CRC_TABLE))
    return OK


@jit
def _get(data, at, width, signed):
    """The little-endian integer of ``width`` bytes at ``data[at:]`` (at most 4: see :func:`_put`)."""
    u = 0
    for k in range(width):
        u |= int(data[at + k]) << (8 * k)
    if signed and width < 8 and u >= (1 << (8 * width - 1)):
        u -= 1 << (8 * width)
    return u


@jit
def receive(data, ints, floats, out):
    """Decode a frame's data signals into ``out`` (``raw * scale + offset``); returns :data:`OK`
    or the first signal outside ``[lo, hi]`` among the ``CHECKED`` ones (then ``out`` holds the
    signals before it)."""
    for i in range(out.size):
        c, f = ints[i], floats[i]  # the signal's layout (lists uncompiled: Python ints and floats)
        x = float(_get(data, c[AT], c[WIDTH], c[SIGNED])) * f[SCALE] + f[OFFSET]
        out[i] = x
        if c[CHECKED] and not (f[LO] <= x <= f[HI]):
            return i
    return OK


@jit
def check_rows(frames, ints, floats, crc_at, crc_init, counter0, out):
    """Check and decode a burst's frames of one message, a row each of ``frames`` (rows ×
    length, ``uint8``): row ``j``'s CRC over its first ``crc_at`` bytes from ``crc_init``, its
    end-to-end counter against ``(counter0 + j) & 0xFFFF``, its data signals decoded into
    ``out[j]`` as :func:`receive` decodes them and range-checked as it checks them.  Returns
    :data:`OK`, or the first row that fails any of these (the caller then checks the frames
    one by one, which names the reason)."""
    rows, n = out.shape
    for j in range(rows):
        f = frames[j]
        if crc(f, crc_at, crc_init, CRC_TABLE) != (int(f[crc_at]) | (int(f[crc_at + 1]) << 8)):
            return j
        if (int(f[crc_at - 2]) | (int(f[crc_at - 1]) << 8)) != ((counter0 + j) & 0xFFFF):
            return j
        for i in range(n):
            c, s = ints[i], floats[i]
            x = float(_get(f, c[AT], c[WIDTH], c[SIGNED])) * s[SCALE] + s[OFFSET]
            out[j, i] = x
            if c[CHECKED] and not (s[LO] <= x <= s[HI]):
                return j
    return OK


@warm_once(seal_rows, receive, check_rows)
def warm() -> dict:
    """Compile (or load) both kernels with the codec's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    ints = np.zeros((1, 8), dtype=np.int64)
    ints[0, WIDTH] = 4
    ints, floats = layout(ints), layout(np.array([[0.0, 1.0, 0.0, 1.0]]))
    out = np.zeros((1, 8), dtype=np.uint8)
    seal_rows(np.zeros((1, 1)), 0, ints, floats, 6, 0xFFFF, out)
    receive(bytearray(8), ints, floats, np.zeros(1))
    check_rows(out, ints, floats, 6, 0xFFFF, 0, np.zeros((1, 1)))
