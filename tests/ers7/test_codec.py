"""The precompiled codec is byte-identical to cantools for every message of the contract."""

from __future__ import annotations

import math

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ers7.contract import DBC_PATH, default_codec, load_database
from ers7.contract.codec import FrameCodec
from ers7.errors import CodecError, FrameLengthError, SignalRangeError, UnknownFrameError

DB = cantools.database.load_file(str(DBC_PATH))
CODEC = FrameCodec(DB)
MESSAGES = [m.name for m in DB.messages]


def physical_values(message):
    """Hypothesis strategy of valid physical values: raw integers inside [min, max], scaled."""
    fields = {}
    for s in message.signals:
        lo_raw = math.ceil((s.minimum - s.offset) / s.scale - 1e-9)
        hi_raw = math.floor((s.maximum - s.offset) / s.scale + 1e-9)
        bits_lo = -(1 << (s.length - 1)) if s.is_signed else 0
        bits_hi = (1 << (s.length - 1)) - 1 if s.is_signed else (1 << s.length) - 1
        lo_raw, hi_raw = max(lo_raw, bits_lo), min(hi_raw, bits_hi)
        fields[s.name] = st.integers(lo_raw, hi_raw).map(
            lambda r, s=s: r * s.scale + s.offset).filter(lambda v, s=s: s.minimum <= v <= s.maximum)
    return st.fixed_dictionaries(fields)


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_encode_is_byte_identical_to_cantools(name, data):
    m = DB.get_message_by_name(name)
    values = data.draw(physical_values(m))
    assert CODEC.encode(name, values) == m.encode(values, strict=True)


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_decode_equals_cantools_for_any_payload(name, data):
    m = DB.get_message_by_name(name)
    payload = data.draw(st.binary(min_size=m.length, max_size=m.length))
    ours = CODEC.decode(m.frame_id, payload)
    theirs = m.decode(payload, decode_choices=False, scaling=True)
    assert ours == theirs
    assert [type(v) for v in ours.values()] == [type(theirs[k]) for k in ours]


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_round_trip(name, data):
    m = DB.get_message_by_name(name)
    values = data.draw(physical_values(m))
    back = CODEC.decode(m.frame_id, CODEC.encode(name, values), check_ranges=True)
    for k, v in values.items():
        assert back[k] == pytest.approx(v, abs=m.get_signal_by_name(k).scale / 2)


@pytest.mark.parametrize("name", MESSAGES)
@given(extra=st.integers(1, 16), short=st.booleans())
def test_wrong_length_is_refused_with_the_lengths(name, extra, short):
    m = DB.get_message_by_name(name)
    n = max(0, m.length - extra) if short else m.length + extra
    with pytest.raises(FrameLengthError, match=rf"{m.name}.*{n} bytes.*{m.length}"):
        CODEC.decode(m.frame_id, bytes(n))


@given(fid=st.integers(0, 0x7FF).filter(lambda i: not CODEC.knows(i)))
def test_unknown_id_is_refused_listing_known_frames(fid):
    with pytest.raises(UnknownFrameError, match="JointCommand"):
        CODEC.decode(fid, bytes(8))


@pytest.mark.parametrize("name", MESSAGES)
@given(data=st.data())
def test_out_of_range_value_is_refused_naming_signal_and_bound(name, data):
    m = DB.get_message_by_name(name)
    values = data.draw(physical_values(m))
    sig = data.draw(st.sampled_from(m.signals))
    bad = data.draw(st.sampled_from([sig.maximum + sig.scale * 2, sig.minimum - sig.scale * 2, float("nan")]))
    values[sig.name] = bad
    with pytest.raises(SignalRangeError, match=rf"{m.name}: signal {sig.name} = "):
        CODEC.encode(name, values)
    if not math.isnan(bad):  # cantools agrees the value is invalid
        with pytest.raises(cantools.database.EncodeError):
            m.encode(values, strict=True)


def test_missing_signal_is_refused_by_name():
    with pytest.raises(CodecError, match="missing signal 'tick'"):
        CODEC.encode("BufferDone", {})


def test_decode_range_check_names_the_signal():
    m = DB.get_message_by_name("JointCommand")
    raw = bytearray(m.length)
    raw[4:6] = (30000).to_bytes(2, "little", signed=True)  # 3.0 rad: outside +-2.3562
    CODEC.decode(m.frame_id, bytes(raw))  # decoding alone does not judge values
    with pytest.raises(SignalRangeError, match="lf_rotator_rad = 3.0"):
        CODEC.decode(m.frame_id, bytes(raw), check_ranges=True)


def test_default_codec_is_built_from_the_shipped_dbc():
    assert {m.name for m in default_codec().messages} == set(MESSAGES)
    assert load_database().get_message_by_name("Sync").frame_id == 0x010


def off_grid_values(message):
    """Any float (and, for integer signals, any int) inside each signal's [min, max]: values the
    sender computes, not only those on the signal's grid."""
    fields = {}
    for s in message.signals:
        floats = st.floats(s.minimum, s.maximum, allow_nan=False)
        ints = st.integers(math.ceil(s.minimum), math.floor(s.maximum))
        fields[s.name] = st.one_of(floats, ints) if s.scale == 1 and s.offset == 0 else floats
    return st.fixed_dictionaries(fields)


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_off_grid_values_round_as_cantools_rounds_them(name, data):
    m = DB.get_message_by_name(name)
    values = data.draw(off_grid_values(m))
    assert CODEC.encode(name, values) == m.encode(values, strict=True)


_NARROW_DBC = '''VERSION ""
BU_: A B
BO_ 256 Narrow: 2 A
 SG_ wide : 0|8@1+ (1,0) [0|1000] "" B
 SG_ scaled : 8|8@1- (0.5,0) [-100|100] "" B
'''


def test_a_value_in_range_that_does_not_fit_its_raw_bits_is_refused_by_name():
    # the shipped DBC never needs the raw check (every [min, max] fits its bits); a DBC whose
    # range is wider than its bits still gets it
    codec = FrameCodec(cantools.database.load_string(_NARROW_DBC, database_format="dbc"))
    assert codec.encode("Narrow", {"wide": 255, "scaled": -64.0}) == bytes([255, 0x80])
    with pytest.raises(SignalRangeError, match=r"signal wide = 256 does not fit its raw range \[0, 255\]"):
        codec.encode("Narrow", {"wide": 256, "scaled": 0.0})
    with pytest.raises(SignalRangeError, match=r"signal scaled = 64.0 does not fit its raw range \[-128, 127\]"):
        codec.encode("Narrow", {"wide": 0, "scaled": 64.0})
