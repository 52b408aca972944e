"""The flight controller's pty end as a UART's TX buffer: whole frames, and which drops a
reader can ever see (docs: hil/README.md, "Link")."""

import os

from hil.links import PtyLink


def _drain(fd: int) -> None:
    os.set_blocking(fd, False)
    while True:
        try:
            if not os.read(fd, 65536):
                return
        except BlockingIOError:
            return


def test_a_full_tx_buffer_drops_whole_frames_and_counts_those_no_later_frame_shows():
    """Nobody reads the slave: the kernel's buffer, then the TX buffer fill, and frames are
    dropped whole; they all come after the last frame queued.  Read out, the next frame is
    queued: the drops are now followed by a sequence number a reader sees, so none is last.
    Must fail: ``tx_dropped_last`` not cleared when a frame is queued."""
    link = PtyLink("companion", 1, 1)
    try:
        frame = bytes(range(200))
        for _ in range(10000):
            link.write(frame)
            if link.tx_dropped_frames == 3:
                break
        assert link.tx_dropped_frames == 3
        assert link.tx_dropped_last == 3
        _drain(link._slave)
        link.write(frame)
        assert link.tx_dropped_frames == 3
        assert link.tx_dropped_last == 0
    finally:
        link.close()
