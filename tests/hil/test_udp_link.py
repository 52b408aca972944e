"""The fake flight controller's UDP server link: it sends to the peers it has heard."""

import socket
import time

from hil.links import UdpServerLink
from hil.links import mavlink2 as mav


def test_a_udp_link_listens_once_a_peer_is_heard_and_not_while_cut():
    """Streams to a UDP link nobody has opened are not encoded (``listening``, which the
    fake flight controller checks); a datagram from a ground station starts them."""
    link = UdpServerLink("gcs", 1, 1)
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert not link.listening
        gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        hb = gcs.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(gcs)
        peer.sendto(hb, (link.host, link.port))
        end = time.monotonic() + 2.0
        while link.peer is None and time.monotonic() < end:
            link.recv()
            time.sleep(0.001)
        assert link.listening and link.rx_messages == 1
        link.enabled = False  # a cut link reaches nobody
        assert not link.listening
    finally:
        peer.close()
        link.close()
