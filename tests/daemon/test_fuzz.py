"""Fuzzing the daemon's inputs: state messages with valid CRCs and random payloads,
ground-station requests with random parameters, and config files with random
values.  Nothing may raise except a ConfigError for a config."""

import copy
import math
import os

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from align_agent.config import ConfigError, builtin_path
from align_agent.control.core import Indicators
from align_agent.control.state import VehicleState
from align_agent.daemon.mavlink_io import StateDecoder
from align_agent.daemon.state_machine import Inputs, Machine, Request
from align_agent.load import load_config, load_mapping

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

floats = st.floats(allow_nan=True, allow_infinity=True, width=32)
TX = mavlink2.MAVLink(None, 1, 1)
RX = mavlink2.MAVLink(None, 1, 191)
RX.robust_parsing = True
NAN21 = [math.nan] + [0.0] * 20


@settings(max_examples=400, deadline=None)
@given(st.lists(floats, min_size=13, max_size=13), st.integers(0, 2**63), st.sampled_from([0, 1, 8, 12, 99]))
def test_odometry_with_random_payload(vals, t_us, child):
    msg = TX.odometry_encode(t_us, 1, child, *vals[:3], vals[3:7], *vals[7:13], NAN21, NAN21, 0, 0, 0)
    decoded = RX.parse_buffer(msg.pack(TX))
    dec = StateDecoder()
    for m in decoded or []:
        out = dec.decode(m)
        if out is not None:
            _, s = out
            assert np.all(np.isfinite(s.p_W)) and np.all(np.isfinite(s.v_B)) and np.all(np.isfinite(s.R_W_B))


@settings(max_examples=300, deadline=None)
@given(st.lists(floats, min_size=13, max_size=13), st.integers(0, 2**32 - 1))
def test_compact_pair_with_random_payload(vals, t_ms):
    dec = StateDecoder()
    frames = TX.local_position_ned_encode(t_ms, *vals[:6]).pack(TX) + TX.attitude_quaternion_encode(
        t_ms, *vals[6:10], *vals[10:13], [0.0] * 4
    ).pack(TX)
    for m in RX.parse_buffer(frames) or []:
        out = dec.decode(m)
        if out is not None:
            assert np.all(np.isfinite(out[1].R_W_B))


CFG = load_config("paper-hex")
requests = st.builds(
    Request,
    kind=st.sampled_from(["enable", "disable", "push", "release", "abort", "setpoint", "bogus"]),
    force=floats,
    ramp=floats,
    hold=floats,
    xyz=st.one_of(st.none(), st.tuples(floats, floats, floats)),
    yaw=floats,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(requests, st.booleans(), st.integers(0, 3)), min_size=1, max_size=40))
def test_state_machine_survives_any_request_sequence(seq):
    m = Machine(CFG, np.array([0.0, 0.0, -1.0]))
    t = 0.0
    for req, armed, n in seq:
        ind = Indicators(t=t, n_contact=n)
        st_ = VehicleState(t, np.array([0.0, 0.0, -2.0]), np.zeros(3), np.eye(3), np.zeros(3))
        out = m.step(Inputs(t=t, state=st_, ind=ind, armed=armed, offboard=armed, request=req))
        assert out.cmd.s_lin >= 0.0 and out.cmd.s_ang >= 0.0
        assert math.isfinite(out.cmd.f_ref) and 0.0 <= out.cmd.f_ref <= CFG.limits.max_force
        if req is not None and out.ack is not None:
            assert out.ack[0] in (0, 1, 2, 3, 4)
        t += 0.05


BASE = yaml.safe_load(builtin_path("paper-hex").read_text())


def _paths(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))
        else:
            yield prefix + (k,)


PATHS = list(_paths(BASE))
values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    floats,
    st.text(max_size=8),
    st.lists(floats, max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(PATHS), values), min_size=1, max_size=4))
def test_config_loader_only_raises_config_errors(patches):
    raw = copy.deepcopy(BASE)
    for path, value in patches:
        d = raw
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    try:
        load_mapping(raw)
    except ConfigError as e:
        assert e.path or e.reason


# ------------------------------------------------------------------ the daemon itself
# A real Daemon on UDP loopback and a pty (hil.fuzz.DaemonUnderFuzz): its own receive
# path and control cycle run on every input.

_DAEMON = {}


def _daemon(tmp_path_factory):
    if "d" not in _DAEMON:
        import logging

        from hil.feet_mcu import encode_frame
        from hil.fuzz import DaemonUnderFuzz

        logging.getLogger("align_agent").setLevel(logging.CRITICAL)
        d = DaemonUnderFuzz(tmp_path_factory.mktemp("fuzz"))
        for k in range(120):  # good foot frames: the start-up tare succeeds
            d.feed_feet(encode_frame(k, k * 2000, [1000, 1000, 1000], 0))
        _DAEMON["d"] = d
    return _DAEMON["d"]


@pytest.fixture(scope="module")
def fuzz_daemon(tmp_path_factory):
    d = _daemon(tmp_path_factory)
    yield d
    status = d.close()
    _DAEMON.clear()
    assert status["tlog_errors"] == 0


from hil.fuzz import DAEMON_IDS, MSG_IDS, mavlink_frame, payload_size  # noqa: E402


@st.composite
def valid_frames(draw):
    msgid = draw(st.one_of(st.sampled_from(DAEMON_IDS), st.sampled_from(MSG_IDS)))
    payload = draw(st.binary(max_size=payload_size(msgid)))
    sysid = draw(st.sampled_from([1, 255, 77, 0]))
    compid = draw(st.sampled_from([1, 191, 190, 0]))
    sig = draw(st.one_of(st.none(), st.binary(min_size=13, max_size=13)))
    return mavlink_frame(msgid, payload, draw(st.integers(0, 255)), sysid, compid, sig)


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(valid_frames(), min_size=1, max_size=4), st.integers(0, 3))
def test_daemon_survives_valid_frames_with_random_payloads(fuzz_daemon, frames, cut):
    data = b"".join(frames)
    if cut:
        data = data[: max(1, len(data) - cut * 7)]  # and truncated ones
    cycles = fuzz_daemon.cycles
    fuzz_daemon.feed(data)
    assert fuzz_daemon.cycles >= cycles


def test_fuzzed_daemon_counted_the_garbage(fuzz_daemon):
    # A fuzz input may have left the parser inside a frame that announced up to 280 bytes:
    # 300 zero bytes complete it, so what follows is parsed from a frame boundary.
    fuzz_daemon.feed(bytes(300))
    before = fuzz_daemon.daemon.status()["bad_mavlink"]["fc"]
    good = mavlink_frame(0, bytes(9))
    bad = good[:-1] + bytes((good[-1] ^ 0xFF,))  # CRC broken
    for _ in range(5):
        fuzz_daemon.feed(good + bad)
    assert fuzz_daemon.daemon.status()["bad_mavlink"]["fc"] >= before + 4
