"""Foot-frame parser (pure) and calibration; fuzzed with hypothesis."""

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from align_agent.daemon.feet_link import SLOPE_FRAMES, FootCalibration, FootFrame, FootFrameParser, LoadSlope
from hil.feet_mcu import encode_frame  # the harness's independent encoder


def frames(n, start=0):
    return b"".join(encode_frame(start + k, 2000 * k, [100 + k, -5, 7], 0) for k in range(n))


def test_decodes_valid_frames():
    p = FootFrameParser()
    out = p.feed(frames(10))
    assert [f.seq for f in out] == list(range(10))
    assert out[3].raw == (103, -5, 7) and out[3].t_us == 6000 and out[3].status == 0
    assert p.counters() == {"frames": 10, "bad_crc": 0, "bad_version": 0, "skipped_bytes": 0, "seq_gaps": 0}


def test_split_reads_and_garbage_between_frames():
    p = FootFrameParser()
    data = b"\x00\xa5garbage" + frames(3) + b"\xa5\x5a\x01\x02" + frames(2, start=3)
    out = []
    for i in range(0, len(data), 5):  # 5-byte reads
        out += p.feed(data[i : i + 5])
    assert [f.seq for f in out] == [0, 1, 2, 3, 4]
    assert p.skipped_bytes > 0


def test_bad_crc_is_dropped_and_resynchronised():
    p = FootFrameParser()
    good = frames(3)
    bad = bytearray(good)
    bad[24 + 10] ^= 0xFF  # corrupt the second frame's payload
    out = p.feed(bytes(bad))
    assert [f.seq for f in out] == [0, 2]
    assert p.bad_crc >= 1
    assert p.seq_gaps == 1


def test_wrong_version_counted():
    body = struct.pack("<BHIiiiB", 2, 0, 0, 1, 2, 3, 0)
    from hil.feet_mcu import crc16_ccitt_false

    frame = b"\xa5\x5a" + body + struct.pack("<H", crc16_ccitt_false(body))
    p = FootFrameParser()
    assert p.feed(frame) == [] and p.bad_version == 1


def test_sequence_wraps_without_a_gap():
    p = FootFrameParser()
    p.feed(encode_frame(0xFFFF, 0, [0, 0, 0]) + encode_frame(0, 2000, [0, 0, 0]))
    assert p.seq_gaps == 0


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400), st.integers(1, 64))
def test_random_bytes_never_raise_and_buffer_stays_bounded(data, chunk):
    p = FootFrameParser()
    for i in range(0, len(data), chunk):
        p.feed(data[i : i + chunk])
    assert len(p.buf) < 24


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1)),
        min_size=1,
        max_size=20,
    ),
    st.binary(max_size=30),
)
def test_valid_frames_with_random_payloads_round_trip(raws, noise):
    data = noise + b"".join(encode_frame(k, k, list(r)) for k, r in enumerate(raws))
    out = FootFrameParser().feed(data)
    assert [f.raw for f in out][-len(raws) :] == [tuple(r) for r in raws]


def test_tare_and_forces():
    c = FootCalibration((0.01, 0.02, -0.01), samples=5, max_spread_n=0.5)
    assert c.forces((1, 2, 3)) == (0.0, 0.0, 0.0)  # not calibrated yet
    c.start_tare()
    for k in range(5):
        c.add(FootFrame(k, 0, (1000 + k % 2, 2000, 3000), 0))
    assert c.calibrated and not c.failure
    f = c.forces((1100.4, 2050, 2900))
    assert abs(f[0] - 1.0) < 1e-9 and abs(f[1] - 1.0) < 1e-9 and abs(f[2] - 1.0) < 1e-9


def test_implausible_tare_keeps_old_offsets():
    c = FootCalibration((0.01, 0.01, 0.01), samples=4, max_spread_n=0.5)
    c.start_tare()
    for raw in [(0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0)]:
        c.add(FootFrame(0, 0, raw, 0))
    c.start_tare()
    for raw in [(0, 0, 0), (300, 0, 0), (0, 0, 0), (0, 0, 0)]:  # foot 1 jumps by 3 N
        c.add(FootFrame(0, 0, raw, 0))
    assert "foot 1 spread" in c.failure and c.offset == (0.0, 0.0, 0.0)
    c.start_tare()
    c.add(FootFrame(0, 0, (0, 0, 0), 0b010))
    assert "fault" in c.failure


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 23), min_size=1, max_size=10), st.integers(1, 30))
def test_truncated_frames_are_skipped_and_the_next_whole_one_is_read(cuts, chunk):
    # Frames cut short (a cable pulled mid-frame), each followed by a whole one.
    data = b"".join(
        encode_frame(k, k, [k, -k, 7])[:c] + encode_frame(100 + k, 0, [1, 2, 3]) for k, c in enumerate(cuts)
    )
    p = FootFrameParser()
    out = []
    for i in range(0, len(data), chunk):
        out += p.feed(data[i : i + chunk])
    # The CRC rejects each cut frame; resynchronising finds every whole frame after it.
    assert [f.seq for f in out] == [100 + k for k in range(len(cuts))]
    assert all(f.raw == (1, 2, 3) for f in out)
    assert len(p.buf) < 24


def test_load_slope_is_the_fitted_rate_and_survives_a_time_wrap():
    """A ramp of 5 counts per 2 ms frame at 0.01 N/count is 25 N/s on that foot, exactly,
    across the MCU clock's wrap at 2^32 us; a time running back (an MCU reset) starts
    the fit again rather than spanning it."""
    slope = LoadSlope([0.01, 0.01, 0.02])
    assert slope.rates() == (0.0, 0.0, 0.0)  # nothing to fit yet
    t0 = 2**32 - 5000
    for k in range(8):
        slope.add((t0 + 2000 * k) & 0xFFFFFFFF, (100 + 5 * k, 7, 300 - 2 * k))
    r1, r2, r3 = slope.rates()
    assert r1 == pytest.approx(25.0) and r2 == pytest.approx(0.0) and r3 == pytest.approx(-20.0)
    slope.add(1000, (0, 0, 0))  # back in time: one frame, no rate
    assert slope.rates() == (0.0, 0.0, 0.0)


def test_load_slope_noise_is_as_documented():
    """White noise of 1 count over SLOPE_FRAMES frames 2 ms apart: the rate's spread is
    sigma / (dt sqrt(n (n^2 - 1) / 12)), well under the two-frame difference's."""
    import numpy as np

    rng = np.random.default_rng(3)
    slope = LoadSlope([1.0, 1.0, 1.0], frames=SLOPE_FRAMES)
    rates = []
    for k in range(4000):
        slope.add(2000 * k, tuple(int(v) for v in np.round(1000 + 10.0 * rng.standard_normal(3))))
        if k >= SLOPE_FRAMES:
            rates.append(slope.rates()[0])
    n = SLOPE_FRAMES
    expected = 10.0 / (0.002 * math.sqrt(n * (n * n - 1) / 12))
    assert float(np.std(rates)) == pytest.approx(expected, rel=0.1)
    assert expected < 10.0 * math.sqrt(2) / 0.002 / 2
