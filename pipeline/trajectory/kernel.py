"""The compiled equations of motion (numba): the one right-hand side of every flight.

The single-kick path (``solve_ivp``), the batch kernel and the derived time histories all
call these functions, so there is one statement of Eqs. 1, 4-9 and 12-17 and one bilinear
lookup. The table is a ``(n_tables, n_alpha, n_sigma + 1, 4)`` array of ``CD, CL, CY,
CM`` with the first sigma repeated + 360 at the end (periodic in sigma).
"""

from __future__ import annotations

import math

from numba import njit

RAD = math.pi / 180.0

#: Gain of the constraint term that keeps the quaternion at unit norm [1/s].
QUATERNION_NORM_GAIN = 1.0

# Ball and air parameters of one kick: the (8,) rows handed to the kernel.
MASS, I_L, I_T, RHO, G, WX, WY, WZ = range(8)


@njit(cache=True, error_model="numpy")
def interval(grid, x):
    """``i`` with ``grid[i] <= x < grid[i + 1]``, clipped to ``[0, len(grid) - 2]``."""
    lo, hi = 0, grid.shape[0] - 2
    if x <= grid[0]:
        return 0
    # A uniform grid's interval is where the spacing puts it: tried first, checked (a NaN
    # or infinite x falls through to the search).
    step = (x - grid[0]) / (grid[1] - grid[0])
    if step < hi + 1.0:
        guess = int(step)
        if grid[guess] <= x and (guess == hi or x < grid[guess + 1]):
            return guess
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if grid[mid] <= x:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True, error_model="numpy")
def table_coordinates(alpha_deg, sigma_deg):
    """Where an attitude reads the table: ``(alpha, sigma, sign)``, sigma in [0, 360).

    Beyond 90 deg the half-turn symmetry of conventions.md: ``(180 - alpha, -sigma)``, with
    ``CL, CY, CM`` changing sign (``sign`` -1).
    """
    if alpha_deg > 90.0:
        return 180.0 - alpha_deg, (-sigma_deg) % 360.0, -1.0
    if 0.0 <= sigma_deg < 360.0:
        return alpha_deg, sigma_deg, 1.0
    return alpha_deg, sigma_deg % 360.0, 1.0


@njit(cache=True, error_model="numpy")
def coefficients(nodes, table, alpha_grid, sigma_grid, alpha_deg, sigma_deg, out, first=0):
    """Bilinear ``CD, CL, CY, CM`` into ``out[first:first + 4]`` (as :class:`CoefficientLookup`)."""
    a, s, sign = table_coordinates(alpha_deg, sigma_deg)
    if s < sigma_grid[0]:
        s += 360.0
    i = interval(alpha_grid, a)
    ta = (a - alpha_grid[i]) / (alpha_grid[i + 1] - alpha_grid[i])
    ta = min(max(ta, 0.0), 1.0)
    j = interval(sigma_grid, s)
    ts = (s - sigma_grid[j]) / (sigma_grid[j + 1] - sigma_grid[j])
    w00 = (1.0 - ta) * (1.0 - ts)
    w01 = (1.0 - ta) * ts
    w10 = ta * (1.0 - ts)
    w11 = ta * ts
    for c in range(4):
        value = w00 * nodes[table, i, j, c] + w01 * nodes[table, i, j + 1, c] + w10 * nodes[table, i + 1, j, c] + w11 * nodes[table, i + 1, j + 1, c]
        out[first + c] = value if c == 0 else sign * value


