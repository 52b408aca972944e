"""The gpio trigger at the ``gpiod`` boundary: no GPIO chip exists on a CI machine, so a
stand-in for libgpiod 2's Python module records the line requests and values and plays an
instrument that holds its busy line while it measures."""

import dataclasses
import sys
import threading
import time
import types
from enum import Enum

import pytest

from align_agent.config.model import MeasureConfig


class Direction(Enum):
    INPUT = 1
    OUTPUT = 2


class Value(Enum):
    INACTIVE = 0
    ACTIVE = 1


class FakeChip:
    """Lines of one chip; an instrument on ``busy`` answers a pulse on ``out`` after ``work_s``."""

    def __init__(self, out, busy, work_s=0.05, answers=True):
        self.out, self.busy, self.work_s, self.answers = out, busy, work_s, answers
        self.values = {}
        self.log = []  # (t, line, value) of every set_value
        self.requests = []

    def request_lines(self, path, consumer=None, config=None):
        self.requests.append((path, consumer, {k: v.direction for k, v in config.items()}))
        for k, v in config.items():
            self.values[k] = getattr(v, "output_value", None) or Value.INACTIVE
        return self

    def set_value(self, line, value):
        self.log.append((time.monotonic(), line, value))
        falling = self.values.get(line) == Value.ACTIVE and value == Value.INACTIVE
        self.values[line] = value
        if line == self.out and falling and self.busy is not None and self.answers:
            self.values[self.busy] = Value.ACTIVE
            threading.Timer(self.work_s, lambda: self.values.__setitem__(self.busy, Value.INACTIVE)).start()

    def get_value(self, line):
        return self.values[line]


@pytest.fixture
def fake_gpiod(monkeypatch):
    def install(chip):
        mod = types.ModuleType("gpiod")
        line = types.ModuleType("gpiod.line")
        line.Direction, line.Value = Direction, Value

        @dataclasses.dataclass
        class LineSettings:
            direction: Direction = Direction.INPUT
            output_value: Value | None = None

        mod.LineSettings, mod.request_lines, mod.line = LineSettings, chip.request_lines, line
        monkeypatch.setitem(sys.modules, "gpiod", mod)
        monkeypatch.setitem(sys.modules, "gpiod.line", line)
        return chip

    return install


CFG = dataclasses.replace(MeasureConfig(), trigger="gpio", gpio_chip="/dev/gpiochip4", gpio_line=17, gpio_pulse_ms=20.0)


def _wait(trigger, timeout=2.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        out = trigger.poll()
        if out is not None:
            return out
        time.sleep(0.005)
    return None


def test_pulse_and_busy_line_answer(fake_gpiod):
    from align_agent.daemon.instrument import make_trigger

    chip = fake_gpiod(FakeChip(out=17, busy=27, work_s=0.05))
    t = make_trigger(dataclasses.replace(CFG, gpio_busy_line=27), None)
    assert chip.requests == [("/dev/gpiochip4", "align-agent", {17: Direction.OUTPUT, 27: Direction.INPUT})]
    t.fire({"index": 1})
    answer, failure = _wait(t)
    # busy_s counts from the end of the pulse; the fake's instrument starts its 50 ms then, so
    # on a loaded machine the daemon's thread may see less of it
    assert failure is None and 0.0 < answer["busy_s"] <= 0.5
    (t_on, l1, v1), (t_off, l2, v2) = chip.log
    assert (l1, v1, l2, v2) == (17, Value.ACTIVE, 17, Value.INACTIVE)
    assert 0.019 <= t_off - t_on <= 0.1  # gpio_pulse_ms 20: a sleep never ends early, may end late


def test_busy_never_raised_is_a_failed_measurement_and_no_busy_line_no_answer(fake_gpiod):
    from align_agent.daemon.instrument import make_trigger

    fake_gpiod(FakeChip(out=17, busy=27, answers=False))
    t = make_trigger(dataclasses.replace(CFG, gpio_busy_line=27), None)
    t.fire({})
    assert _wait(t) == (None, "instrument: busy line never went active")
    chip = fake_gpiod(FakeChip(out=17, busy=None))
    t = make_trigger(CFG, None)
    t.fire({})
    t._thread.join(2)
    assert t.poll() is None and len(chip.log) == 2  # pulsed; the window lasts its duration
