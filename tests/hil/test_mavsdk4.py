"""The current MAVSDK (``mavsdk`` 4.x, the in-process C library) as the ground station:
telemetry, parameters, arming, OFFBOARD while the daemon streams to a PX4 1.15 fake, and
the ALIGN commands through ``mavlink_direct`` with the daemon's ACKs and states."""

import asyncio
import json

import pytest

from align_agent.wire import Cmd, S

from .conftest import start_daemon

pytestmark = pytest.mark.sitl

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="mavsdk 4.x (the test extra) is not installed")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402

DO_SET_MODE = 176
PX4_OFFBOARD = 6


def _command_long(target_component: int, command: int, *params: float) -> MavlinkMessage:
    p = [*params, *([0.0] * (7 - len(params)))]
    fields = {"target_system": 1, "target_component": target_component, "command": command, "confirmation": 0}
    fields.update({f"param{i + 1}": v for i, v in enumerate(p)})
    return MavlinkMessage(
        message_name="COMMAND_LONG",
        target_system_id=1,
        target_component_id=target_component,
        fields_json=json.dumps(fields),
    )


async def _ack(md, target_component: int, command: int, *params: float) -> int:
    ack = await md.send_command(_command_long(target_component, command, *params))
    return json.loads(ack.fields_json)["result"]


async def _ack_when_ready(md, target_component: int, command: int, *params: float, timeout: float = 5.0) -> int:
    """Repeat while TEMPORARILY_REJECTED (1), as a ground station does (the start-up tare)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while True:
        r = await _ack(md, target_component, command, *params)
        if r != 1 or loop.time() > end:
            return r
        await asyncio.sleep(0.2)


async def _daemon_state(md, want: int, timeout: float) -> list[int]:
    """The daemon's HEARTBEAT states (custom_mode of component 191) until ``want``."""
    seen: list[int] = []

    async def watch():
        async for hb in md.subscribe_message("HEARTBEAT"):
            if hb.component_id == 191:
                s = json.loads(hb.fields_json)["custom_mode"]
                if not seen or seen[-1] != s:
                    seen.append(s)
                if s == want:
                    return

    try:
        await asyncio.wait_for(watch(), timeout)
    except asyncio.TimeoutError:
        pass
    return seen


async def _session(gcs_url: str) -> dict:
    host, port = gcs_url.split(":")[1:]
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)  # MAVSDK's defaults: system 245
    out: dict = {}
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpout://{host}:{port}")
        vehicle = await m.first_autopilot(timeout_s=10.0)
        assert vehicle is not None
        tel, act, par, md = (
            TelemetryAsync(vehicle),
            ActionAsync(vehicle),
            ParamAsync(vehicle),
            MavlinkDirectAsync(vehicle),
        )
        out["armed_before"] = await tel.armed()
        async for pv in tel.subscribe_position_velocity_ned():
            out["down_m"] = pv.position.down_m
            break
        async for q in tel.subscribe_attitude_quaternion():
            out["q_w"] = q.w
            break
        out["com_of_loss_t"] = await par.get_param_float("COM_OF_LOSS_T")
        out["ca_rotor_count"] = await par.get_param_int("CA_ROTOR_COUNT")
        out["to_idle"] = await _daemon_state(md, S.IDLE, 15.0)  # links up, parameters verified
        await act.arm()

        async def armed():
            async for a in tel.subscribe_armed():
                if a:
                    return True

        out["armed_after"] = await asyncio.wait_for(armed(), 5.0)  # HEARTBEAT is 1 Hz
        # OFFBOARD while the daemon streams: DO_SET_MODE (MAVSDK's Offboard plugin would stream its own setpoints).
        out["offboard_ack"] = await _ack(md, 1, DO_SET_MODE, 1.0, PX4_OFFBOARD)
        out["to_free_flight"] = await _daemon_state(md, S.FREE_FLIGHT, 10.0)
        out["enable_ack"] = await _ack(md, 191, Cmd.ENABLE, 1.0)
        out["push_too_hard_ack"] = await _ack_when_ready(md, 191, Cmd.PUSH, 1e4)
        # 0 = the default ramp and hold (fields_json is JSON: NaN cannot be sent)
        out["push_ack"] = await _ack(md, 191, Cmd.PUSH, 20.0, 0.0, 0.0)
        out["to_aligned"] = await _daemon_state(md, S.ALIGNED, 25.0)
        out["release_ack"] = await _ack(md, 191, Cmd.RELEASE)
        out["to_released"] = await _daemon_state(md, S.FREE_FLIGHT, 15.0)
    return out


def test_mavsdk4_flies_a_push_through_mavlink_direct(serve, tmp_path):
    h = serve("paper-group2", "--realtime", "--fc", "px4-1.15")
    daemon = start_daemon(h["daemon_config"], tmp_path / "logs")
    try:
        out = asyncio.run(asyncio.wait_for(_session(h["gcs_url"]), timeout=120))
    finally:
        daemon.terminate()
        daemon.wait(timeout=30)
    figures = h.stop()
    assert out["armed_before"] is False and out["armed_after"] is True
    assert out["down_m"] == pytest.approx(-2.0, abs=0.2) and abs(out["q_w"]) > 0.99
    assert out["com_of_loss_t"] == pytest.approx(0.5) and out["ca_rotor_count"] == 6
    assert out["to_idle"][-1] == S.IDLE
    assert out["offboard_ack"] == 0 and out["enable_ack"] == 0
    assert out["to_free_flight"][-1] == S.FREE_FLIGHT
    assert out["push_too_hard_ack"] == 2  # MAV_RESULT_DENIED: out of range
    assert out["push_ack"] == 0
    assert out["to_aligned"][-1] == S.ALIGNED and S.CONTACT in out["to_aligned"]
    assert out["release_ack"] == 0 and out["to_released"][-1] == S.FREE_FLIGHT
    assert S.RELEASING in out["to_released"]
    assert not figures["crashed"] and figures["setpoints_ignored"] == 0
