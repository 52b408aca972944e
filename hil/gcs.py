"""A scripted ground station inside the harness: its COMMAND_LONGs enter the fake
flight controller's ground-station link exactly as a ground station's frames
arrive (packed, parsed back), so the flight controller handles or forwards them
as it would.  Optionally signs them (MAVLink 2 signing, link id 0).
"""

from __future__ import annotations

from .links import mavlink2


class ScriptedGcs:
    def __init__(self, sysid: int = 255, compid: int = 190, key: bytes | None = None, timestamp: int | None = None):
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        if key is not None:
            from align_agent.daemon.signing import signing_time

            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = signing_time() if timestamp is None else timestamp
        self.parser = mavlink2.MAVLink(None)  # the flight controller's side: no key, accepts what arrives
        self.sent: list[tuple[int, bytes]] = []  # (target component, frame), for replays

    def command(self, harness, target_comp: int, cmd: int, params=(0.0,) * 7) -> bytes:
        p = list(params) + [0.0] * (7 - len(params))
        msg = self.mav.command_long_encode(harness.cfg.mavlink.system_id, target_comp, cmd, 0, *p)
        frame = msg.pack(self.mav)
        self.sent.append((target_comp, frame))
        self.send_frame(harness, frame)
        return frame

    def send_frame(self, harness, frame: bytes) -> None:
        for m in self.parser.parse_buffer(frame) or []:
            harness.fc.handle("gcs", m, harness.t)


__all__ = ["ScriptedGcs"]
