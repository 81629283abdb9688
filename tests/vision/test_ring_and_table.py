"""Frame ring (seqlock, drops by reason, cross-process) and colour-table files."""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

from ers7.contract.frame_ring import WRITING, FrameRing, FrameRingError
from vision.colour_table import ColourTable, ColourTableError, default_table

from tests.conftest import ROOT

SHAPE = (4, 5, 3)


@pytest.fixture
def ring():
    with FrameRing.create(n_slots=4, frame_shape=SHAPE) as r:
        yield r


def _img(v):
    return np.full(SHAPE, v, np.uint8)


def test_round_trip_keeps_image_and_time(ring):
    seq, slot = ring.write(_img(9), 4000)
    f = ring.read(seq, slot, 4000)
    assert (f.seq, f.slot, f.capture_time_us) == (1, 1, 4000)
    assert np.array_equal(f.image, _img(9))
    assert ring.stats.read == 1 and ring.stats.dropped_total == 0


def test_slot_crc_is_zlibs_crc32_of_the_payload(ring):
    # the header's CRC is zlib's, whichever library computes it (ISA-L's when installed)
    img = np.random.default_rng(3).integers(0, 256, SHAPE, dtype=np.uint8)
    seq, slot = ring.write(img, 0)
    crc = struct.unpack_from("<I", ring._shm.buf, 64 + slot * ring.slot_bytes + 32)[0]
    assert crc == zlib.crc32(img.tobytes())
    assert ring.read(seq, slot) is not None


def test_half_written_slot_is_dropped_as_torn(ring):
    seq, slot = ring.write(_img(1), 0)
    ring.write_raw_header(slot, begin_seq=WRITING)
    assert ring.read(seq, slot) is None
    ring.write_raw_header(slot, begin_seq=seq, end_seq=seq - 1 + 100)
    assert ring.read(seq, slot) is None
    assert ring.stats.dropped == {"torn": 2}


def test_bad_seq_bad_size_bad_checksum_bad_slot_are_counted(ring):
    seq, slot = ring.write(_img(1), 0)
    ring.write_raw_header(slot, begin_seq=77, seq=77, end_seq=77)
    assert ring.read(seq, slot) is None
    seq, slot = ring.write(_img(2), 8000)
    ring.write_raw_header(slot, size=5)
    assert ring.read(seq, slot) is None
    seq, slot = ring.write(_img(3), 16000)
    off = 64 + slot * ring.slot_bytes + 64
    ring._shm.buf[off] ^= 0xFF  # flip payload bits behind the writer's back
    assert ring.read(seq, slot) is None
    seq, slot = ring.write(_img(4), 24000)
    assert ring.read(seq, (slot + 1) % 4) is None
    assert ring.read(seq, slot, capture_time_us=1) is None
    assert ring.stats.dropped == {"stale": 1, "bad_size": 1, "bad_checksum": 1, "bad_slot": 1,
                                  "bad_seq": 1}
    assert ring.read(seq, slot, 24000) is not None


def test_overwritten_slot_is_stale_and_skipped_announcements_are_missed(ring):
    s1, k1 = ring.write(_img(1), 0)
    for i in range(4):
        ring.write(_img(2 + i), 1000 * i)
    assert ring.read(s1, k1) is None  # slot 1 now holds seq 5
    assert ring.stats.dropped["stale"] == 1
    assert ring.read(5, 1) is not None
    assert ring.stats.dropped["missed"] == 3


def test_wrong_image_and_bad_config_are_refused(ring):
    with pytest.raises(ValueError, match="uint8"):
        ring.write(np.zeros((2, 2, 3), np.uint8), 0)
    with pytest.raises(ValueError, match="n_slots"):
        FrameRing.create(n_slots=1)
    with pytest.raises(FrameRingError, match="cannot attach"):
        FrameRing.attach("ers7_no_such_ring_xyz")


def test_another_process_reads_the_frame_and_the_creator_keeps_the_block(ring):
    seq, slot = ring.write(np.arange(60, dtype=np.uint8).reshape(SHAPE), 123)
    code = ("import sys; from ers7.contract.frame_ring import FrameRing\n"
            f"r = FrameRing.attach({ring.name!r}); f = r.read({seq}, {slot}, 123)\n"
            "print(int(f.image.astype(int).sum()), f.capture_time_us); r.close()\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(sum(range(60))), "123"]
    # the reader's exit did not unlink the camera's block
    assert ring.read(seq, slot) is not None


# --- colour tables ------------------------------------------------------------------------------

def test_default_table_loads_and_round_trips(tmp_path):
    t = default_table()
    assert t.classes[0] == "none" and "orange" in t.classes and t.bits == (6, 6, 6)
    p = tmp_path / "t.ctab"
    t.save(p)
    back = ColourTable.load(p)
    assert back.classes == t.classes and np.array_equal(back.table, t.table)


def test_wrong_size_version_magic_checksum_are_refused(tmp_path):
    data = default_table().to_bytes()
    p = tmp_path / "bad.ctab"
    p.write_bytes(data[:-100])
    with pytest.raises(ColourTableError, match="wrong size"):
        ColourTable.load(p)
    bad_version = data[:8] + struct.pack("<H", 99) + data[10:]
    with pytest.raises(ColourTableError, match="version 99"):
        ColourTable.from_bytes(bad_version)
    with pytest.raises(ColourTableError, match="not a colour table"):
        ColourTable.from_bytes(b"NOTATABL" + data[8:])
    flipped = bytearray(data)
    flipped[5000] ^= 1
    with pytest.raises(ColourTableError, match="checksum"):
        ColourTable.from_bytes(bytes(flipped))
    with pytest.raises(ColourTableError, match="too short"):
        ColourTable.from_bytes(b"x")
    with pytest.raises(ColourTableError, match="cannot read"):
        ColourTable.load(tmp_path / "missing.ctab")


def test_table_with_unnamed_class_index_is_refused():
    t = np.zeros((64, 64, 64), np.uint8)
    t[0, 0, 0] = 9
    with pytest.raises(ColourTableError, match="class index 9"):
        ColourTable(("none", "orange"), ((0, 0, 0), (255, 128, 0)), t)
