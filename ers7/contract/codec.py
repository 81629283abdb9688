"""A precompiled codec for the bus contract, byte-identical to cantools.

cantools decodes a 48-byte frame in tens of microseconds; the motion loop needs several per 8 ms
tick at 40x real time, so the hot path uses ``struct`` formats compiled once from the DBC.  Every
signal in ``ers7.dbc`` is a byte-aligned little-endian integer, which is what makes a plain
``struct`` format exact; :class:`FrameCodec` refuses a database that breaks that rule.
``tests/ers7/test_codec.py`` proves with hypothesis that encode and decode agree with cantools for
every message, and that invalid input raises a :class:`~ers7.errors.CodecError`.

>>> from ers7.contract import load_database
>>> codec = FrameCodec(load_database())
>>> data = codec.seal("BufferDone", (7,), 3)       # the data signals; counter 3, the CRC appended
>>> codec.decode(codec.frame_id("BufferDone"), data)
{'tick': 7, 'e2e_counter': 3, 'e2e_crc': 51614}
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from binascii import crc_hqx

from ers7.contract.e2e import E2E_SIGNALS, crc_init
from ers7.errors import CodecError, FrameLengthError, SignalRangeError, UnknownFrameError

_CRC = struct.Struct("<H")

_STRUCT_CHAR = {(8, False): "B", (8, True): "b", (16, False): "H", (16, True): "h",
                (32, False): "I", (32, True): "i", (64, False): "Q", (64, True): "q"}


@dataclass(frozen=True)
class CompiledMessage:
    """One message of the contract, compiled to a ``struct`` layout, with an encoder and a
    decoder generated for it (straight-line code: no per-signal loop on the hot path)."""

    frame_id: int
    name: str
    length: int
    senders: tuple[str, ...]
    signal_names: tuple[str, ...]  # in payload order
    scales: tuple[float, ...]
    offsets: tuple[float, ...]
    minimums: tuple[float, ...]
    maximums: tuple[float, ...]
    raw_minimums: tuple[int, ...]
    raw_maximums: tuple[int, ...]
    layout: struct.Struct
    #: end-to-end protection: the last two signals are ``e2e_counter`` and ``e2e_crc``, the CRC
    #: in the frame's last two bytes, over its ID and the ``crc_at`` bytes before it
    e2e: bool = False
    crc_at: int = 0
    crc_init: int = 0
    encoder: Callable = field(default=None, repr=False, compare=False)
    decoder: Callable = field(default=None, repr=False, compare=False)
    sealer: Callable = field(default=None, repr=False, compare=False)  # (data values, counter) -> bytes
    receiver: Callable = field(default=None, repr=False, compare=False)  # bytes -> data values

    def __post_init__(self) -> None:
        object.__setattr__(self, "encoder", _generate_encoder(self))
        object.__setattr__(self, "decoder", _generate_decoder(self))
        if self.e2e:
            object.__setattr__(self, "sealer", _generate_encoder(self, seal=True))
            object.__setattr__(self, "receiver", _generate_decoder(self, receive=True))

    def rows(self) -> RowCodec:
        """This message's :class:`RowCodec` (built on first use: building one may load numba)."""
        rc = self.__dict__.get("_rows")
        if rc is None:
            rc = RowCodec(self)
            object.__setattr__(self, "_rows", rc)
        return rc


def _identity(m: CompiledMessage, i: int) -> bool:
    """Signal ``i`` encodes as ``round(value)``. cantools: ``round((value - offset) / scale)``
    for integer signals (banker's rounding); with scale 1 and offset 0 that is ``round(value)``
    exactly (for ``|value| < 2**53``, where every float and int is exact)."""
    lo, hi = m.minimums[i], m.maximums[i]
    return m.scales[i] == 1.0 and m.offsets[i] == 0.0 and max(abs(lo), abs(hi)) < 2.0 ** 53


def _range_fits_raw(m: CompiledMessage, i: int) -> bool:
    """Every value of signal ``i``'s [minimum, maximum] encodes inside its raw range: the
    mapping and ``round`` are monotone, so the raw check cannot fail and is left out (every
    signal of the shipped DBC)."""
    lo, hi, o, sc = m.minimums[i], m.maximums[i], m.offsets[i], m.scales[i]
    return (sc > 0 and math.isfinite(lo) and math.isfinite(hi)
            and round((lo - o) / sc) >= m.raw_minimums[i] and round((hi - o) / sc) <= m.raw_maximums[i])


