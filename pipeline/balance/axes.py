"""Balance axes -> tunnel axes -> ball centre -> drag, lift, side force, pitching moment.

Sign conventions: ``conventions.md``. In the tunnel ``D = F_x,t``, ``L = -F_z,t``,
``Y = -F_y,t``, ``M = -M_y,t`` with loads on the ball and moments about its centre.
"""

from __future__ import annotations

import numpy as np


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def misalignment_rotation(roll_rad, pitch_rad, yaw_rad):
    """``R = Rz(yaw) Ry(pitch) Rx(roll)``, carrying balance-axis vectors into tunnel axes."""
    return _rz(yaw_rad) @ _ry(pitch_rad) @ _rx(roll_rad)


def balance_to_tunnel(loads_balance, rotation):
    """Rotate six-component loads ``(Fx, Fy, Fz, Mx, My, Mz)`` from balance to tunnel axes.

    Parameters
    ----------
    loads_balance : (..., 6) array_like
        Forces [N] and moments [N m] in balance axes, moments about the balance moment centre.
    rotation : (3, 3) array_like
        Balance-to-tunnel rotation (:func:`misalignment_rotation`).

    Returns
    -------
    (..., 6) ndarray
        The same loads in tunnel axes. [N, N m]
    """
    f = np.asarray(loads_balance, dtype=float)
    rt = np.asarray(rotation, dtype=float).T
    return np.concatenate([f[..., :3] @ rt, f[..., 3:] @ rt], axis=-1)


def moments_to_ball_centre(loads_tunnel, model_centre_m):
    """Transfer moments from the balance moment centre to the ball's centre.

    ``M_ball = M_bmc - c x F`` with ``c`` the vector from the balance moment centre to the
    ball's centre (raw-format.md).

    Parameters
    ----------
    loads_tunnel : (..., 6) array_like
        Loads in tunnel axes about the balance moment centre. [N, N m]
    model_centre_m : (3,) array_like
        Balance moment centre -> ball centre, tunnel axes. [m]

    Returns
    -------
    (..., 6) ndarray
        Loads about the ball's centre. [N, N m]
    """
    f = np.asarray(loads_tunnel, dtype=float)
    c = np.broadcast_to(np.asarray(model_centre_m, dtype=float), f[..., :3].shape)
    moments = f[..., 3:] - np.cross(c, f[..., :3])
    return np.concatenate([f[..., :3], moments], axis=-1)


def balance_to_ball_centre_matrix(rotation, model_centre_m):
    """The linear map of :func:`balance_to_tunnel` then :func:`moments_to_ball_centre`.

    Parameters
    ----------
    rotation : (3, 3) array_like
        Balance-to-tunnel rotation (:func:`misalignment_rotation`).
    model_centre_m : (3,) array_like
        Balance moment centre -> ball centre, tunnel axes. [m]

    Returns
    -------
    (6, 6) ndarray
        ``T`` with ``tunnel = T @ balance`` for loads one component a row (or
        ``balance @ T.T`` for one sample a row). [1, m]
    """
    return moments_to_ball_centre(balance_to_tunnel(np.eye(6), rotation), model_centre_m).T


#: Signs and columns taking tunnel-axis loads (Fx, Fy, Fz, Mx, My, Mz) to (D, L, Y, M).
_WIND_COLUMNS = np.array([0, 2, 1, 4])
_WIND_SIGNS = np.array([1.0, -1.0, -1.0, -1.0])


def tunnel_to_wind_loads(loads_tunnel):
    """Drag, lift, side force and pitching moment from tunnel-axis loads about the ball centre.

    Parameters
    ----------
    loads_tunnel : (..., 6) array_like
        ``(Fx, Fy, Fz, Mx, My, Mz)`` in tunnel axes about the ball's centre. [N, N m]

    Returns
    -------
    (..., 4) ndarray
        ``(D, L, Y, M)``. [N, N, N, N m]
    """
    f = np.asarray(loads_tunnel, dtype=float)
    return f[..., _WIND_COLUMNS] * _WIND_SIGNS
