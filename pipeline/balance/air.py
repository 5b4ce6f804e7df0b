"""Free-stream air properties."""

from __future__ import annotations

import numpy as np

from ..config import R_DRY_AIR_J_KG_K, SUTHERLAND_MU0_PA_S, SUTHERLAND_S_K, SUTHERLAND_T0_K


def air_density(p_pa, t_k):
    """Dry-air density ``rho = p / (R T)`` [kg/m^3] from pressure [Pa] and temperature [K]."""
    return np.asarray(p_pa, dtype=float) / (R_DRY_AIR_J_KG_K * np.asarray(t_k, dtype=float))


def sutherland_viscosity(t_k):
    """Dynamic viscosity of air by Sutherland's law [Pa s] at temperature [K]."""
    t = np.asarray(t_k, dtype=float)
    return SUTHERLAND_MU0_PA_S * (t / SUTHERLAND_T0_K) ** 1.5 * (SUTHERLAND_T0_K + SUTHERLAND_S_K) / (t + SUTHERLAND_S_K)


def reynolds_number(q_pa, p_pa, t_k, length_m):
    """Reynolds number ``rho V d / mu`` with ``V = sqrt(2 q / rho)``.

    Parameters
    ----------
    q_pa : float or array_like
        Dynamic pressure. [Pa]
    p_pa, t_k : float or array_like
        Static (barometric) pressure [Pa] and air temperature [K].
    length_m : float
        Reference length, the ball's diameter. [m]
    """
    rho = air_density(p_pa, t_k)
    speed = np.sqrt(2.0 * np.asarray(q_pa, dtype=float) / rho)
    return rho * speed * length_m / sutherland_viscosity(t_k)
