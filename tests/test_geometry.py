"""Rotations: the geodesic blend the exits restore the attitude with; the per-cycle clip."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from align_agent.geometry import axis_angle_to_rot, blend_rotation, clip, euler_to_rot


def test_the_blend_goes_along_the_geodesic():
    R0, R1 = np.eye(3), axis_angle_to_rot([0.0, 1.0, 0.0], math.radians(20.0))
    half = blend_rotation(R0, R1, 0.5)
    assert np.allclose(half, axis_angle_to_rot([0.0, 1.0, 0.0], math.radians(10.0)))
    assert np.allclose(blend_rotation(R0, R1, 1.0), R1) and np.allclose(blend_rotation(R0, R1, 0.0), R0)


@settings(max_examples=300, deadline=None)
@given(
    roll=st.floats(-0.5, 0.5),
    pitch=st.floats(-0.5, 0.5),
    yaw=st.floats(-3.0, 3.0),
    tiny=st.sampled_from([0.0, 1e-16, 1e-12, 1e-9, 3e-9, 1e-8, 1e-7]),
    s=st.floats(0.0, 1.0),
)
def test_the_blend_of_nearly_equal_attitudes_is_a_rotation(roll, pitch, yaw, tiny, s):
    """Invariant: finite and orthonormal, also where the trace says an angle the skew part
    rounds to nothing.  Must fail: the axis divided by sin(angle) without a guard (NaN)."""
    R0 = euler_to_rot(roll, pitch, yaw)
    R1 = R0 @ axis_angle_to_rot([1.0, 0.0, 0.0], tiny) if tiny else R0.copy()
    B = blend_rotation(R0, R1, s)
    assert np.isfinite(B).all()
    assert np.allclose(B.T @ B, np.eye(3), atol=1e-9)


def test_clip_is_np_clip_in_place_and_not():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(200, 6)) * 3.0
    lo, hi = -np.abs(rng.normal(size=6)), np.abs(rng.normal(size=6))
    assert np.array_equal(clip(x, lo, hi), np.clip(x, lo, hi))
    y = x.copy()
    got = clip(y, -1.0, 0.5, out=y)
    assert got is y and np.array_equal(y, np.clip(x, -1.0, 0.5))
