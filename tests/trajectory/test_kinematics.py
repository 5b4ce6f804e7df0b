"""Euler angles to quaternions and direction cosines, against scipy's rotations."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline.trajectory.kinematics import euler_to_quaternion, quaternion_to_dcm, quaternion_to_euler

yaw = st.floats(-np.pi, np.pi)
pitch = st.floats(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3)
roll = st.floats(-np.pi, np.pi)


@settings(max_examples=100, deadline=None)
@given(yaw, pitch, roll)
def test_quaternion_matches_scipy_3_2_1(psi, theta, phi):
    # 3-2-1: yaw about Z, pitch about the new y, roll about the new x (intrinsic "ZYX").
    expected = Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat()  # (x, y, z, w)
    expected = np.array([expected[3], *expected[:3]])
    q = euler_to_quaternion(psi, theta, phi)
    assert np.isclose(np.linalg.norm(q), 1.0)
    assert min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-12


@settings(max_examples=100, deadline=None)
@given(yaw, pitch, roll)
def test_dcm_is_eq_2_and_matches_scipy(psi, theta, phi):
    m = quaternion_to_dcm(euler_to_quaternion(psi, theta, phi))
    np.testing.assert_allclose(m, Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix(), atol=1e-12)
    # Eq. 2 of the paper, element by element.
    cf, sf, ct, st_, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    eq2 = np.array(
        [
            [ct * cp, sf * st_ * cp - cf * sp, cf * st_ * cp + sf * sp],
            [ct * sp, sf * st_ * sp + cf * cp, cf * st_ * sp - sf * cp],
            [-st_, sf * ct, cf * ct],
        ]
    )
    np.testing.assert_allclose(m, eq2, atol=1e-12)
    back = np.array(quaternion_to_euler(euler_to_quaternion(psi, theta, phi)[None, :])).ravel()
    # Angles are compared on the circle: a roll of +pi comes back as -pi (regression:
    # hypothesis found phi = 3.14159265358979 failing a plain comparison).
    wrapped = np.angle(np.exp(1j * (back - np.array([psi, theta, phi]))))
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)


def test_paper_misprint_would_be_wrong():
    # Regression with a reason: Eqs. 19 and 21 as printed (with '+') give a different,
    # non-unit quaternion for a general attitude; the corrected ones must not.
    psi, theta, phi = np.radians([20.0, 70.0, 30.0])
    c = lambda a: np.cos(a / 2)  # noqa: E731
    s = lambda a: np.sin(a / 2)  # noqa: E731
    printed_xi = s(phi) * c(theta) * c(psi) + c(phi) * s(theta) * s(psi)
    q = euler_to_quaternion(psi, theta, phi)
    assert not np.isclose(printed_xi, q[1])


@settings(max_examples=200, deadline=None)
@given(
    st.integers(2, 40),
    st.booleans(),
    st.floats(-100.0, 500.0, allow_nan=False),
    st.integers(0, 2**31),
)
def test_grid_interval_is_the_bracketing_cell(n, uniform, x, seed):
    # kernel.interval tries the uniform-spacing guess first; it must give the bisection's
    # answer on any increasing grid (clipped at both ends), uniform or not.
    from pipeline.trajectory.kernel import interval

    rng = np.random.default_rng(seed)
    grid = np.linspace(0.0, 360.0, n) if uniform else np.cumsum(rng.uniform(0.5, 30.0, n))
    expected = int(np.clip(np.searchsorted(grid, x, side="right") - 1, 0, n - 2))
    assert interval(grid, x) == expected
    for node in grid:  # on a grid line: the cell above it (the last cell at the end)
        assert interval(grid, float(node)) == int(np.clip(np.searchsorted(grid, node, side="right") - 1, 0, n - 2))
    assert interval(grid, float("nan")) == 0
