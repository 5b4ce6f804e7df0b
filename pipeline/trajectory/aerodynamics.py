"""Aerodynamic loads on the ball in flight from the alpha-sigma table (Eqs. 10-13).

The table is turned once into arrays (:class:`CoefficientLookup`) that the compiled
functions of :mod:`pipeline.trajectory.kernel` read; the right-hand side never touches the
file or xarray.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernel import RAD, aero_loads, coefficients

__all__ = ["RAD", "CoefficientLookup", "aerodynamic_loads_body"]


@dataclass(frozen=True, eq=False)
class CoefficientLookup:
    """Bilinear interpolation of ``CD, CL, CY, CM`` over ``(alpha, sigma)``, periodic in sigma.

    One table, or several on one grid (the dispersion's perturbed tables; a batch kick
    names its table).

    Attributes
    ----------
    alpha_deg : (n_alpha,) ndarray
        Ascending, from 0 to 90. [deg]
    sigma_deg : (n_sigma + 1,) ndarray
        Ascending within [0, 360), with the first value repeated + 360 at the end. [deg]
    nodes : (n_tables, n_alpha, n_sigma + 1, 4) ndarray
        ``CD, CL, CY, CM`` on that extended grid, one block per table.
    reference_area_m2, reference_length_m : float
        ``S`` and ``l``. [m^2, m]
    """

    alpha_deg: np.ndarray
    sigma_deg: np.ndarray
    nodes: np.ndarray
    reference_area_m2: float
    reference_length_m: float

    @classmethod
    def from_stack(cls, alpha_deg, sigma_deg, coefficients, *, reference_area_m2, reference_length_m, side_force=True):
        """Tables from gridded coefficients.

        Parameters
        ----------
        alpha_deg : (n_alpha,) array_like
        sigma_deg : (n_sigma,) array_like
        coefficients : (..., n_alpha, n_sigma, 4) array_like
            ``CD, CL, CY, CM``; leading dimensions (if any) are flattened into tables.
        side_force : bool, keyword-only
            False sets C_Y to zero.
        """
        sigma = np.asarray(sigma_deg, dtype=float)
        stack = np.array(coefficients, dtype=float, copy=True)
        stack = stack.reshape((-1,) + stack.shape[-3:])
        if not side_force:
            stack[..., 2] = 0.0
        stack = np.concatenate([stack, stack[:, :, :1]], axis=2)
        return cls(
            np.ascontiguousarray(alpha_deg, dtype=float),
            np.append(sigma, sigma[0] + 360.0),
            np.ascontiguousarray(stack),
            float(reference_area_m2),
            float(reference_length_m),
        )

    @classmethod
    def from_arrays(cls, alpha_deg, sigma_deg, cd, cl, cy, cm, *, reference_area_m2, reference_length_m, side_force=True):
        """One table from gridded arrays ``(n_alpha, n_sigma)``; ``side_force=False`` zeroes C_Y."""
        stack = np.stack([np.asarray(v, dtype=float) for v in (cd, cl, cy, cm)], axis=-1)
        return cls.from_stack(alpha_deg, sigma_deg, stack, reference_area_m2=reference_area_m2, reference_length_m=reference_length_m, side_force=side_force)

    @classmethod
    def from_table(cls, table, *, side_force=True):
        """One table from a coefficient table Dataset (``interfaces.md``)."""
        return cls.from_arrays(
            table["alpha"].values,
            table["sigma"].values,
            *(table[name].values for name in ("CD", "CL", "CY", "CM")),
            reference_area_m2=float(table.attrs["reference_area_m2"]),
            reference_length_m=float(table.attrs["reference_length_m"]),
            side_force=side_force,
        )

    @property
    def n_tables(self) -> int:
        return self.nodes.shape[0]

    def subset(self, tables) -> CoefficientLookup:
        """The tables of the given indices (for a block of kicks)."""
        return CoefficientLookup(self.alpha_deg, self.sigma_deg, np.ascontiguousarray(self.nodes[tables]), self.reference_area_m2, self.reference_length_m)

    def with_and_without_side_force(self) -> CoefficientLookup:
        """Two tables: the first of these as it is (index 0) and with C_Y set to zero (1)."""
        no_side_force = self.nodes[:1].copy()
        no_side_force[..., 2] = 0.0
        return CoefficientLookup(
            self.alpha_deg, self.sigma_deg, np.concatenate([self.nodes[:1], no_side_force]), self.reference_area_m2, self.reference_length_m
        )

    def __call__(self, alpha_deg: float, sigma_deg: float, table: int = 0):
        """Coefficients ``(CD, CL, CY, CM)`` at any ``alpha`` in [0, 180], any ``sigma``. [deg]

        conventions.md: for ``alpha > 90`` read ``(180 - alpha, -sigma)`` and reverse the
        signs of C_L, C_Y and C_M.
        """
        out = np.empty(4)
        coefficients(self.nodes, int(table), self.alpha_deg, self.sigma_deg, float(alpha_deg), float(sigma_deg), out)
        return tuple(float(c) for c in out)


def aerodynamic_loads_body(u, v, w, density_kg_m3, lookup: CoefficientLookup):
    """Aerodynamic force and moment in body axes for a velocity relative to the air.

    Eq. 12 for the force (drag, lift, side force), Eq. 13 with ``L = N = 0`` for the moment
    (:func:`pipeline.trajectory.kernel.aero_loads`, the right-hand side's own).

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
    out = np.empty(12)
    aero_loads(
        float(u),
        float(v),
        float(w),
        float(density_kg_m3),
        lookup.nodes,
        0,
        lookup.alpha_deg,
        lookup.sigma_deg,
        lookup.reference_area_m2,
        lookup.reference_length_m,
        out,
    )
    return tuple(float(c) for c in out)
