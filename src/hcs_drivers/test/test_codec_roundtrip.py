"""decode(encode(x)) == x within the DBC resolution, for every frame of config/hcs.dbc
(hypothesis), and any single-bit corruption of a valid frame is rejected."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from hcs_can.codec import CanCodec, FrameError

CODEC = CanCodec()
FRAMES = CODEC.frame_names


def frame_values(name):
    sigs = {}
    for sig in CODEC.signal_names(name):
        lo, hi, _ = CODEC.signal_range(name, sig)
        sigs[sig] = st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)
    return st.fixed_dictionaries(sigs)


@pytest.mark.parametrize('name', FRAMES)
def test_roundtrip_within_resolution(name):
    @settings(max_examples=300, deadline=None)
    @given(values=frame_values(name), status=st.integers(0, 15), counter=st.integers(0, 15))
    def check(values, status, counter):
        data = CODEC.encode(name, values, counter=counter, status=status)
        assert CODEC.last_encode_clamped == []
        dec = CODEC.decode(CODEC.frame_id(name), data)
        assert dec.name == name and dec.status == status and dec.counter == counter
        for sig, x in values.items():
            _, _, res = CODEC.signal_range(name, sig)
            assert math.isclose(dec.signals[sig], x, abs_tol=abs(res) * 0.5 * (1 + 1e-9)), (sig, x)
    check()


@pytest.mark.parametrize('name', FRAMES)
def test_single_bit_flip_rejected(name):
    @settings(max_examples=100, deadline=None)
    @given(values=frame_values(name), bit=st.integers(0, 63), counter=st.integers(0, 15))
    def check(values, bit, counter):
        data = bytearray(CODEC.encode(name, values, counter=counter))
        data[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(FrameError) as exc:
            CODEC.decode(CODEC.frame_id(name), bytes(data))
        assert exc.value.reason in ('checksum', 'range')
    check()


@pytest.mark.parametrize('name', FRAMES)
def test_out_of_range_is_clamped_on_encode(name):
    sig = CODEC.signal_names(name)[0]
    lo, hi, res = CODEC.signal_range(name, sig)
    data = CODEC.encode(name, {sig: hi + 1000 * abs(res) + 1.0})
    assert CODEC.last_encode_clamped == [sig]
    assert math.isclose(CODEC.decode(CODEC.frame_id(name), data).signals[sig], hi,
                        abs_tol=abs(res))


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf])
def test_non_finite_cannot_be_encoded(value):
    with pytest.raises(FrameError) as exc:
        CODEC.encode('WINCH_RELVEL', {'RelVel_Velocity': value})
    assert exc.value.reason == 'non_finite'