def _raw_decodes_in_range(m: CompiledMessage, i: int) -> bool:
    """Every raw value of signal ``i`` decodes inside its [minimum, maximum]: ``r * s + o`` is
    monotone in ``r``, so the raw range's two ends bound it, and the decoder's check is left out
    (22 of the shipped DBC's 70 data signals)."""
    o, sc = m.offsets[i], m.scales[i]
    ends = sorted((m.raw_minimums[i] * sc + o, m.raw_maximums[i] * sc + o))
    return m.minimums[i] <= ends[0] and ends[1] <= m.maximums[i]


def _generate_encoder(m: CompiledMessage, seal: bool = False) -> Callable:
    """``encode(values) -> bytes`` for one message: the checks and arithmetic of
    :meth:`FrameCodec.encode_values` unrolled per signal, in the same order, same errors.

    With ``seal``, ``seal(values, counter) -> bytes`` instead: ``values`` are the data signals
    only, and the end-to-end counter and CRC are appended (:mod:`ers7.contract.e2e`)."""
    n = len(m.signal_names) - (2 if seal else 0)

    def count(values):
        raise CodecError(f"message {m.name}: {len(values)} values given, {n} signals expected")

    def out_of_range(i, v):
        raise SignalRangeError(f"message {m.name}: signal {m.signal_names[i]} = {v!r} is outside "
                               f"[{m.minimums[i]}, {m.maximums[i]}]")

    def out_of_raw(i, v):
        raise SignalRangeError(f"message {m.name}: signal {m.signal_names[i]} = {v!r} does not fit its "
                               f"raw range [{m.raw_minimums[i]}, {m.raw_maximums[i]}]")

    env = {"pack": m.layout.pack, "count": count, "out_of_range": out_of_range, "out_of_raw": out_of_raw}
    if seal:
        env.update({"pack_body": struct.Struct(m.layout.format[:-1]).pack, "pack_crc": _CRC.pack,
                    "crc": crc_hqx, "init": m.crc_init})
    lines = ["def seal(values, counter):" if seal else "def encode(values):",
             f"    if len(values) != {n}:", "        count(values)"]
    if n:
        lines.append(f"    {''.join(f'v{i}, ' for i in range(n))}= values")
    for i in range(n):
        lo, hi, o, sc = m.minimums[i], m.maximums[i], m.offsets[i], m.scales[i]
        env.update({f"lo{i}": lo, f"hi{i}": hi, f"o{i}": o,
                    f"s{i}": sc, f"rlo{i}": m.raw_minimums[i], f"rhi{i}": m.raw_maximums[i]})
        lines += [f"    if not (lo{i} <= v{i} <= hi{i}):  # also refuses NaN",
                  f"        out_of_range({i}, v{i})"]
        lines.append(f"    r{i} = round(v{i})" if _identity(m, i) else f"    r{i} = round((v{i} - o{i}) / s{i})")
        if not _range_fits_raw(m, i):
            lines += [f"    if not (rlo{i} <= r{i} <= rhi{i}):",
                      f"        out_of_raw({i}, v{i})"]
    if seal:
        # the counter comes from the sender's own count, not from outside: it needs no check
        lines += [f"    b = pack_body({''.join(f'r{i}, ' for i in range(n))}counter)",
                  "    return b + pack_crc(crc(b, init))"]
    else:
        lines.append(f"    return pack({', '.join(f'r{i}' for i in range(n))})")
    exec("\n".join(lines), env)  # noqa: S102 -- code generated from the DBC's own numbers
    return env["seal" if seal else "encode"]


