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


def product_slope(loads) -> np.ndarray:
    """``dH/dF`` (21, 6) at loads (6,): the derivative of :func:`load_products`."""
    f = np.asarray(loads, dtype=float)
    slope = np.zeros((21, 6))
    rows = np.arange(21)
    slope[rows, _I] += f[_J]
    slope[rows, _J] += f[_I]
    return slope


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

    The standard iteration ``F <- C1^-1 (r - C2 H(F))``, run on every sample at once until
    every component of every sample changes by less than ``tolerance`` (raw-format.md),
    from the record's linearised mean rather than ``F = C1^-1 r`` (one iteration fewer;
    :func:`solve_balance_load_rows` on the transposed samples).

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
    return _on_samples(outputs_mvv, lambda rows: solve_balance_load_rows(rows, c1, c2, max_iterations=max_iterations, tolerance=tolerance))


def _on_samples(outputs_mvv, solve_rows) -> LoadSolution:
    """``solve_rows`` (on (6, n) rows) applied to samples (..., 6), its solution laid out
    like them."""
    r = np.asarray(outputs_mvv, dtype=float)
    solution = solve_rows(np.ascontiguousarray(r.reshape(-1, 6).T))
    return LoadSolution(
        loads=np.ascontiguousarray(solution.loads.T).reshape(r.shape),
        iterations=solution.iterations,
        converged=solution.converged.reshape(r.shape[:-1]),
        last_change=solution.last_change,
    )


def solve_balance_load_rows(output_rows, c1, c2, *, max_iterations=50, tolerance=1e-9) -> LoadSolution:
    """:func:`solve_balance_loads` on samples laid out one bridge a row.

    With ``C1^-1`` applied once the iteration is ``F <- b - A H(F)``, ``b = C1^-1 r``,
    ``A = C1^-1 C2``: per iteration 21 row products and one (6, 21) x (21, n) product.

    Parameters
    ----------
    output_rows : (6, n) ndarray
        Bridge outputs, zero removed, one bridge a row. [mV/V]
    c1, c2, max_iterations, tolerance
        As :func:`solve_balance_loads`.

    Returns
    -------
    LoadSolution
        ``loads`` (6, n), one component a row; ``converged`` (n,).
    """
    c1_inv = np.linalg.inv(np.asarray(c1, dtype=float))
    b_t = c1_inv @ np.asarray(output_rows, dtype=float)
    a = c1_inv @ np.asarray(c2, dtype=float)
    loads = _linearised_start(b_t, a, max_iterations=max_iterations)
    if loads is b_t:
        loads = b_t.copy()
    # Every buffer is made once: a fresh (6, n) array per operation costs more in page
    # faults than the arithmetic (benchmarks/).
    products = np.empty((21, b_t.shape[1]))
    updated = np.empty_like(b_t)
    difference = np.zeros_like(b_t)
    change = np.inf
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 - the count is reported after the loop
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported, not warned
            product_rows(loads, out=products)
            np.matmul(a, products, out=updated)
            np.subtract(b_t, updated, out=updated)
            np.subtract(updated, loads, out=difference)
            np.abs(difference, out=difference)
        change = float(difference.max()) if difference.size else 0.0
        loads, updated = updated, loads
        if not np.isfinite(change):
            break
        if change < tolerance:
            break
    step = difference.max(axis=0) if difference.size else np.zeros(b_t.shape[1])
    converged = step < tolerance if np.isfinite(change) else np.zeros(b_t.shape[1], dtype=bool)
    return LoadSolution(loads=loads, iterations=iterations, converged=converged, last_change=change)


def _linearised_start(b_t, a, *, max_iterations):
    """A first guess for ``F = b - A H(F)``: the fixed point at the record's mean ``b``,
    plus the linearised response to each sample's departure from it.

    ``F0 = Fm + (I + A dH/dF(Fm))^-1 (b - mean b)``: wrong only by terms of second order in
    a sample's departure from the mean, so the iteration from it needs about one step
    fewer than from ``b`` (a record's samples scatter little about their mean). ``b``
    itself when the mean does not converge or the record is empty.
    """
    if b_t.shape[1] == 0:
        return b_t
    mean_b = b_t.mean(axis=1)
    mean_f = mean_b.copy()
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(max_iterations):
            updated = mean_b - a @ product_rows(mean_f[:, None])[:, 0]
            if not np.all(np.isfinite(updated)):
                return b_t
            converged = np.max(np.abs(updated - mean_f)) <= 1e-15 * max(1.0, np.max(np.abs(updated)))
            mean_f = updated
            if converged:
                break
        try:
            response = np.linalg.inv(np.eye(6) + a @ product_slope(mean_f))
        except np.linalg.LinAlgError:
            return b_t
        start = response @ (b_t - mean_b[:, None])
        start += mean_f[:, None]
    return start if np.all(np.isfinite(start)) else b_t


_ROW_STARTS = [(i, sum(6 - m for m in range(i))) for i in range(6)]  # row i's first product


def product_rows(rows, *, out=None):
    """:func:`load_products` of values laid out one component a row: (6, n) -> (21, n)."""
    products = np.empty((21, rows.shape[1])) if out is None else out
    for i, first in _ROW_STARTS:
        np.multiply(rows[i], rows[i:], out=products[first : first + 6 - i])
    return products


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


def loads_from_output_rows(output_rows, calibration) -> LoadSolution:
    """Loads in balance axes (6, n) from outputs one bridge a row (6, n), by the
    calibration's own form.

    Forward: the AIAA iteration (:func:`solve_balance_load_rows`); inverse: one evaluation
    of ``F = K1 r + K2 H(r)``, reported as converged after 1 iteration.
    """
    if calibration.form == "inverse":
        r = np.asarray(output_rows, dtype=float)
        loads = np.asarray(calibration.k1, dtype=float) @ r + np.asarray(calibration.k2, dtype=float) @ product_rows(r)
        return LoadSolution(loads=loads, iterations=1, converged=np.isfinite(loads).all(axis=0), last_change=0.0)
    if calibration.form != "forward":
        raise ValueError(f"a {calibration.form!r} calibration must be fitted before it gives loads")
    return solve_balance_load_rows(output_rows, calibration.c1, calibration.c2, max_iterations=calibration.max_iterations, tolerance=calibration.tolerance)


def loads_from_outputs(outputs_mvv, calibration) -> LoadSolution:
    """Loads (..., 6) in balance axes from outputs (..., 6), by the calibration's own form
    (:func:`loads_from_output_rows` on the transposed samples)."""
    return _on_samples(outputs_mvv, lambda rows: loads_from_output_rows(rows, calibration))