@njit(cache=True, error_model="numpy")
def aero_loads(ur, vr, wr, rho, nodes, table, alpha_grid, sigma_grid, area, length, out):
    """Eq. 12 and Eq. 13 (``L = N = 0``) in body axes for a velocity relative to the air.

    ``out`` (12,) receives ``X_a, Y_a, Z_a, L_a, M_a, N_a`` [N, N m], ``alpha, sigma``
    [deg] and ``CD, CL, CY, CM``.
    """
    speed = math.sqrt(ur * ur + vr * vr + wr * wr)
    out[3] = 0.0
    if speed < 1e-9:
        for m in range(12):
            out[m] = 0.0
        return
    vc = math.sqrt(vr * vr + wr * wr)
    alpha = math.atan2(vc, ur) / RAD
    sigma = math.atan2(vr, wr) / RAD
    if sigma < 0.0:
        sigma += 360.0
    coefficients(nodes, table, alpha_grid, sigma_grid, alpha, sigma, out, 8)
    qs = 0.5 * rho * speed * speed * area
    inv_speed = 1.0 / speed
    drag, lift, side = out[8] * qs * inv_speed, out[9] * qs, out[10] * qs
    moment = out[11] * qs * length
    out[0] = -drag * ur + lift * vc * inv_speed
    if vc > 1e-12 * speed:
        inv_vc = 1.0 / vc
        lift_t = lift * ur * inv_vc * inv_speed
        side_t = side * inv_vc
        out[1] = -drag * vr - lift_t * vr + side_t * wr
        out[2] = -drag * wr - lift_t * wr - side_t * vr
        out[4] = moment * wr * inv_vc
        out[5] = -moment * vr * inv_vc
    else:  # along the axis: lift, side-force and moment axes are undefined (and nil by symmetry)
        out[1] = -drag * vr
        out[2] = -drag * wr
        out[4] = 0.0
        out[5] = 0.0
    out[6] = alpha
    out[7] = sigma


@njit(cache=True, error_model="numpy")
def rhs(y, out, p, nodes, table, alpha_grid, sigma_grid, area, length, aero):
    """Eqs. 1, 4-9, 12-17 for one ball into ``out`` (13,); ``p`` the (8,) ball and air
    parameters (``MASS ... WZ``), ``aero`` a (12,) scratch array."""
    u, v, w = y[3], y[4], y[5]
    pr, qr, rr = y[6], y[7], y[8]
    c0, c1, c2, c3 = y[9], y[10], y[11], y[12]
    norm2 = c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3
    inv = 1.0 / math.sqrt(norm2)
    a0, a1, a2, a3 = c0 * inv, c1 * inv, c2 * inv, c3 * inv
    m11 = a0 * a0 + a1 * a1 - a2 * a2 - a3 * a3
    m12 = 2 * (a1 * a2 - a0 * a3)
    m13 = 2 * (a1 * a3 + a0 * a2)
    m21 = 2 * (a1 * a2 + a0 * a3)
    m22 = a0 * a0 - a1 * a1 + a2 * a2 - a3 * a3
    m23 = 2 * (a2 * a3 - a0 * a1)
    m31 = 2 * (a3 * a1 - a0 * a2)
    m32 = 2 * (a2 * a3 + a0 * a1)
    m33 = a0 * a0 + a3 * a3 - a1 * a1 - a2 * a2
    wx, wy, wz = p[WX], p[WY], p[WZ]
    # Velocity relative to the air, body axes (the wind is steady, field axes).
    ur = u - (m11 * wx + m21 * wy + m31 * wz)
    vr = v - (m12 * wx + m22 * wy + m32 * wz)
    wr = w - (m13 * wx + m23 * wy + m33 * wz)
    aero_loads(ur, vr, wr, p[RHO], nodes, table, alpha_grid, sigma_grid, area, length, aero)
    xa, ya, za, ma, na = aero[0], aero[1], aero[2], aero[4], aero[5]
    mass, i_l, i_t, g = p[MASS], p[I_L], p[I_T], p[G]
    ratio = i_l / i_t - 1.0
    corr = QUATERNION_NORM_GAIN * (1.0 - norm2)
    out[0] = m11 * u + m12 * v + m13 * w  # Eq. 1
    out[1] = m21 * u + m22 * v + m23 * w
    out[2] = m31 * u + m32 * v + m33 * w
    out[3] = xa / mass + g * m31 - qr * w + rr * v  # Eq. 4
    out[4] = ya / mass + g * m32 - rr * u + pr * w  # Eq. 5
    out[5] = za / mass + g * m33 - pr * v + qr * u  # Eq. 6
    out[6] = 0.0  # Eq. 7 with L_a = 0
    out[7] = ma / i_t - pr * rr * ratio  # Eq. 8
    out[8] = na / i_t + pr * qr * ratio  # Eq. 9
    out[9] = 0.5 * (-pr * c1 - qr * c2 - rr * c3) + corr * c0  # Eqs. 14-17
    out[10] = 0.5 * (pr * c0 - qr * c3 + rr * c2) + corr * c1
    out[11] = 0.5 * (pr * c3 + qr * c0 - rr * c1) + corr * c2
    out[12] = 0.5 * (-pr * c2 + qr * c1 + rr * c0) + corr * c3
