"""The camera's shared-memory ring of frame slots, announced on the bus by ``FrameReady``.

Both sides use this module (the runtime may import ``ers7``, never ``fieldsim``).  One
``multiprocessing.shared_memory`` block holds a ring header and ``n_slots`` slots; each slot is a
64-byte header and one frame's payload.  The camera writes frame ``seq`` (1, 2, ...) into slot
``seq % n_slots`` and announces ``FrameReady(seq, slot, capture_time_us)``; the reader copies
the slot out and checks it.  The same object and the same path serve in process (both sides
hold one :class:`FrameRing`) and across processes (the reader attaches by name).

Slot header (little endian): ``begin_seq u64 | seq u64 | size u32 | pad u32 | capture_time_us
u64 | crc32 u32 | pad u32 | end_seq u64 | pad``, ``crc32`` being zlib's CRC-32 of the payload.
A *seqlock*: the writer first sets ``begin_seq`` to :data:`WRITING`, writes payload and fields,
then ``end_seq`` and finally ``begin_seq`` to the frame's seq.  The reader reads ``begin_seq``,
copies payload and fields, re-reads both seqs and checks the CRC; a frame is used only when
``begin == end == announced seq``, the size is the ring's and the CRC matches.  Anything else is
dropped and counted by reason (:class:`RingStats`): ``torn`` (written while read), ``stale``
(the slot already holds a newer frame: the reader fell behind), ``bad_seq`` (the slot holds
another frame), ``bad_size``, ``bad_checksum``, ``bad_slot`` (the announced slot does not match
seq), and ``missed`` (announced sequence numbers skipped).  x86 keeps stores in order, and the
CRC catches what the seqlock alone could miss.

**Owner.** The ring header names the process that created it (pid and, on Linux, its start
time, so a reused pid is not mistaken for it).  :meth:`FrameRing.attach` refuses a block that
another user owns or others may write, and a ring whose owner is no longer running (a stale ring
left by a crash: its frames are not the camera's); :meth:`FrameRing.remove_stale` unlinks a stale
ring of a name and refuses to touch one that a live process owns, or a block that is not a ring.

>>> with FrameRing.create(n_slots=2, frame_shape=(2, 3, 3)) as ring:
...     seq, slot = ring.write(np.full((2, 3, 3), 7, np.uint8), capture_time_us=1000)
...     f = ring.read(seq, slot)
...     (seq, slot, int(f.image[0, 0, 0]), f.capture_time_us)
(1, 1, 7, 1000)
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from multiprocessing import shared_memory

import numpy as np

from ers7.errors import ConfigError, Ers7Error

try:  # ISA-L's CRC-32 (carry-less multiply): zlib's checksum, the same value, ~12x faster a frame
    from isal.isal_zlib import crc32
except ImportError:  # the optional `fast` extra (pip install ers7[fast]); without it zlib's, the same value
    from zlib import crc32

MAGIC = b"ERS7RING"
VERSION = 2
WRITING = 0xFFFF_FFFF_FFFF_FFFF
# magic, version, n_slots, slot_bytes, payload, h, w, owner pid, owner start (clock ticks since boot)
_RING_HEAD = struct.Struct("<8sHHIIIIIQ")
_RING_HEAD_BYTES = 64
_SLOT_HEAD = struct.Struct("<QQIIQIIQ")
_SLOT_HEAD_BYTES = 64
DEFAULT_SHAPE = (160, 208, 3)
MAX_SLOTS = 64  # FrameReady.slot is 0..63 in the DBC


class FrameRingError(Ers7Error):
    """The ring cannot be created or attached (bad name, size or foreign block)."""


def _start_ticks(pid: int) -> int:
    """The process's start time in clock ticks since boot (0 where /proc cannot tell)."""
    try:
        stat = open(f"/proc/{pid}/stat", "rb").read()
    except OSError:
        return 0
    # the command name may hold spaces and parentheses: fields follow the last ')'
    return int(stat[stat.rindex(b")") + 2:].split()[19])


