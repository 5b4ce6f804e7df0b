"""The AIAA R-091 balance calibration: forward model and its iterative inversion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_I, _J = np.triu_indices(6)


def load_products(loads):
    """The 21 second-order terms ``H(F) = F_i F_j`` for i <= j.

    Order ``(0,0) (0,1) ... (0,5) (1,1) (1,2) ... (5,5)`` (raw-format.md).

    Parameters
    ----------
    loads : (..., 6) array_like
        Loads in balance axes. [N, N m]

    Returns
    -------
    (..., 21) ndarray [N^2, N^2 m, N^2 m^2]
    """
    f = np.asarray(loads, dtype=float)
    return f[..., _I] * f[..., _J]


def calibration_outputs(loads, c1, c2):
    """Forward model ``r = C1 F + C2 H(F)``: bridge outputs [mV/V] of loads [N, N m]."""
    f = np.asarray(loads, dtype=float)
    return f @ np.asarray(c1).T + load_products(f) @ np.asarray(c2).T


@dataclass(frozen=True)
class LoadSolution:
    """Result of :func:`solve_balance_loads`.

    Attributes
    ----------
    loads : (..., 6) ndarray
        Loads in balance axes, order Fx Fy Fz Mx My Mz. [N, N m]
    iterations : int
        Iterations performed (the slowest sample's).
    converged : (...) ndarray of bool
        Whether each sample met the tolerance.
    last_change : float
        Largest change of any load component in the last iteration. [N, N m]
    """

    loads: np.ndarray
    iterations: int
    converged: np.ndarray
    last_change: float


def solve_balance_loads(outputs_mvv, c1, c2, *, max_iterations=50, tolerance=1e-9):
    """Invert the AIAA R-091 forward model ``r = C1 F + C2 H(F)``.

    The standard iteration ``F <- C1^-1 (r - C2 H(F))`` from ``F = C1^-1 r``, run on every
    sample at once until every component of every sample changes by less than
    ``tolerance``.

    Parameters
    ----------
    outputs_mvv : (..., 6) array_like
        Bridge outputs, electrical zero removed. [mV/V]
    c1 : (6, 6) array_like
        Linear sensitivities. [mV/V per N or N m]
    c2 : (6, 21) array_like
        Second-order sensitivities. [mV/V per product of loads]
    max_iterations : int
        Iterations allowed.
    tolerance : float
        Convergence limit on the change of every load component. [N, N m]

    Returns
    -------
    LoadSolution
    """
    r = np.asarray(outputs_mvv, dtype=float)
    shape = r.shape
    c1_inv = np.linalg.inv(np.asarray(c1, dtype=float))
    # On a (6, n) layout with C1^-1 applied once: F <- b - A H(F), b = C1^-1 r, A = C1^-1 C2.
    # Each iteration is 21 row products and one (6, 21) x (21, n) product.
    b_t = c1_inv @ r.reshape(-1, 6).T
    a = c1_inv @ np.asarray(c2, dtype=float)
    loads = b_t
    products = np.empty((21, b_t.shape[1]))
    step = np.zeros(b_t.shape[1])
    change = np.inf
    iterations = 0
    rows = [(i, sum(6 - m for m in range(i))) for i in range(6)]  # row i's first product
    for iterations in range(1, max_iterations + 1):  # noqa: B007 - the count is reported after the loop
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported, not warned
            for i, first in rows:
                np.multiply(loads[i], loads[i:], out=products[first : first + 6 - i])
            updated = b_t - a @ products
            step = np.abs(updated - loads).max(axis=0)
        loads = updated
        change = float(step.max()) if step.size else 0.0
        if not np.isfinite(change):
            break
        if change < tolerance:
            break
    converged = step < tolerance if np.isfinite(change) else np.zeros(b_t.shape[1], dtype=bool)
    loads = np.ascontiguousarray(loads.T).reshape(shape)
    converged = converged.reshape(shape[:-1])
    return LoadSolution(loads=loads, iterations=iterations, converged=converged, last_change=change)


def inverse_loads(outputs_mvv, k1, k2) -> np.ndarray:
    """An inverse calibration evaluated: ``F = K1 r + K2 H(r)`` (no iteration).

    Parameters
    ----------
    outputs_mvv : (..., 6) array_like
        Bridge outputs, zero removed. [mV/V]
    k1 : (6, 6) array_like
        Loads per output. [N or N m per mV/V]
    k2 : (6, 21) array_like
        Loads per product of outputs (all zero for a linear sheet).

    Returns
    -------
    (..., 6) ndarray [N, N m]
    """
    r = np.asarray(outputs_mvv, dtype=float)
    return r @ np.asarray(k1, dtype=float).T + load_products(r) @ np.asarray(k2, dtype=float).T


def loads_from_outputs(outputs_mvv, calibration) -> LoadSolution:
    """Loads in balance axes from outputs, by the calibration's own form.

    Forward: the AIAA iteration (:func:`solve_balance_loads`); inverse: one evaluation
    (:func:`inverse_loads`, reported as converged after 1 iteration).
    """
    if calibration.form == "inverse":
        loads = inverse_loads(outputs_mvv, calibration.k1, calibration.k2)
        return LoadSolution(loads=loads, iterations=1, converged=np.isfinite(loads).all(axis=-1), last_change=0.0)
    if calibration.form != "forward":
        raise ValueError(f"a {calibration.form!r} calibration must be fitted before it gives loads")
    return solve_balance_loads(outputs_mvv, calibration.c1, calibration.c2, max_iterations=calibration.max_iterations, tolerance=calibration.tolerance)
