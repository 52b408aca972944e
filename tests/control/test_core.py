"""The control core's cycle: the free-flight torque bias on the released axes, and the
foot balance's torque only while the command asks for it."""

import numpy as np
import pytest

from align_agent.control.core import Command, ControlCore
from align_agent.control.state import MotionReference, VehicleState
from align_agent.load import load_config

CFG = load_config("paper-hex")
BIAS = np.array([0.0, 0.0, 0.0, 0.2, -0.1, 0.05])  # N, N m: a CoM offset's torque, as the observer learns it


def _wrench(core, cmd, feet=(0.0, 0.0, 0.0), cycles=5):
    """The actuation wrench after ``cycles`` samples, 2 ms apart, of a vehicle at rest."""
    for k in range(cycles):
        st = VehicleState(1.0 + 0.002 * k, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
        core.sense(st, np.array(feet))
        core.act(st, cmd)
    return core.w_a.copy()


def _core():
    core = ControlCore(CFG)
    core.observer.bias = BIAS.copy()
    core.observer.learning_bias = False
    return core


def test_released_axes_cancel_the_free_flight_torque_bias_and_hold_axes_do_not():
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    held = _wrench(_core(), Command(ref, s_lin=1.0, s_ang=0.0))
    released = _wrench(_core(), Command(ref, s_lin=1.0, s_ang=1.0))
    a = np.array([0.0, 0.0, -1.0])
    b = BIAS[3:] - (BIAS[3:] @ a) * a  # the part about x_E, y_E; yaw stays under attitude control
    assert np.allclose(released[3:] - held[3:], -b, atol=1e-9)
    half = _wrench(_core(), Command(ref, s_lin=1.0, s_ang=0.5))
    assert np.allclose(half[3:] - held[3:], -0.5 * b, atol=1e-9)  # faded with the release


def test_no_feed_forward_while_the_bias_is_being_learned():
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    core = _core()
    core.observer.learning_bias = True
    released = _wrench(core, Command(ref, s_lin=1.0, s_ang=1.0))
    plain = ControlCore(CFG)
    plain.observer.learning_bias = True
    assert np.allclose(released, _wrench(plain, Command(ref, s_lin=1.0, s_ang=1.0)))


@pytest.mark.parametrize("balance", [0.0, 1.0])
def test_the_balance_torque_enters_only_when_commanded(balance):
    ref = MotionReference(p_W=np.zeros(3), R_W_B=np.eye(3))
    uneven = (2.0, 9.0, 9.0)
    a = _wrench(ControlCore(CFG), Command(ref, s_lin=1.0, s_ang=1.0, balance=balance), feet=uneven)
    b = _wrench(ControlCore(CFG), Command(ref, s_lin=1.0, s_ang=1.0, balance=0.0), feet=uneven)
    if balance == 0.0:
        assert np.allclose(a, b)
    else:
        # F a x c pushes the light foot (foot 1, on +x_E at first_foot_deg 0) down: a torque
        # about the axis normal to a and to foot 1's arm.
        d = a[3:] - b[3:]
        assert np.linalg.norm(d) > 0.0 and abs(d @ np.array([0.0, 0.0, -1.0])) < 1e-12
