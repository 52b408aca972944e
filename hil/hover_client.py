"""A trivial companion for the harness: holds a pose with a PD controller and
streams SET_ACTUATOR_CONTROL_TARGET, echoing each state's ``time_usec``.

It stands in for the daemon in the harness's own tests and benchmark (so the
harness can be measured without the daemon).  Lean on purpose: a raw UDP
socket and pymavlink's parser, no mavutil receive loop.
"""

from __future__ import annotations

import os
import select
import socket
import time

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from .hold import HoldController  # noqa: E402
from .physics.body import quat_to_rot  # noqa: E402


class HoverClient:
    def __init__(
        self,
        url: str,
        cfg,
        sysid: int = 1,
        compid: int = 191,
        feet_port: str | None = None,
        hold_at: tuple | None = None,
    ):
        kind, host, port = url.split(":")
        if kind != "udpout":
            raise ValueError("HoverClient speaks UDP only (udpout:HOST:PORT)")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect((host, int(port)))
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.hold = HoldController(cfg)
        self.n = len(cfg.vehicle.rotors)
        self.states = 0
        self.last_time_usec = -1
        self.engaged = False
        if hold_at is not None:  # (p_W, yaw): a fixed reference, independent of the first sample's noise
            import math

            p, yaw = hold_at
            c, s_ = math.cos(yaw), math.sin(yaw)
            self.hold.engage(np.asarray(p, dtype=float), np.array(((c, -s_, 0.0), (s_, c, 0.0), (0.0, 0.0, 1.0))))
            self.engaged = True
        self.feet_fd = None
        if feet_port:
            self.feet_fd = os.open(feet_port, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
        self.messages: list = []  # non-state messages seen (for tests)
        # The hold's integral runs only once the flight controller reports armed: on the
        # stand it would sum however many states the wall clock let through before the
        # harness went lockstep, and a seed's run would depend on that count.
        self.armed = False
        self._send(
            self.mav.heartbeat_encode(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        )

    def _send(self, msg) -> None:
        try:
            self.sock.send(msg.pack(self.mav))
        except OSError:
            pass

    def poll(self, timeout: float = 0.01) -> int:
        """Handle one datagram (waiting up to ``timeout`` s); returns states handled."""
        # The feet pty too: a lockstep harness waits for this period's foot frames to be
        # read before it sends the state (20 ms at most), so an unread pty paces it.
        fds = (self.sock,) if self.feet_fd is None else (self.sock, self.feet_fd)
        ready, _, _ = select.select(fds, (), (), timeout)
        handled = 0
        if self.feet_fd is not None and self.feet_fd in ready:
            try:
                os.read(self.feet_fd, 65536)  # keep the pty drained; frames are not used
            except BlockingIOError:
                pass
            except OSError:
                os.close(self.feet_fd)
                self.feet_fd = None
        if self.sock in ready:
            try:
                data = self.sock.recv(65535)
            except OSError:
                return handled
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() == "ODOMETRY":
                    self._on_state(m)
                    handled += 1
                elif m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                    self.armed = bool(m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
                    if len(self.messages) < 1000:
                        self.messages.append(m)
                elif m.get_type() != "BAD_DATA" and len(self.messages) < 1000:
                    self.messages.append(m)
        return handled

    def _on_state(self, m) -> None:
        R = quat_to_rot(m.q)
        p = np.array((m.x, m.y, m.z))
        v_B = np.array((m.vx, m.vy, m.vz))
        v = R @ v_B if m.child_frame_id == mavlink2.MAV_FRAME_BODY_FRD else v_B
        w = np.array((m.rollspeed, m.pitchspeed, m.yawspeed))
        if not self.engaged:
            self.hold.engage(p, R)
            self.engaged = True
        controls = self.hold.command(p, v, R, w, integrate=self.armed).tolist() + [0.0] * (8 - self.n)
        self._send(self.mav.set_actuator_control_target_encode(m.time_usec, 0, 1, 1, controls))
        self.states += 1
        self.last_time_usec = m.time_usec

    def run_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.poll(0.01)

    def close(self) -> None:
        self.sock.close()
        if self.feet_fd is not None:
            os.close(self.feet_fd)
