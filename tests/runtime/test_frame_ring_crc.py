"""The frame ring's CRC-32: ISA-L's (the optional ``fast`` extra) when installed, else zlib's; the
two are the same function, so a ring written with one reads with the other."""

from __future__ import annotations

import subprocess
import sys
import zlib

import numpy as np

from ers7.contract import frame_ring
from tests.conftest import ROOT


def test_the_ring_checksum_is_zlibs_value():
    blob = np.random.default_rng(3).integers(0, 256, 99_840, dtype=np.uint8).tobytes()
    assert frame_ring.crc32(blob) == zlib.crc32(blob)
    assert frame_ring.crc32(blob[:17], frame_ring.crc32(b"x")) == zlib.crc32(blob[:17], zlib.crc32(b"x"))


def test_without_isal_the_ring_falls_back_to_zlib():
    # in a fresh interpreter with isal unimportable (a reload here would split the module's classes)
    code = ("import sys, zlib; sys.modules['isal'] = None; sys.modules['isal.isal_zlib'] = None; "
            "from ers7.contract import frame_ring; assert frame_ring.crc32 is zlib.crc32; print('zlib')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "zlib"
