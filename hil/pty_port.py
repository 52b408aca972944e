"""Pseudo-terminal pairs for the harness's serial devices (foot MCU, TELEM link)."""

from __future__ import annotations

import os
import pty
import termios
import tty


def open_pty() -> tuple[int, int, str]:
    """A raw, non-echoing pty: (master fd, non-blocking; slave fd, kept open; slave path)."""
    master, slave = pty.openpty()
    tty.setraw(slave)
    attrs = termios.tcgetattr(slave)
    attrs[3] &= ~termios.ECHO
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


def close_fds(*fds: int) -> None:
    for fd in fds:
        try:
            os.close(fd)
        except OSError:
            pass
