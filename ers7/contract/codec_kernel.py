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

import numpy as np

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


@jit
def crc(data, n, init, table):
    """``binascii.crc_hqx(bytes(data[:n]), init)`` (``table``: :data:`CRC_TABLE`)."""
    c = np.int64(init)
    for i in range(n):
        c = ((c << 8) & 0xFFFF) ^ np.int64(table[((c >> 8) ^ data[i]) & 0xFF])
    return c


@jit
def _put(out, at, width, raw):
    """``raw`` as a little-endian integer of ``width`` bytes at ``out[at:]`` (two's complement)."""
    u = raw & ((1 << (8 * width)) - 1) if width < 8 else raw
    for k in range(width):
        out[at + k] = (u >> (8 * k)) & 0xFF


#: columns of a message's integer layout (rows: its data signals in payload order)
AT, WIDTH, SIGNED, IDENT, RAW_CHECKED, CHECKED, RAW_LO, RAW_HI = range(8)
#: columns of its float layout
LO, HI, OFFSET, SCALE = range(4)


@jit
def seal_rows(values, counter0, ints, floats, crc_at, crc_init, out):
    """Encode row ``j`` of ``values`` (data signals in payload order) into ``out[j]`` with
    end-to-end counter ``(counter0 + j) & 0xFFFF`` and its CRC over ``out[j, :crc_at]`` from
    ``crc_init``.  ``ints`` and ``floats`` are the message's layout, a row a signal (the columns
    above).  Returns :data:`OK`, or ``2 * (j * n + i) + kind`` for the first failing signal ``i``
    of row ``j`` in the generated code's order: ``kind`` 0 outside ``[lo, hi]``, 1 outside the
    raw range."""
    rows, n = values.shape
    for j in range(rows):
        o = out[j]
        for i in range(n):
            v = values[j, i]
            if not (floats[i, LO] <= v <= floats[i, HI]):  # also refuses NaN
                return 2 * (j * n + i)
            if ints[i, IDENT]:
                r = np.int64(np.rint(v))
            else:
                r = np.int64(np.rint((v - floats[i, OFFSET]) / floats[i, SCALE]))
            if ints[i, RAW_CHECKED] and not (ints[i, RAW_LO] <= r <= ints[i, RAW_HI]):
                return 2 * (j * n + i) + 1
            _put(o, ints[i, AT], ints[i, WIDTH], r)
        _put(o, crc_at - 2, 2, (counter0 + j) & 0xFFFF)
        _put(o, crc_at, 2, crc(o, crc_at, crc_init, CRC_TABLE))
    return OK


@jit
def _get(data, at, width, signed):
    """The little-endian integer of ``width`` bytes at ``data[at:]``."""
    u = np.int64(0)
    for k in range(width):
        u |= np.int64(data[at + k]) << (8 * k)
    if signed and width < 8 and u >= (np.int64(1) << (8 * width - 1)):
        u -= np.int64(1) << (8 * width)
    return u


@jit
def receive(data, ints, floats, out):
    """Decode a frame's data signals into ``out`` (``raw * scale + offset``); returns :data:`OK`
    or the first signal outside ``[lo, hi]`` among the ``CHECKED`` ones."""
    n = out.size
    for i in range(n):
        out[i] = np.float64(_get(data, ints[i, AT], ints[i, WIDTH], ints[i, SIGNED])) * floats[i, SCALE] \
            + floats[i, OFFSET]
    for i in range(n):
        if ints[i, CHECKED] and not (floats[i, LO] <= out[i] <= floats[i, HI]):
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
        if crc(f, crc_at, crc_init, CRC_TABLE) != (np.int64(f[crc_at]) | (np.int64(f[crc_at + 1]) << 8)):
            return j
        if (np.int64(f[crc_at - 2]) | (np.int64(f[crc_at - 1]) << 8)) != ((counter0 + j) & 0xFFFF):
            return j
        for i in range(n):
            out[j, i] = np.float64(_get(f, ints[i, AT], ints[i, WIDTH], ints[i, SIGNED])) * floats[i, SCALE] \
                + floats[i, OFFSET]
        for i in range(n):
            if ints[i, CHECKED] and not (floats[i, LO] <= out[j, i] <= floats[i, HI]):
                return j
    return OK


@warm_once(seal_rows, receive, check_rows)
def warm() -> dict:
    """Compile (or load) both kernels with the codec's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call, as :func:`fieldsim.body_kernel.warm`."""
    ints = np.zeros((1, 8), dtype=np.int64)
    ints[0, WIDTH] = 4
    floats = np.array([[0.0, 1.0, 0.0, 1.0]])
    out = np.zeros((1, 8), dtype=np.uint8)
    seal_rows(np.zeros((1, 1)), 0, ints, floats, 6, 0xFFFF, out)
    receive(bytearray(8), ints, floats, np.zeros(1))
    check_rows(out, ints, floats, 6, 0xFFFF, 0, np.zeros((1, 1)))