def process_alive(pid: int, start_ticks: int = 0) -> bool:
    """Whether process ``pid`` runs (and, given ``start_ticks``, is the one that started then)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # it exists, as another user
    return not start_ticks or _start_ticks(pid) in (0, start_ticks)


_OWNER_OFFSET = 28  # the owner's pid in the ring header


def _untrack(shm: shared_memory.SharedMemory) -> None:
    """Python < 3.13 registers attached blocks with the resource tracker, which would unlink the
    camera's block when this process exits; only the creator owns it."""
    try:
        from multiprocessing import resource_tracker
        resource_tracker.unregister(shm._name, "shared_memory")  # noqa: SLF001
    except Exception:  # noqa: BLE001 -- best effort: a tracker that never knew is fine
        pass


def _track(shm: shared_memory.SharedMemory) -> None:
    try:
        from multiprocessing import resource_tracker
        resource_tracker.register(shm._name, "shared_memory")  # noqa: SLF001
    except Exception:  # noqa: BLE001 -- best effort, as above
        pass


def _check_block_owner(shm: shared_memory.SharedMemory) -> None:
    """Refuse a block that another user owns, or that others than its owner may write."""
    fd = getattr(shm, "_fd", -1)  # POSIX shared memory keeps its descriptor here
    if fd < 0:
        return
    st = os.fstat(fd)
    if st.st_uid != os.geteuid():
        raise FrameRingError(f"shared memory {shm.name!r} belongs to uid {st.st_uid}, not to this user "
                             f"({os.geteuid()}): not attaching")
    if st.st_mode & 0o022:
        raise FrameRingError(f"shared memory {shm.name!r} is writable by others (mode {st.st_mode & 0o777:o}): "
                             f"not attaching")


@dataclass
class RingStats:
    """Frames written and read, and frames dropped by reason."""

    written: int = 0
    read: int = 0
    dropped: dict = field(default_factory=dict)

    def drop(self, reason: str, n: int = 1) -> None:
        self.dropped[reason] = self.dropped.get(reason, 0) + n

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


@dataclass(frozen=True)
class RingFrame:
    seq: int
    slot: int
    capture_time_us: int
    image: np.ndarray