def _generate_decoder(m: CompiledMessage, receive: bool = False) -> Callable:
    """``decode(data, check_ranges) -> values`` for one message (length already checked).

    With ``receive``, ``receive(data) -> values`` instead: the data signals only (the end-to-end
    counter and CRC, checked by the validator, left out), always range-checked."""
    n = len(m.signal_names) - (2 if receive else 0)

    def out_of_range(i, v):
        raise SignalRangeError(f"message {m.name}: signal {m.signal_names[i]} = {v!r} is outside "
                               f"[{m.minimums[i]}, {m.maximums[i]}]")

    env = {"unpack": m.layout.unpack, "out_of_range": out_of_range}
    raws = "".join(f"r{i}, " for i in range(n)) + ("_counter, _crc, " if receive else "")
    lines = ["def receive(data):" if receive else "def decode(data, check_ranges):",
             f"    {raws}= unpack(data)" if raws else "    unpack(data)",
             f"    vals = ({''.join(f'r{i} * s{i} + o{i}, ' for i in range(n))})"]
    if n:
        lines += ["    if True:" if receive else "    if check_ranges:",
                  f"        {''.join(f'v{i}, ' for i in range(n))}= vals"]
    for i in range(n):
        lo, hi, o, sc = m.minimums[i], m.maximums[i], m.offsets[i], m.scales[i]
        env.update({f"lo{i}": lo, f"hi{i}": hi, f"o{i}": o, f"s{i}": sc})
        if not _raw_decodes_in_range(m, i):
            lines += [f"        if not (lo{i} <= v{i} <= hi{i}):", f"            out_of_range({i}, v{i})"]
    lines.append("    return vals")
    exec("\n".join(lines), env)  # noqa: S102 -- code generated from the DBC's own numbers
    return env["receive" if receive else "decode"]


