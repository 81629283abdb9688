"""A message's rows (``RowCodec``: ``ers7.contract.codec_kernel``) seal, receive and check frames
byte for byte and value for value as the generated code does, with the same errors, compiled
and run uncompiled (``ERS7_COMPILED=0``) alike."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ers7.contract import default_codec
from ers7.contract.codec import RowCodec
from ers7.errors import CodecError, SignalRangeError

from tests.conftest import ROOT

from .test_codec import DB, off_grid_values, physical_values

CODEC = default_codec()
#: every message whose rows are floats (the 64-bit time signals of Sync and FrameReady are not)
ROWS = [m.name for m in CODEC.messages if m.name not in ("Sync", "FrameReady")]


def _row_codecs(name):
    m = CODEC.message(name)
    return m, [m.rows()]


def _data_rows(m, dicts):
    return np.array([[float(d[s]) for s in m.signal_names[:-2]] for d in dicts])


@pytest.mark.parametrize("name", ROWS)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_sealed_rows_are_the_generated_code_s_frames(name, data):
    m, codecs = _row_codecs(name)
    dbm = DB.get_message_by_name(name)
    k = data.draw(st.integers(1, 5))
    grid = data.draw(st.booleans())  # on the signals' grid, or any value in range
    dicts = [data.draw(physical_values(dbm) if grid else off_grid_values(dbm)) for _ in range(k)]
    counter0 = data.draw(st.sampled_from([0, 1, 65533, 65535]))  # and across the wrap
    rows = _data_rows(m, dicts)
    want = [m.sealer(row.tolist(), (counter0 + j) & 0xFFFF) for j, row in enumerate(rows)]
    for rc in codecs:
        frames = rc.seal_rows(rows, counter0)
        assert frames.dtype == np.uint8 and frames.shape == (k, m.length)
        assert [f.tobytes() for f in frames] == want


@pytest.mark.parametrize("name", ROWS)
@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_received_arrays_are_the_generated_code_s_values_and_errors(name, data):
    m, codecs = _row_codecs(name)
    payload = bytearray(data.draw(st.binary(min_size=m.length, max_size=m.length)))
    try:
        want, err = [float(v) for v in m.receiver(payload)], None
    except SignalRangeError as e:
        want, err = None, str(e)
    for rc in codecs:
        if err is None:
            got = rc.receive(payload)
            assert got.dtype == np.float64 and got.tolist() == want
            assert [math.copysign(1, v) for v in got] == [math.copysign(1, v) for v in want]
        else:
            with pytest.raises(SignalRangeError) as e:
                rc.receive(payload)
            assert str(e.value) == err


@pytest.mark.parametrize("bad", [math.nan, math.inf, 2.4, -2.36])
def test_a_bad_value_in_a_later_row_raises_the_generated_code_s_error(bad):
    m, codecs = _row_codecs("JointCommand")
    rows = np.zeros((4, 16))
    rows[:, 0] = range(100, 104)
    rows[2, 7] = bad
    with pytest.raises(SignalRangeError) as want:
        m.sealer(rows[2].tolist(), 0)
    assert m.signal_names[7] in str(want.value)
    for rc in codecs:
        with pytest.raises(SignalRangeError) as got:
            rc.seal_rows(rows, 0)
        assert str(got.value) == str(want.value)


def test_any_buffer_is_received_without_a_new_compile():
    from ers7 import compiled

    m = CODEC.message("JointState")
    data = m.sealer([7.0] + [0.5] * 15 + [3.0, 1.0], 0)
    want = m.rows().receive(bytearray(data)).tolist()
    assert want == [float(v) for v in m.receiver(data)]
    kernel = None
    if compiled.ENABLED:  # numba is imported only where the kernels run
        from ers7.contract import codec_kernel

        kernel = codec_kernel.receive
        before = len(kernel.signatures)
    for buf in (data, memoryview(data), bytearray(data)):
        assert m.rows().receive(buf).tolist() == want
    if kernel is not None:
        assert len(kernel.signatures) == before
    # and rows of any layout are sealed without one either
    rows = np.tile(np.array([7.0] + [0.5] * 15 + [3.0, 1.0]), (4, 1))
    want_frames = [f.tobytes() for f in m.rows().seal_rows(rows, 5)]
    sealer = codec_kernel.seal_rows if kernel is not None else None
    count = len(sealer.signatures) if sealer is not None else 0
    frozen = rows.copy()
    frozen.flags.writeable = False
    for r in (frozen, np.asfortranarray(rows), rows[::-1][::-1], rows.astype(np.float32)):
        assert [f.tobytes() for f in m.rows().seal_rows(r, 5)] == want_frames
    if sealer is not None:
        assert len(sealer.signatures) == count


def test_wrong_shapes_and_wide_signals_are_refused_by_name():
    m, codecs = _row_codecs("JointState")
    for rc in codecs:
        with pytest.raises(CodecError, match=r"JointState: rows of shape \(4, 17\) given, \(rows, 18\) expected"):
            rc.seal_rows(np.zeros((4, 17)), 0)
        with pytest.raises(CodecError, match=r"rows of shape \(18,\) given"):
            rc.seal_rows(np.zeros(18), 0)
    with pytest.raises(CodecError, match="Sync: signal sim_time_us is 64 bits wide"):
        CODEC.message("Sync").rows()
    assert CODEC.message("JointState").rows() is CODEC.message("JointState").rows()  # built once


def test_an_endpoint_s_rows_take_its_counters_as_its_sends_do():
    import logging

    from ers7.contract.endpoint import Endpoint

    sent = []

    class Bus:
        def send(self, msg):
            sent.append((msg.arbitration_id, bytes(msg.data)))

    class Stats:
        tx_errors = 0

    m = CODEC.message("JointState")
    one, rows = Endpoint(Bus(), Stats(), logging.getLogger("t"), "t"), Endpoint(Bus(), Stats(), logging.getLogger("t"), "t")
    values = np.zeros((3, 18))
    values[:, 0] = (8, 9, 10)
    for row in values:
        one.send(m, row.tolist(), 0.1)
    frames = rows.seal_rows(m, values)
    for f in frames:
        rows.send_sealed(m, f, 0.1)
    assert sent[:3] == sent[3:] and one.counters == rows.counters == {m.frame_id: 3}


_NARROW_E2E_DBC = '''VERSION ""
BU_: A B
BO_ 256 Narrow: 6 A
 SG_ wide : 0|8@1+ (1,0) [0|1000] "" B
 SG_ scaled : 8|8@1- (0.5,0) [-100|100] "" B
 SG_ e2e_counter : 16|16@1+ (1,0) [0|65535] "" B
 SG_ e2e_crc : 32|16@1+ (1,0) [0|65535] "" B
'''


def test_a_value_that_does_not_fit_its_raw_bits_is_refused_as_the_generated_code_refuses_it():
    import cantools

    from ers7.contract.codec import FrameCodec

    m = FrameCodec(cantools.database.load_string(_NARROW_E2E_DBC, database_format="dbc")).message("Narrow")
    good = np.array([[255.0, -64.0], [0.0, 63.5]])
    for rc in (m.rows(), RowCodec(m)):
        assert [f.tobytes() for f in rc.seal_rows(good, 9)] == [m.sealer(r.tolist(), 9 + j) for j, r in enumerate(good)]
        for row in ([256.0, 0.0], [0.0, 64.0]):
            with pytest.raises(SignalRangeError) as want:
                m.sealer(row, 0)
            assert "does not fit its raw range" in str(want.value)
            with pytest.raises(SignalRangeError) as got:
                rc.seal_rows(np.array([[1.0, 1.0], row]), 0)
            assert str(got.value) == str(want.value)


def test_ties_round_half_to_even_as_the_generated_code_rounds_them():
    # battery_pct's scale is 0.5: 0.25, 0.75 and 1.25 % sit exactly half-way between raw values
    m, codecs = _row_codecs("Sensors")
    rows = np.zeros((3, 11))
    rows[:, m.signal_names.index("battery_pct")] = (0.25, 0.75, 1.25)
    want = [m.sealer(r.tolist(), j) for j, r in enumerate(rows)]
    raws = [CODEC.decode(m.frame_id, w)["battery_pct"] for w in want]
    assert raws == [0.0, 1.0, 1.0]  # 0.5 -> 0, 1.5 -> 2, 2.5 -> 2 raw half-percents
    for rc in codecs:
        assert [f.tobytes() for f in rc.seal_rows(rows, 0)] == want


def _rows_digest() -> str:
    """Every row message's random rows sealed (across the counter's wrap), received and checked
    as a burst, with a bad CRC, a skipped counter and a value out of range among them: the
    SHA-256 of the frames, the values and the answers."""
    h = hashlib.sha256()
    rng = np.random.default_rng(33)
    for name in ROWS:
        m = CODEC.message(name)
        rc = m.rows()
        lo = np.array([max(v, -1e6) for v in m.minimums[:-2]])
        hi = np.array([min(v, 1e6) for v in m.maximums[:-2]])
        for trial in range(40):
            rows = rng.uniform(lo, hi, (4, rc.n))
            counter0 = int(rng.choice([0, 7, 65534]))
            frames = rc.seal_rows(rows, counter0)
            h.update(frames.tobytes())
            for f in frames:
                try:
                    h.update(rc.receive(bytearray(f.tobytes())).tobytes())
                except SignalRangeError as e:  # a range's end that decodes a bit outside it
                    h.update(str(e).encode())
            bad = frames.copy()
            if trial % 3 == 1:
                bad[2, int(rng.integers(0, m.length))] ^= 0x10  # a payload or CRC bit flipped
            for c0 in (counter0, counter0 + 1):  # the right counters, then one skipped
                got = rc.check_rows(bad, c0 & 0xFFFF)
                h.update(b"None" if got is None else got.tobytes())
    return h.hexdigest()


def test_rows_uncompiled_are_the_compiled_rows():
    # ERS7_COMPILED=0 runs the kernels' Python source as Python: the same frames and values
    code = "from tests.ers7.test_codec_kernel import _rows_digest; print(_rows_digest())"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env=dict(os.environ, ERS7_COMPILED="0"), timeout=300)
    assert out.stdout.strip() == _rows_digest()
