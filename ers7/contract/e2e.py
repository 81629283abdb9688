"""End-to-end protection of every frame, on the model of AUTOSAR E2E: a rolling counter and a CRC.

Every message of the contract (DBC ``ers7-3``) ends with two 16-bit signals: ``e2e_counter``,
which its sender raises by one per frame of that message ID (wrapping 65535 -> 0), and
``e2e_crc``, a CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no
final XOR -- AUTOSAR's ``Crc_CalculateCRC16``, the CRC of E2E profile 5) over the frame ID as two
little-endian bytes (the "data ID") followed by every payload byte before the CRC.  Python's
``binascii.crc_hqx`` computes exactly this in C; the ID is folded into a per-message initial
value, so a frame costs one call (about 0.15 us for 46 bytes).

The receiver's rule (:class:`CounterCheck`, per message ID; every ID has one sender):

* the first frame of an ID with a good CRC is accepted, whatever its counter;
* then ``delta = (counter - last accepted) mod 65536``: 1 is the expected next frame; 2 ..
  :data:`MAX_DELTA` is accepted too, after ``delta - 1`` genuinely lost frames (counted in
  ``frames_lost``); 0 is ``repeated_counter``; 32768 and above is ``old_counter`` (a frame from
  the past: replayed or stale); anything else is ``counter_jump``;
* a rejected frame never moves the receiver's counter, so one stale or forged frame costs
  nothing but itself, and a replayed sequence of old frames cannot take the stream over;
* a sender that restarted (its counters start again at 0), or a gap longer than
  :data:`MAX_DELTA` frames, is heard again after the receiver's supervision has declared the peer
  lost (:meth:`CounterCheck.forget`): the runtime's link loss (no valid body frame for
  ``link_timeout_s``), the body's lockstep timeout (no ``BufferDone`` for ``lockstep_timeout_s``).
  The peer's next frames then count as first frames.  A resynchronisation on content alone (so
  many frames in sequence) would let a replayed recording of a few frames take over a live
  stream; silence is the one thing a replay cannot fake while the true sender talks.

This protects against random and corrupted frames, frames injected without knowledge of the
counter and CRC, and stale replays.  It does not protect against a sender that knows the CRC (it
is public, in the DBC): the CRC is not a MAC, and there is no key and no freshness value as in
AUTOSAR SecOC.

>>> crc(0x010, b"123456789") == crc_ccitt_false(b"\\x10\\x00123456789")
True
"""

from __future__ import annotations

from binascii import crc_hqx

#: The two signals every protected message ends with, in payload order.
E2E_SIGNALS = ("e2e_counter", "e2e_crc")
COUNTER_MOD = 1 << 16
#: Largest accepted counter step: up to MAX_DELTA - 1 lost frames in a row are taken as genuine
#: loss (2 s of 8 ms frames, 8 s of Syncs; the runtime declares link loss after 0.5 s).
MAX_DELTA = 256

#: Rejection reasons of the end-to-end check, in the order they are tested.
E2E_REASONS = ("bad_crc", "repeated_counter", "old_counter", "counter_jump")


def crc_ccitt_false(data: bytes, value: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``binascii.crc_hqx`` with initial value 0xFFFF)."""
    return crc_hqx(data, value)


def crc_init(frame_id: int) -> int:
    """The CRC's running value after the frame ID's two little-endian bytes: the per-message
    initial value of the payload's CRC."""
    return crc_hqx(frame_id.to_bytes(2, "little"), 0xFFFF)


def crc(frame_id: int, body: bytes) -> int:
    """The ``e2e_crc`` of a frame with ID ``frame_id`` whose payload before the CRC is ``body``."""
    return crc_hqx(body, crc_init(frame_id))


class CounterCheck:
    """The receiver's counter rule for every message ID (see the module docstring).

    ``last`` maps a frame ID to its last accepted counter.  :meth:`accept` is the slow path,
    called only when a counter is not the expected next one: the validator tests that inline.
    """

    __slots__ = ("last", "frames_lost", "resets")

    def __init__(self) -> None:
        self.last: dict[int, int] = {}
        self.frames_lost = 0  # frames a counter step skipped: lost on the way (delta - 1 each)
        self.resets = 0  # times the supervision forgot a lost peer's counters

    def accept(self, frame_id: int, counter: int) -> str | None:
        """Decide a frame whose counter is not ``last + 1``: None if it is accepted (and the
        state follows it), else its rejection reason."""
        last = self.last.get(frame_id)
        if last is None:
            self.last[frame_id] = counter
            return None
        delta = (counter - last) % COUNTER_MOD
        if 1 <= delta <= MAX_DELTA:
            self.frames_lost += delta - 1
            self.last[frame_id] = counter
            return None
        if delta == 0:
            return "repeated_counter"
        return "old_counter" if delta >= COUNTER_MOD // 2 else "counter_jump"

    def forget(self) -> None:
        """The peer was declared lost: its next frame of every ID counts as a first frame."""
        if self.last:
            self.last.clear()
            self.resets += 1
