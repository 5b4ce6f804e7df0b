"""Attitude kinematics: Euler angles, quaternions, direction cosines (Stevens & Lewis)."""

from __future__ import annotations

import math

import numpy as np


def euler_to_quaternion(yaw_rad, pitch_rad, roll_rad):
    """Quaternion ``(chi, xi, eta, zeta)`` of the 3-2-1 Euler angles (Psi, Theta, Phi).

    The paper's Eqs. 18-21 with the two misprints of Eqs. 19 and 21 corrected
    (conventions.md): the ``+`` there is a ``-`` in the standard conversion.

    Returns
    -------
    (4,) ndarray
        Scalar first, unit norm.
    """
    cf, sf = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    ct, st = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cp, sp = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return np.array(
        [
            cf * ct * cp + sf * st * sp,
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
        ]
    )


def quaternion_to_dcm(quaternion):
    """Eq. 3: the matrix ``[m_ij]`` carrying body-axis vectors into field axes.

    Parameters
    ----------
    quaternion : (4,) or (n, 4) array_like
        ``(chi, xi, eta, zeta)``, normalised here.

    Returns
    -------
    (3, 3) or (n, 3, 3) ndarray
    """
    q = np.asarray(quaternion, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    c, x, e, z = np.moveaxis(q, -1, 0)
    m = np.stack(
        [
            np.stack([c * c + x * x - e * e - z * z, 2 * (x * e - c * z), 2 * (x * z + c * e)], axis=-1),
            np.stack([2 * (x * e + c * z), c * c - x * x + e * e - z * z, 2 * (e * z - c * x)], axis=-1),
            np.stack([2 * (z * x - c * e), 2 * (e * z + c * x), c * c + z * z - x * x - e * e], axis=-1),
        ],
        axis=-2,
    )
    return m


def direction_vector(elevation_rad, azimuth_rad):
    """Unit vector in field axes (Z down) at an elevation above the horizontal and an
    azimuth from X_E toward Y_E."""
    ce = math.cos(elevation_rad)
    return np.array([ce * math.cos(azimuth_rad), ce * math.sin(azimuth_rad), -math.sin(elevation_rad)])


def quaternion_to_euler(quaternion):
    """3-2-1 Euler angles (yaw, pitch, roll) [rad] of quaternions (n, 4) (for outputs)."""
    m = quaternion_to_dcm(quaternion)
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    pitch = -np.arcsin(np.clip(m[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    return yaw, pitch, roll
