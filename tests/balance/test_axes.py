"""Axis transfers and the conventions.md signs."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline.balance.axes import (
    balance_to_tunnel,
    misalignment_rotation,
    moments_to_ball_centre,
    tunnel_to_wind_loads,
)
from pipeline.virtual_tunnel.reference_model import body_axes_in_tunnel

angles = st.floats(-np.pi, np.pi)


@settings(max_examples=50, deadline=None)
@given(angles, angles, angles)
def test_misalignment_rotation_is_proper(roll, pitch, yaw):
    r = misalignment_rotation(roll, pitch, yaw)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(r), 1.0)


def test_misalignment_order_is_z_y_x():
    # A small yaw alone turns x toward y; small roll alone turns y toward z.
    r = misalignment_rotation(0.0, 0.0, np.radians(1.0))
    assert r[1, 0] > 0
    r = misalignment_rotation(np.radians(1.0), 0.0, 0.0)
    assert r[2, 1] > 0


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, (6,), elements=st.floats(-50, 50)), angles, angles, angles)
def test_rotation_preserves_magnitudes(loads, roll, pitch, yaw):
    out = balance_to_tunnel(loads, misalignment_rotation(roll, pitch, yaw))
    assert np.isclose(np.linalg.norm(out[:3]), np.linalg.norm(loads[:3]), atol=1e-9)
    assert np.isclose(np.linalg.norm(out[3:]), np.linalg.norm(loads[3:]), atol=1e-9)


def test_moment_transfer_of_a_pure_drag():
    # Drag of 2 N on a ball 0.15 m above the balance centre (z down: c = (0, 0, -0.15)).
    # About the balance centre the moment is c x F = (0, -0.3, 0); about the ball, zero.
    c = np.array([0.0, 0.0, -0.15])
    f = np.array([2.0, 0.0, 0.0])
    loads_bmc = np.concatenate([f, np.cross(c, f)])
    np.testing.assert_allclose(moments_to_ball_centre(loads_bmc, c), [2.0, 0, 0, 0, 0, 0], atol=1e-15)


def test_wind_components_follow_conventions():
    # D = Fx, L = -Fz, Y = -Fy, M = -My.
    np.testing.assert_array_equal(tunnel_to_wind_loads([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), [1.0, -3.0, -2.0, -5.0])


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 90.0), st.floats(0.0, 360.0))
def test_body_axes_give_the_conventions_velocity(alpha, sigma):
    # conventions.md: body components of -x_t are (cos a, sin a sin s, sin a cos s).
    rot = body_axes_in_tunnel(alpha, sigma)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(rot), 1.0)
    a, s = np.radians(alpha), np.radians(sigma)
    body = rot.T @ np.array([-1.0, 0.0, 0.0])
    np.testing.assert_allclose(body, [np.cos(a), np.sin(a) * np.sin(s), np.sin(a) * np.cos(s)], atol=1e-12)