class FrameRing:
    """A ring of frame slots in shared memory (see the module docstring).  A context manager;
    ``close()`` is idempotent and unlinks the block when this object created it."""

    def __init__(self, shm: shared_memory.SharedMemory, owner: bool, checksum: bool = True) -> None:
        self._shm = shm
        self.owner = owner
        self.checksum = checksum
        self._closed = False
        if len(shm.buf) < _RING_HEAD_BYTES:
            shm.close()
            raise FrameRingError(f"shared memory {shm.name!r} is {len(shm.buf)} bytes: not a frame ring")
        magic, version = struct.unpack_from("<8sH", shm.buf, 0)
        if magic != MAGIC:
            shm.close()
            raise FrameRingError(f"shared memory {shm.name!r} is not a frame ring (magic {magic!r})")
        if version != VERSION:
            shm.close()
            raise FrameRingError(f"frame ring {shm.name!r} has version {version}, expected {VERSION}")
        _, _, n, slot_bytes, payload, h, w, self.owner_pid, self.owner_start = _RING_HEAD.unpack_from(shm.buf, 0)
        self.n_slots, self.slot_bytes, self.payload_bytes = n, slot_bytes, payload
        self.frame_shape = (h, w, payload // (h * w)) if h * w else (payload,)
        if len(shm.buf) < _RING_HEAD_BYTES + n * slot_bytes:
            shm.close()
            raise FrameRingError(f"frame ring {shm.name!r} is {len(shm.buf)} bytes, its header "
                                 f"promises {_RING_HEAD_BYTES + n * slot_bytes}")
        self.stats = RingStats()
        self._next_seq = 1
        self._last_announced = 0

    # --- lifecycle ---------------------------------------------------------------------------
    @classmethod
    def create(cls, name: str | None = None, n_slots: int = 4,
               frame_shape: tuple[int, int, int] = DEFAULT_SHAPE, checksum: bool = True) -> "FrameRing":
        """A new ring (the camera's side).  Raises ``ConfigError`` for a bad slot count or shape."""
        if not (isinstance(n_slots, int) and 2 <= n_slots <= MAX_SLOTS):
            raise ConfigError(f"n_slots must be an integer in [2, {MAX_SLOTS}], got {n_slots!r}")
        if len(frame_shape) != 3 or not all(isinstance(v, int) and v > 0 for v in frame_shape):
            raise ConfigError(f"frame_shape must be three positive integers, got {frame_shape!r}")
        h, w, ch = frame_shape
        payload = h * w * ch
        slot_bytes = _SLOT_HEAD_BYTES + (payload + 63) // 64 * 64
        try:
            shm = shared_memory.SharedMemory(name=name, create=True,
                                             size=_RING_HEAD_BYTES + n_slots * slot_bytes)
        except (FileExistsError, OSError, ValueError) as e:
            raise FrameRingError(f"cannot create frame ring {name!r}: {e}") from e
        shm.buf[:_RING_HEAD_BYTES] = bytes(_RING_HEAD_BYTES)
        pid = os.getpid()
        _RING_HEAD.pack_into(shm.buf, 0, MAGIC, VERSION, n_slots, slot_bytes, payload, h, w, pid, _start_ticks(pid))
        for k in range(n_slots):
            off = _RING_HEAD_BYTES + k * slot_bytes
            shm.buf[off:off + _SLOT_HEAD_BYTES] = bytes(_SLOT_HEAD_BYTES)
        return cls(shm, owner=True, checksum=checksum)

    @classmethod
    def attach(cls, name: str, checksum: bool = True) -> "FrameRing":
        """Attach to an existing ring by name (the reader's side, in any process).  Raises
        :class:`FrameRingError` when there is none, or it is not this user's, others may write
        it, it is not a frame ring, or its owner is not running (a stale ring)."""
        ring = cls._open(name, checksum)
        if not ring.owner_alive():
            ring.close()
            raise FrameRingError(f"frame ring {name!r} was made by process {ring.owner_pid}, which is not running: "
                                 f"a stale ring left by a crash (the simulator removes it when it starts)")
        return ring

    @classmethod
    def remove_stale(cls, name: str) -> int | None:
        """Unlink the ring ``name`` if its owner is gone; returns that owner's pid, or None when
        there is no such block.  Raises :class:`FrameRingError`, touching nothing, when a live
        process owns it, or the block is not a frame ring or not this user's."""
        try:
            ring = cls._open(name, True)
        except FrameRingError as e:
            if isinstance(e.__cause__, FileNotFoundError):
                return None
            raise FrameRingError(f"{e}; not removing it (remove /dev/shm/{name} by hand if it is yours "
                                 f"and unused)") from e
        try:
            if ring.owner_alive():
                raise FrameRingError(f"frame ring {name!r} is in use by process {ring.owner_pid} (another "
                                     f"simulator on this bus?); not removing it")
            pid = ring.owner_pid
            _track(ring._shm)  # noqa: SLF001 -- unlink() untracks it again
            try:
                ring._shm.unlink()  # noqa: SLF001 -- the stale block of a dead owner
            except FileNotFoundError:
                pass
            return pid
        finally:
            ring.close()

    def owner_alive(self) -> bool:
        """Whether the process that created this ring still runs."""
        return process_alive(self.owner_pid, self.owner_start)

    @classmethod
    def _open(cls, name: str, checksum: bool) -> "FrameRing":
        try:
            shm = shared_memory.SharedMemory(name=name, create=False)
        except (FileNotFoundError, OSError, ValueError) as e:
            raise FrameRingError(f"cannot attach to frame ring {name!r}: {e}") from e
        try:
            owner = struct.unpack_from("<I", shm.buf, _OWNER_OFFSET)[0] if len(shm.buf) >= _RING_HEAD_BYTES else 0
            if owner != os.getpid():
                _untrack(shm)
            _check_block_owner(shm)
        except BaseException:
            shm.close()
            raise
        return cls(shm, owner=False, checksum=checksum)

    @property
    def name(self) -> str:
        return self._shm.name

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._shm.close()
        if self.owner:
            try:
                self._shm.unlink()
            except FileNotFoundError:
                pass

    def __enter__(self) -> "FrameRing":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- slots -------------------------------------------------------------------------------
    def _slot_off(self, slot: int) -> int:
        return _RING_HEAD_BYTES + slot * self.slot_bytes

    def _payload(self, slot: int) -> memoryview:
        o = self._slot_off(slot) + _SLOT_HEAD_BYTES
        return self._shm.buf[o:o + self.payload_bytes]

    def write(self, image: np.ndarray, capture_time_us: int) -> tuple[int, int]:
        """Write the next frame; returns (seq, slot) to announce.  Raises ``ValueError`` for an
        image that is not the ring's uint8 shape or a negative time."""
        if self._closed:
            raise FrameRingError("write to a closed frame ring")
        if image.dtype != np.uint8 or image.shape != self.frame_shape:
            raise ValueError(f"frame must be uint8 {self.frame_shape}, got {image.dtype} {image.shape}")
        if not (isinstance(capture_time_us, (int, np.integer)) and capture_time_us >= 0):
            raise ValueError(f"capture_time_us must be a non-negative integer, got {capture_time_us!r}")
        seq = self._next_seq
        self._next_seq += 1
        slot = seq % self.n_slots
        o = self._slot_off(slot)
        buf = self._shm.buf
        struct.pack_into("<Q", buf, o, WRITING)
        data = np.ascontiguousarray(image).reshape(-1)
        self._payload(slot)[:] = data.data
        crc = crc32(data.data) if self.checksum else 0
        _SLOT_HEAD.pack_into(buf, o, WRITING, seq, self.payload_bytes, 0, int(capture_time_us),
                             crc, 0, seq)
        struct.pack_into("<Q", buf, o, seq)
        self.stats.written += 1
        return seq, slot

    def corrupt_payload(self, slot: int, index: int, xor: int) -> None:
        """Flip bits of one payload byte in place (fault injection only: the CRC must catch it)."""
        p = self._payload(slot)
        p[index % len(p)] ^= xor & 0xFF

    def write_raw_header(self, slot: int, **fields) -> None:
        """Overwrite fields of a slot header (tests and fault injection only)."""
        o = self._slot_off(slot)
        names = ("begin_seq", "seq", "size", "pad0", "capture_time_us", "crc", "pad1", "end_seq")
        vals = dict(zip(names, _SLOT_HEAD.unpack_from(self._shm.buf, o)))
        for k, v in fields.items():
            if k not in vals:
                raise ValueError(f"unknown slot header field {k!r}; valid: {', '.join(names)}")
            vals[k] = v
        _SLOT_HEAD.pack_into(self._shm.buf, o, *(vals[n] for n in names))

    def read(self, seq: int, slot: int, capture_time_us: int | None = None) -> RingFrame | None:
        """The announced frame, or None (dropped, reason counted in :attr:`stats`)."""
        st = self.stats
        if self._closed:
            raise FrameRingError("read from a closed frame ring")
        if seq > self._last_announced + 1 and self._last_announced:
            st.drop("missed", int(seq - self._last_announced - 1))
        if seq > self._last_announced:
            self._last_announced = int(seq)
        if not (0 <= slot < self.n_slots) or seq % self.n_slots != slot:
            st.drop("bad_slot")
            return None
        o = self._slot_off(slot)
        buf = self._shm.buf
        (begin,) = struct.unpack_from("<Q", buf, o)
        if begin == WRITING:
            st.drop("torn")
            return None
        out = np.empty(self.payload_bytes, dtype=np.uint8)
        out.data.cast("B")[:] = self._payload(slot)
        b2, s_seq, size, _, t_us, crc, _, end = _SLOT_HEAD.unpack_from(buf, o)
        if b2 != begin or end != begin or s_seq != begin:
            st.drop("torn")
            return None
        if begin != seq:
            st.drop("stale" if begin > seq else "bad_seq")
            return None
        if size != self.payload_bytes:
            st.drop("bad_size")
            return None
        if self.checksum and crc != crc32(out.data):
            st.drop("bad_checksum")
            return None
        if capture_time_us is not None and int(capture_time_us) != t_us:
            st.drop("bad_seq")  # the announcement and the slot disagree about which frame it is
            return None
        st.read += 1
        return RingFrame(int(seq), int(slot), int(t_us), out.reshape(self.frame_shape))
