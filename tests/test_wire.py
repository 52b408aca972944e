"""Wire constants: the harness keeps its own reading of DESIGN §5.4 and §5.2; they must
agree with the daemon's, and the daemon's with pymavlink's."""

from pymavlink.dialects.v20 import common as m

from align_agent.wire import ACCEPTED, COMPONENT, DENIED, TEMPORARILY_REJECTED, Cmd, S
from hil.run import CMD
from hil.sim import DAEMON_STATES


def test_harness_state_numbers_equal_the_daemons():
    assert {s.name: int(s) for s in S} == DAEMON_STATES


def test_design_numbers():
    assert [int(c) for c in Cmd] == [31010, 31011, 31012, 31013, 31014]
    assert COMPONENT == 191
    assert (ACCEPTED, TEMPORARILY_REJECTED, DENIED) == (0, 1, 2)
    assert [int(S[n]) for n in ("BOOT", "ALIGNED", "FAULT")] == [0, 6, 9]


def test_scripted_ground_station_commands_by_name():
    assert CMD["push"] == (COMPONENT, Cmd.PUSH)
    assert CMD["arm"] == (1, m.MAV_CMD_COMPONENT_ARM_DISARM)