class RowCodec:
    """A protected message's frames as rows of a float array: a buffer's frames of the message
    sealed in one call, a received frame decoded into an array.

    The bytes and values are the generated code's (:meth:`CompiledMessage.sealer`,
    :meth:`CompiledMessage.receiver`), and so are its errors, computed by the kernels of
    :mod:`ers7.contract.codec_kernel` (compiled, or plain Python under ``ERS7_COMPILED=0``).
    One departure, on the error path only: a row that fails to encode raises before any row of
    the call is returned, where a frame-by-frame sender would have sent the rows before it.
    Built by :meth:`CompiledMessage.rows`.
    """

    def __init__(self, m: CompiledMessage) -> None:
        import numpy as np  # noqa: PLC0415 -- the codec itself needs no numpy

        from ers7.contract import codec_kernel  # noqa: PLC0415 -- loads numba (unless ERS7_COMPILED=0)

        if not m.e2e:
            raise CodecError(f"message {m.name} carries no end-to-end protection")
        self.message = m
        self.n = len(m.signal_names) - 2  # the data signals
        self._np = np
        n, fmt = self.n, m.layout.format[1:]
        at, width, signed, pos = [], [], [], 0
        for ch in fmt:  # the layout: pad bytes, then one struct character a signal
            if ch == "x":
                pos += 1
                continue
            w = struct.calcsize("<" + ch)
            at.append(pos)
            width.append(w)
            signed.append(ch.islower())
            pos += w
        for i in range(n):
            if width[i] == 8 and (m.raw_maximums[i] >= 2 ** 53 or m.raw_minimums[i] <= -2 ** 53):
                # a 64-bit raw value is not exact as a float: a row of floats would round it
                raise CodecError(f"message {m.name}: signal {m.signal_names[i]} is 64 bits wide; "
                                 f"its rows cannot be floats")
        codec_kernel.warm()  # compiled or loaded now, not inside a buffer
        # the generated code's rules (_generate_encoder, _generate_decoder)
        ident = [_identity(m, i) for i in range(n)]
        raw_checked = [not _range_fits_raw(m, i) for i in range(n)]
        checked = [not _raw_decodes_in_range(m, i) for i in range(n)]
        k = codec_kernel
        self._k = k
        self._ints = np.zeros((n, 8), dtype=np.int64)
        for col, v in ((k.AT, at[:n]), (k.WIDTH, width[:n]), (k.SIGNED, signed[:n]), (k.IDENT, ident),
                       (k.RAW_CHECKED, raw_checked), (k.CHECKED, checked),
                       (k.RAW_LO, m.raw_minimums[:n]), (k.RAW_HI, m.raw_maximums[:n])):
            self._ints[:, col] = v
        self._floats = np.zeros((n, 4))
        for col, v in ((k.LO, m.minimums[:n]), (k.HI, m.maximums[:n]), (k.OFFSET, m.offsets[:n]),
                       (k.SCALE, m.scales[:n])):
            self._floats[:, col] = v
        self._ints, self._floats = k.layout(self._ints), k.layout(self._floats)

    def seal_rows(self, values, counter0: int):
        """``values`` (rows × data signals, float) as a ``uint8`` array of frames, row ``j`` with
        end-to-end counter ``(counter0 + j) & 0xFFFF``; raises the generated code's errors."""
        np, m = self._np, self.message
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != self.n:
            raise CodecError(f"message {m.name}: rows of shape {values.shape} given, "
                             f"(rows, {self.n}) expected")
        out = np.zeros((values.shape[0], m.length), dtype=np.uint8)  # the pad bytes stay 0
        flags = values.flags
        if not (flags.c_contiguous and flags.writeable):
            values = np.array(values, order="C")  # another layout would cost the kernel a compile
        err = self._k.seal_rows(values, counter0, self._ints, self._floats, m.crc_at, m.crc_init, out)
        if err != self._k.OK:
            j, i = divmod(err // 2, self.n)
            m.sealer(values[j].tolist(), 0)  # the generated code raises this row's error
            raise AssertionError(f"message {m.name}: the codec kernel refused row {j}, "
                                 f"the generated code did not")  # pragma: no cover
        return out

    def receive(self, data):
        """A frame's data signals (length already checked) as a float array; raises
        :class:`SignalRangeError` for a value outside its signal's range."""
        np = self._np
        if type(data) is not bytearray:  # a frame's data is one (can.Message makes it so); any
            data = bytearray(data)  # other buffer would cost the kernel a compile inside a buffer
        out = np.empty(self.n)
        if self._k.receive(data, self._ints, self._floats, out) != self._k.OK:
            self.message.receiver(data)  # the generated code raises the frame's error
            raise AssertionError(f"message {self.message.name}: the codec kernel refused a frame, "
                                 f"the generated code did not")  # pragma: no cover
        return out


    def check_rows(self, frames, counter0: int):
        """A burst's frames of this message (rows × length, ``uint8``) checked and decoded in
        one call: their data signals as a float array (rows × data signals) if every row's CRC
        is right, row ``j`` carries end-to-end counter ``(counter0 + j) & 0xFFFF`` and every
        value lies in its range; else ``None`` (then check the frames one by one, which names
        what is wrong)."""
        m = self.message
        out = self._np.empty((frames.shape[0], self.n))
        if self._k.check_rows(frames, self._ints, self._floats, m.crc_at, m.crc_init, counter0, out) != self._k.OK:
            return None
        return out


def _compile(message) -> CompiledMessage:
    fields = sorted(message.signals, key=lambda s: s.start)
    fmt, pos = "<", 0
    for s in fields:
        if s.byte_order != "little_endian" or s.start % 8 or (s.length, s.is_signed) not in _STRUCT_CHAR:
            raise CodecError(f"signal {message.name}.{s.name} is not a byte-aligned little-endian "
                             f"8/16/32/64-bit integer; the precompiled codec cannot represent it")
        if s.conversion.is_float:
            # a value table (choices) only names integers; the codec returns the integers
            raise CodecError(f"signal {message.name}.{s.name} uses float values, "
                             f"which the precompiled codec does not support")
        start_byte = s.start // 8
        if start_byte < pos:
            raise CodecError(f"signal {message.name}.{s.name} overlaps the previous signal")
        fmt += "x" * (start_byte - pos) + _STRUCT_CHAR[(s.length, s.is_signed)]
        pos = start_byte + s.length // 8
    if pos > message.length:
        raise CodecError(f"message {message.name}: signals run past its {message.length} bytes")
    fmt += "x" * (message.length - pos)
    raw_bounds = [(-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed
                  else (0, (1 << s.length) - 1) for s in fields]
    names = [s.name for s in fields]
    e2e = E2E_SIGNALS[0] in names or E2E_SIGNALS[1] in names
    if e2e and not (tuple(names[-2:]) == E2E_SIGNALS and fields[-1].start // 8 == message.length - 2
                    and fields[-2].start // 8 == message.length - 4 and fields[-1].length == 16
                    and fields[-2].length == 16):
        raise CodecError(f"message {message.name}: the end-to-end signals must be the last four bytes, "
                         f"{E2E_SIGNALS[0]} (16 bits) then {E2E_SIGNALS[1]} (16 bits)")
    return CompiledMessage(
        frame_id=message.frame_id,
        name=message.name,
        length=message.length,
        senders=tuple(message.senders),
        signal_names=tuple(s.name for s in fields),
        scales=tuple(s.scale for s in fields),
        offsets=tuple(s.offset for s in fields),
        minimums=tuple(s.minimum if s.minimum is not None else float("-inf") for s in fields),
        maximums=tuple(s.maximum if s.maximum is not None else float("inf") for s in fields),
        raw_minimums=tuple(b[0] for b in raw_bounds),
        raw_maximums=tuple(b[1] for b in raw_bounds),
        layout=struct.Struct(fmt),
        e2e=e2e,
        crc_at=message.length - 2 if e2e else 0,
        crc_init=crc_init(message.frame_id) if e2e else 0,
    )


class FrameCodec:
    """Encode and decode the contract's frames with precompiled ``struct`` layouts.

    Values are physical (scaled) numbers, as in cantools.  Encoding checks every value against
    the signal's [minimum, maximum] like cantools' strict mode; decoding checks the payload
    length and, with ``check_ranges=True``, the decoded values.  Errors name the message, the
    signal, the bound and the value.
    """

    def __init__(self, database) -> None:
        self._by_id: dict[int, CompiledMessage] = {}
        self._by_name: dict[str, CompiledMessage] = {}
        for m in database.messages:
            c = _compile(m)
            self._by_id[c.frame_id] = c
            self._by_name[c.name] = c

    @property
    def messages(self) -> tuple[CompiledMessage, ...]:
        return tuple(self._by_id.values())

    def message(self, name_or_id: str | int) -> CompiledMessage:
        """The compiled message by name or frame ID; raises :class:`UnknownFrameError`."""
        table = self._by_name if isinstance(name_or_id, str) else self._by_id
        try:
            return table[name_or_id]
        except KeyError:
            shown = name_or_id if isinstance(name_or_id, str) else f"0x{name_or_id:03X}"
            valid = ", ".join(sorted(self._by_name))
            raise UnknownFrameError(f"frame {shown!s} is not in the bus contract; known: {valid}") from None

    def frame_id(self, name: str) -> int:
        return self.message(name).frame_id

    def knows(self, frame_id: int) -> bool:
        return frame_id in self._by_id

    # --- encoding --------------------------------------------------------------------------
    def encode(self, name_or_id: str | int, values: Mapping[str, float]) -> bytes:
        """Encode a mapping of physical values, as ``cantools`` ``Message.encode`` does."""
        m = self.message(name_or_id)
        try:
            ordered = [values[n] for n in m.signal_names]
        except KeyError as e:
            raise CodecError(f"message {m.name}: missing signal {e.args[0]!r}") from None
        return self.encode_values(m, ordered)

    def encode_values(self, m: CompiledMessage | str | int, values: Sequence[float]) -> bytes:
        """Encode physical values given in payload order (the fast path).

        Every value is checked against its signal's [minimum, maximum] (NaN is refused) and
        its raw value against the field's range; cantools rounds ``(value - offset) / scale``
        half to even, and so does this.
        """
        if not isinstance(m, CompiledMessage):
            m = self.message(m)
        return m.encoder(values)

    def seal(self, name_or_id: str | int, values: Sequence[float], counter: int) -> bytes:
        """Encode a protected message's data values (payload order, without ``e2e_counter`` and
        ``e2e_crc``) with end-to-end ``counter`` (0..65535) and the CRC appended."""
        m = self.message(name_or_id)
        if not m.e2e:
            raise CodecError(f"message {m.name} carries no end-to-end protection")
        if not (isinstance(counter, int) and 0 <= counter <= 0xFFFF):
            raise CodecError(f"message {m.name}: end-to-end counter {counter!r} is outside [0, 65535]")
        return m.sealer(values, counter)

    # --- decoding --------------------------------------------------------------------------
    def decode_values(self, frame_id: int, data: bytes | bytearray | memoryview,
                      check_ranges: bool = False) -> tuple[float, ...]:
        """Physical values in payload order; raises :class:`CodecError` subclasses."""
        m = self._by_id.get(frame_id)
        if m is None:
            self.message(frame_id)  # raises UnknownFrameError with the list of known frames
        if len(data) != m.length:
            raise FrameLengthError(f"message {m.name} (0x{frame_id:03X}): payload of {len(data)} "
                                   f"bytes, the contract says {m.length}")
        return m.decoder(data, check_ranges)

    def decode(self, frame_id: int, data: bytes | bytearray | memoryview,
               check_ranges: bool = False) -> dict[str, float]:
        """Decode to a ``{signal: physical value}`` dict, as ``cantools`` does."""
        m = self.message(frame_id)
        return dict(zip(m.signal_names, self.decode_values(frame_id, data, check_ranges)))
