"""The daemon's ports: its MAVLink links (the flight controller's, a ground station's) and
the selector that wakes the loop on them and on the foot sensors' serial port."""

from __future__ import annotations

import selectors

from .mavlink_io import link_fd, open_link

FEET = "feet"  # the foot sensors' port among a wake-up's sources


class Ports:
    """``connect(url, sysid)`` opens a link (:func:`open_link`); any object with pymavlink's
    ``mav`` and ``recv_msg()`` serves, and one without a file descriptor (``fd`` None) is
    read on every wake-up rather than selected. ``on_send(msg)``: every message sent."""

    def __init__(self, cfg, on_send, connect=open_link):
        sysid = cfg.mavlink.system_id
        self.fc = connect(cfg.links.fc, sysid)
        self.gcs = connect(cfg.links.gcs, sysid) if cfg.links.gcs else None
        self.links = [c for c in (self.fc, self.gcs) if c is not None]
        self.sel = selectors.DefaultSelector()
        self.unselected = []  # links without a file descriptor
        for c in self.links:
            c.mav.set_send_callback(on_send)
            fd = link_fd(c)
            if fd is None:
                self.unselected.append(c)
            else:
                self.sel.register(fd, selectors.EVENT_READ, c)

    def register_feet(self, fd: int) -> None:
        self.sel.register(fd, selectors.EVENT_READ, FEET)

    def unregister(self, fd: int) -> None:
        self.sel.unregister(fd)

    def ready(self, timeout: float) -> list:
        """The sources with data within ``timeout`` s: :data:`FEET` and links."""
        return [key.data for key, _ in self.sel.select(timeout)] + self.unselected

    def close(self) -> None:
        for c in self.links:
            c.close()
        self.sel.close()


__all__ = ["FEET", "Ports"]
