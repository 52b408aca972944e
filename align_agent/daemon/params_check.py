"""Start-up check of the flight controller's parameters (DESIGN §5.1).

The names and values of ``firmware.params_file`` are read from the flight
controller with PARAM_REQUEST_READ (re-asked each second for those still
missing) until all answered or ``firmware.timeout`` passed.  The result is
one line, ``FC parameters OK`` or ``FC parameters differ: ...``, that the
state machine uses to refuse ENABLE.  Pure apart from the clock it is given.
"""

from __future__ import annotations

import math

from ..config import ConfigError
from ..config.model import Config
from ..params import decode_value, differences, read_params


class ParamCheck:
    def __init__(self, cfg: Config):
        f = cfg.firmware
        self.tolerance, self.timeout = f.tolerance, f.timeout
        self.expected = {}
        if f.params_file:
            try:
                self.expected = read_params(f.params_file)
            except (OSError, ValueError) as e:
                raise ConfigError("firmware.params_file", f"cannot read {f.params_file}: {e}") from None
        self.values: dict[str, float] = {}
        self.t_start: float | None = None
        self._next_ask = -math.inf
        self.done = not self.expected
        self.ok = True
        self.note = "FC parameters not checked (firmware.params_file is null)" if self.done else ""

    def due(self, now: float) -> list[str]:
        """Names to ask for now (none once the check is done)."""
        if self.done:
            return []
        if self.t_start is None:
            self.t_start = now
        if now - self.t_start > self.timeout:
            self._finish()
            return []
        if now < self._next_ask:
            return []
        self._next_ask = now + 1.0
        return [n for n in self.expected if n not in self.values]

    def on_value(self, msg) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        name = name.rstrip("\x00")
        if name in self.expected and not self.done:
            self.values[name] = decode_value(msg.param_value, msg.param_type)
            if len(self.values) == len(self.expected):
                self._finish()

    def _finish(self) -> None:
        self.done = True
        diffs = differences(self.expected, self.values, self.tolerance)
        self.ok = not diffs
        self.note = "FC parameters OK" if self.ok else "FC parameters differ: " + "; ".join(diffs)
