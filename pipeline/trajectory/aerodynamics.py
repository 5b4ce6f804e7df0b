"""Aerodynamic loads on the ball in flight from the alpha-sigma table (Eqs. 10-13).

The table is turned once into plain Python lists (:class:`CoefficientLookup`), so the
right-hand side evaluates it with scalar arithmetic and never touches the file or xarray.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

RAD = math.pi / 180.0


@dataclass(frozen=True)
class CoefficientLookup:
    """Bilinear interpolation of ``CD, CL, CY, CM`` over ``(alpha, sigma)``, periodic in sigma.

    Attributes
    ----------
    alpha_deg : tuple of float
        Ascending, from 0 to 90. [deg]
    sigma_deg : tuple of float
        Ascending within [0, 360), with the first value repeated + 360 at the end. [deg]
    nodes : tuple
        ``nodes[i][j] = (CD, CL, CY, CM)`` on that extended grid.
    reference_area_m2, reference_length_m : float
        ``S`` and ``l``. [m^2, m]
    """

    alpha_deg: tuple
    sigma_deg: tuple
    nodes: tuple
    reference_area_m2: float
    reference_length_m: float

    @classmethod
    def from_arrays(cls, alpha_deg, sigma_deg, cd, cl, cy, cm, *, reference_area_m2, reference_length_m, side_force=True):
        """Build from gridded arrays ``(n_alpha, n_sigma)``; ``side_force=False`` zeroes C_Y."""
        alpha = [float(a) for a in alpha_deg]
        sigma = [float(s) for s in sigma_deg]
        stack = np.stack([np.asarray(v, dtype=float) for v in (cd, cl, cy, cm)], axis=-1)
        if not side_force:
            stack[..., 2] = 0.0
        stack = np.concatenate([stack, stack[:, :1]], axis=1)
        nodes = tuple(tuple(tuple(float(c) for c in stack[i, j]) for j in range(stack.shape[1])) for i in range(stack.shape[0]))
        return cls(tuple(alpha), tuple(sigma + [sigma[0] + 360.0]), nodes, float(reference_area_m2), float(reference_length_m))

    @classmethod
    def from_table(cls, table, *, side_force=True):
        """Build from a coefficient table Dataset (``interfaces.md``)."""
        return cls.from_arrays(
            table["alpha"].values,
            table["sigma"].values,
            *(table[name].values for name in ("CD", "CL", "CY", "CM")),
            reference_area_m2=float(table.attrs["reference_area_m2"]),
            reference_length_m=float(table.attrs["reference_length_m"]),
            side_force=side_force,
        )

    def tabulated(self, alpha_deg: float, sigma_deg: float):
        """Coefficients straight from the table, ``alpha`` in [0, 90], ``sigma`` any. [deg]"""
        alpha = self.alpha_deg
        sigma = self.sigma_deg
        i = min(max(bisect_right(alpha, alpha_deg) - 1, 0), len(alpha) - 2)
        ta = (alpha_deg - alpha[i]) / (alpha[i + 1] - alpha[i])
        ta = 0.0 if ta < 0.0 else (1.0 if ta > 1.0 else ta)
        s = sigma_deg % 360.0
        if s < sigma[0]:
            s += 360.0
        j = min(max(bisect_right(sigma, s) - 1, 0), len(sigma) - 2)
        ts = (s - sigma[j]) / (sigma[j + 1] - sigma[j])
        n00, n01 = self.nodes[i][j], self.nodes[i][j + 1]
        n10, n11 = self.nodes[i + 1][j], self.nodes[i + 1][j + 1]
        w00 = (1.0 - ta) * (1.0 - ts)
        w01 = (1.0 - ta) * ts
        w10 = ta * (1.0 - ts)
        w11 = ta * ts
        return (
            w00 * n00[0] + w01 * n01[0] + w10 * n10[0] + w11 * n11[0],
            w00 * n00[1] + w01 * n01[1] + w10 * n10[1] + w11 * n11[1],
            w00 * n00[2] + w01 * n01[2] + w10 * n10[2] + w11 * n11[2],
            w00 * n00[3] + w01 * n01[3] + w10 * n10[3] + w11 * n11[3],
        )

    def __call__(self, alpha_deg: float, sigma_deg: float):
        """Coefficients at any ``alpha`` in [0, 180]: the half-turn symmetry beyond 90.

        conventions.md: for ``alpha > 90`` read ``(180 - alpha, -sigma)`` and reverse the
        signs of C_L, C_Y and C_M.
        """
        if alpha_deg <= 90.0:
            return self.tabulated(alpha_deg, sigma_deg)
        cd, cl, cy, cm = self.tabulated(180.0 - alpha_deg, -sigma_deg)
        return cd, -cl, -cy, -cm


def aerodynamic_loads_body(u, v, w, density_kg_m3, lookup: CoefficientLookup):
    """Aerodynamic force and moment in body axes for a velocity relative to the air.

    Eq. 12 for the force (drag, lift, side force), Eq. 13 with ``L = N = 0`` for the moment.

    Parameters
    ----------
    u, v, w : float
        Body components of the ball's velocity relative to the air. [m/s]
    density_kg_m3 : float
        Air density. [kg/m^3]
    lookup : CoefficientLookup

    Returns
    -------
    tuple
        ``(X_a, Y_a, Z_a, L_a, M_a, N_a, alpha_deg, sigma_deg, CD, CL, CY, CM)``. [N, N m, deg]
    """
    speed = math.sqrt(u * u + v * v + w * w)
    vc = math.sqrt(v * v + w * w)
    if speed < 1e-9:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    alpha = math.atan2(vc, u) / RAD
    sigma = math.atan2(v, w) / RAD % 360.0
    cd, cl, cy, cm = lookup(alpha, sigma)
    qs = 0.5 * density_kg_m3 * speed * speed * lookup.reference_area_m2
    drag, lift, side = cd * qs, cl * qs, cy * qs
    moment = cm * qs * lookup.reference_length_m
    xa = -drag * u / speed + lift * vc / speed
    if vc > 1e-12 * speed:
        ya = -drag * v / speed - lift * u * v / (vc * speed) + side * w / vc
        za = -drag * w / speed - lift * u * w / (vc * speed) - side * v / vc
        ma = moment * w / vc
        na = -moment * v / vc
    else:  # along the axis: lift, side-force and moment axes are undefined (and nil by symmetry)
        ya = -drag * v / speed
        za = -drag * w / speed
        ma = na = 0.0
    return (xa, ya, za, 0.0, ma, na, alpha, sigma, cd, cl, cy, cm)
