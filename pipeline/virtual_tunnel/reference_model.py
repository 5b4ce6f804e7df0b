"""The stand-in ball of ``reference-model.md``: the demo campaign's ground truth.

The reduction never imports this module; tests and the virtual tunnel do.
"""

from __future__ import annotations

import numpy as np

#: Full-size ball (conventions.md).
DIAMETER_M = 0.190
LENGTH_M = 0.300
REFERENCE_AREA_M2 = np.pi * DIAMETER_M**2 / 4.0
REFERENCE_LENGTH_M = 0.300

#: Stand-in paint constants (reference-model.md).
PAINT_P_REF_PA = 101325.0
PAINT_T_REF_K = 293.15


def _wrap180(angle_deg):
    """Wrap into (-180, 180]."""
    return 180.0 - np.mod(180.0 - np.asarray(angle_deg, dtype=float), 360.0)


def seam_side_force_shape(sigma_deg):
    """``sum_k sgn(t_k) exp(-((|t_k| - 60)/15)^2)``, ``t_k = sigma + 90 k`` wrapped."""
    s = np.asarray(sigma_deg, dtype=float)
    total = np.zeros_like(s)
    for k in range(4):
        t = _wrap180(s + 90.0 * k)
        total = total + np.sign(t) * np.exp(-(((np.abs(t) - 60.0) / 15.0) ** 2))
    return total


def reference_coefficients(alpha_deg, sigma_deg):
    """The stand-in C_D, C_L, C_Y, C_M for ``alpha`` in [0, 90] deg.

    Parameters
    ----------
    alpha_deg, sigma_deg : array_like
        Angle of attack and lace angle. [deg]

    Returns
    -------
    dict of ndarray
        ``CD``, ``CL``, ``CY``, ``CM`` (dimensionless), broadcast over the inputs.
    """
    a = np.radians(np.asarray(alpha_deg, dtype=float))
    s_deg = np.asarray(sigma_deg, dtype=float)
    s = np.radians(s_deg)
    a, s = np.broadcast_arrays(a, s)
    s_deg = np.broadcast_to(s_deg, a.shape)
    sa2 = np.sin(a) ** 2
    cd = (0.15 + 0.45 * sa2) * (1.0 + 0.03 * sa2 * np.cos(4.0 * s))
    cl = 0.35 * np.sin(2.0 * a)
    cm = 0.12 * np.sin(2.0 * a)
    wl = np.sin(2.0 * a) ** 2 * (1.0 - np.sin(a) ** 4)
    ws = np.sin(a) ** 4
    cy = -(0.05 * wl * np.sin(s) + 0.06 * ws * seam_side_force_shape(s_deg))
    return {"CD": cd, "CL": cl, "CY": cy, "CM": cm}


def body_axes_in_tunnel(alpha_deg, sigma_deg):
    """Rotation matrix whose columns are ``x_b, y_b, z_b`` in tunnel axes (conventions.md).

    Returns
    -------
    (3, 3) ndarray
        Carries body-axis vectors into tunnel axes.
    """
    a, s = np.radians(alpha_deg), np.radians(sigma_deg)
    x_b = np.array([-np.cos(a), 0.0, -np.sin(a)])
    y0 = np.array([0.0, -1.0, 0.0])
    z0 = np.array([-np.sin(a), 0.0, np.cos(a)])
    y_b = np.cos(s) * y0 + np.sin(s) * z0
    z_b = -np.sin(s) * y0 + np.cos(s) * z0
    return np.column_stack([x_b, y_b, z_b])
