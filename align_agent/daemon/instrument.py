"""The instrument trigger of a measurement window (``measure.trigger``).

- ``none``: nothing fires; the window lasts ``measure.duration``.
- ``command``: ``measure.command`` (argv, no shell) runs on its own thread with the
  measurement record as JSON on stdin; exit 0 with JSON on stdout is the
  instrument's answer, anything else a failed measurement with the reason
  (``instrument: exit 3: <stderr tail>``, ``instrument-timeout``,
  ``instrument: bad answer``).  The control loop only polls a slot.
- ``mavlink``: a COMMAND_LONG to the flight controller when the window opens,
  MAV_CMD_DO_DIGICAM_CONTROL (203, shoot) or MAV_CMD_DO_SET_RELAY (181, the relay
  on, and off again when the window closes); the window lasts ``measure.duration``.

- ``gpio``: a pulse of ``measure.gpio_pulse_ms`` on output line ``measure.gpio_line``
  of ``measure.gpio_chip`` through the Linux GPIO character device (the ``gpiod``
  package, libgpiod 2); with ``measure.gpio_busy_line``, the instrument holds that
  input active while it measures and its release is the answer.  The lines are
  requested when the daemon starts, so a wrong chip or line fails at start-up.
"""

from __future__ import annotations

import json
import subprocess
import threading

from ..config.model import MeasureConfig

MAV_CMD_DO_DIGICAM_CONTROL = 203
MAV_CMD_DO_SET_RELAY = 181
STDERR_TAIL = 120  # characters of the command's stderr kept in a failure reason


class _ThreadedTrigger:
    """A trigger whose instrument answers on a thread: it puts ``(answer, failure)`` in a
    slot, which the control loop's :meth:`poll` takes once."""

    def __init__(self):
        self._slot: tuple[dict | None, str | None] | None = None
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def _put(self, out) -> None:
        with self._lock:
            self._slot = out

    def poll(self) -> tuple[dict | None, str | None] | None:
        with self._lock:
            out, self._slot = self._slot, None
        return out

    def close(self) -> None:
        pass


class CommandTrigger(_ThreadedTrigger):
    """Runs ``argv`` once per window on a thread; :meth:`poll` returns ``(answer, failure)`` once."""

    def __init__(self, argv: tuple[str, ...], timeout: float):
        super().__init__()
        self.argv, self.timeout = list(argv), timeout

    def fire(self, record: dict) -> None:
        self._slot = None
        self._thread = threading.Thread(target=self._run, args=(json.dumps(record),), daemon=True)
        self._thread.start()

    def _run(self, payload: str) -> None:
        try:
            r = subprocess.run(self.argv, input=payload, capture_output=True, text=True, timeout=self.timeout)
        except subprocess.TimeoutExpired:
            out = (None, "instrument-timeout")
        except OSError as e:
            out = (None, f"instrument: cannot run: {e}")
        else:
            if r.returncode != 0:
                out = (None, f"instrument: exit {r.returncode}: {r.stderr.strip()[-STDERR_TAIL:]}")
            else:
                try:
                    answer = json.loads(r.stdout) if r.stdout.strip() else {}
                    out = (answer if isinstance(answer, dict) else {"answer": answer}, None)
                except ValueError:
                    out = (None, "instrument: bad answer (stdout is not JSON)")
        self._put(out)


class MavlinkTrigger:
    """A COMMAND_LONG to the flight controller at the window's open (and close, for a relay)."""

    def __init__(self, cfg: MeasureConfig, send_command):
        self.kind, self.relay, self.send = cfg.mavlink, cfg.relay, send_command

    def fire(self, record: dict) -> None:
        if self.kind == "digicam":
            self.send(MAV_CMD_DO_DIGICAM_CONTROL, (0, 0, 0, 0, 1, 0, 0))  # param5 1: shoot
        else:
            self.send(MAV_CMD_DO_SET_RELAY, (self.relay, 1, 0, 0, 0, 0, 0))

    def poll(self):
        return None

    def close(self) -> None:
        if self.kind == "relay":
            self.send(MAV_CMD_DO_SET_RELAY, (self.relay, 0, 0, 0, 0, 0, 0))


class GpioTrigger(_ThreadedTrigger):
    """Pulse a GPIO output at the window's open; optionally wait for a busy input to clear."""

    BUSY_START_S = 0.2  # s for the instrument to raise busy after the pulse

    def __init__(self, cfg: MeasureConfig, timeout: float):
        try:
            import gpiod  # the optional dependency: pip install 'align-agent[gpio]'
        except ImportError:
            from ..config import ConfigError

            raise ConfigError(
                "measure.trigger", "gpio needs the gpiod package: pip install 'align-agent[gpio]'"
            ) from None
        from gpiod.line import Direction, Value

        self._Value = Value
        self.line, self.busy, self.pulse_s, self.timeout = (
            cfg.gpio_line,
            cfg.gpio_busy_line,
            cfg.gpio_pulse_ms / 1000.0,
            timeout,
        )
        config = {self.line: gpiod.LineSettings(direction=Direction.OUTPUT, output_value=Value.INACTIVE)}
        if self.busy is not None:
            config[self.busy] = gpiod.LineSettings(direction=Direction.INPUT)
        self.request = gpiod.request_lines(cfg.gpio_chip, consumer="align-agent", config=config)
        super().__init__()

    def fire(self, record: dict) -> None:
        self._slot = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import time

        V = self._Value
        try:
            self.request.set_value(self.line, V.ACTIVE)
            time.sleep(self.pulse_s)
            self.request.set_value(self.line, V.INACTIVE)
            if self.busy is None:
                return  # no answer line: the window lasts its duration
            t0 = time.monotonic()
            while self.request.get_value(self.busy) != V.ACTIVE:
                if time.monotonic() - t0 > self.BUSY_START_S:
                    self._put((None, "instrument: busy line never went active"))
                    return
                time.sleep(0.001)
            while self.request.get_value(self.busy) == V.ACTIVE:
                if time.monotonic() - t0 > self.timeout:
                    self._put((None, "instrument-timeout"))
                    return
                time.sleep(0.001)
            self._put(({"busy_s": round(time.monotonic() - t0, 4)}, None))
        except OSError as e:
            self._put((None, f"instrument: gpio: {e}"))


class NoTrigger:
    def fire(self, record: dict) -> None:
        pass

    def poll(self):
        return None

    def close(self) -> None:
        pass


def make_trigger(cfg: MeasureConfig, send_command):
    """The trigger ``measure.trigger`` names; ``send_command(cmd, params7)`` sends a COMMAND_LONG to the FC."""
    return {
        "none": lambda: NoTrigger(),
        "command": lambda: CommandTrigger(cfg.command, min(cfg.command_timeout, cfg.duration + 1.0)),
        "mavlink": lambda: MavlinkTrigger(cfg, send_command),
        "gpio": lambda: GpioTrigger(cfg, cfg.command_timeout),
    }[cfg.trigger]()
