"""MAVSDK (mavsdk-grpc, the asyncio API with its bundled mavsdk_server) against
the fake flight controller: connection, armed state, telemetry, arming."""

import asyncio
import socket

import mavsdk_grpc
import pytest


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


async def _session(gcs_url: str) -> dict:
    host, port = gcs_url.split(":")[1:]
    drone = mavsdk_grpc.System(port=_free_port())
    await drone.connect(system_address=f"udpout://{host}:{port}")
    out = {}
    async for state in drone.core.connection_state():
        if state.is_connected:
            out["connected"] = True
            break
    async for armed in drone.telemetry.armed():
        out["armed_before"] = armed
        break
    async for pv in drone.telemetry.position_velocity_ned():
        out["down_m"] = pv.position.down_m
        break
    async for att in drone.telemetry.attitude_quaternion():
        out["q_w"] = att.w
        break
    await drone.action.arm()
    async for armed in drone.telemetry.armed():
        if armed:
            out["armed_after"] = True
            break
    drone._stop_mavsdk_server()
    return out


def test_mavsdk_connects_sees_telemetry_and_arms(serve):
    h = serve("paper-group2", "--realtime")
    out = asyncio.run(asyncio.wait_for(_session(h["gcs_url"]), timeout=60))
    figures = h.stop()
    assert out["connected"]
    assert out["armed_before"] is False
    assert out["down_m"] == pytest.approx(-2.0, abs=0.05)
    assert abs(out["q_w"]) > 0.99
    assert out["armed_after"] is True
    assert any(e.endswith("armed") for e in figures["fc_events"])
