"""The frame ring names its owner: a reader refuses a stale ring (owner gone, or its pid reused),
another user's block or one others may write; ``ers7 sim`` removes a stale ring of its name but
refuses to unlink one that a live process owns."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from multiprocessing import shared_memory

import pytest

from ers7.contract.frame_ring import FrameRing, FrameRingError, _start_ticks

from tests.conftest import ROOT

SHAPE = (2, 3, 3)
_OWNER = 28  # byte offset of the owner's pid (u32) and start ticks (u64) in the ring header


def _dead_pid() -> int:
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def _set_owner(ring: FrameRing, pid: int, start: int) -> None:
    struct.pack_into("<IQ", ring._shm.buf, _OWNER, pid, start)


def _name(tag: str) -> str:
    return f"ers7-test-{tag}-{os.getpid()}"


def test_a_ring_names_its_creator_and_a_reader_attaches_while_it_runs():
    with FrameRing.create(name=_name("live"), n_slots=2, frame_shape=SHAPE) as ring:
        assert ring.owner_pid == os.getpid() and ring.owner_alive()
        with FrameRing.attach(ring.name) as reader:
            assert reader.owner_pid == os.getpid()


@pytest.mark.parametrize("how", ["dead", "reused"])
def test_a_stale_ring_is_refused_by_the_reader_and_removed_by_the_simulator(how):
    with FrameRing.create(name=_name(how), n_slots=2, frame_shape=SHAPE) as ring:
        if how == "dead":
            pid = _dead_pid()
            _set_owner(ring, pid, 0)
        else:  # a live pid, but not the process that made the ring (it started at another time)
            pid = os.getpid()
            if not _start_ticks(pid):
                pytest.skip("no /proc start times here")
            _set_owner(ring, pid, _start_ticks(pid) + 1)
        with pytest.raises(FrameRingError, match=f"made by process {pid}, which is not running"):
            FrameRing.attach(ring.name)
        assert FrameRing.remove_stale(ring.name) == pid
        with pytest.raises(FrameRingError, match="cannot attach"):
            FrameRing.attach(ring.name)
    assert FrameRing.remove_stale(ring.name) is None


def test_a_block_others_may_write_or_not_a_ring_is_refused():
    name = _name("mode")
    with FrameRing.create(name=name, n_slots=2, frame_shape=SHAPE) as ring:
        os.fchmod(ring._shm._fd, 0o666)
        with pytest.raises(FrameRingError, match="writable by others"):
            FrameRing.attach(name)
        with pytest.raises(FrameRingError, match="not removing it"):
            FrameRing.remove_stale(name)
    other = shared_memory.SharedMemory(name=_name("foreign"), create=True, size=4096)
    try:
        with pytest.raises(FrameRingError, match=r"is not a frame ring \(magic .*\); not removing it"):
            FrameRing.remove_stale(other.name)
        assert os.path.exists(f"/dev/shm/{other.name}")  # still there
    finally:
        # the refused attach untracked the block, as it does any block this process did not make
        from multiprocessing import resource_tracker
        resource_tracker.register(other._name, "shared_memory")
        other.close()
        other.unlink()


def test_sim_refuses_to_unlink_a_ring_that_a_live_process_owns(channel_name):
    name = f"ers7-virtual-{channel_name}"
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys; from ers7.contract.frame_ring import FrameRing\n"
         f"r = FrameRing.create(name={name!r}, n_slots=2, frame_shape=(2, 3, 3))\n"
         "print('ready', flush=True); sys.stdin.read(); r.close()"],
        cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        with pytest.raises(FrameRingError, match=f"in use by process {holder.pid}"):
            FrameRing.remove_stale(name)
        r = subprocess.run([sys.executable, "-m", "lab.cli", "sim", "--bus", f"virtual:{channel_name}",
                            "--scenario", str(ROOT / "scenarios" / "acquire-one.toml"), "--wait-s", "0.1"],
                           cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert r.returncode != 0 and "Traceback" not in r.stderr
        assert f"in use by process {holder.pid}" in r.stderr
        with FrameRing.attach(name) as reader:  # the holder's ring is intact
            assert reader.owner_pid == holder.pid
    finally:
        holder.communicate("", timeout=30)
