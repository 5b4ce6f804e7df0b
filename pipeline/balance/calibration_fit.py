"""Fitting a balance calibration to the rig's loading schedule, and judging one on it.

The forward model of AIAA R-091, ``r_k = sum_j C1_kj F_j + sum_(i<=j) C2_k,ij F_i F_j``,
is fitted by least squares bridge by bridge, with a math-model selection after NASA Ames'
practice for its balances (Ulbrich and Volden's papers on BALFIT):

1. *Determinable*: a second-order term whose regressor is zero over the fit points (the
   schedule never combines those loads) cannot be fitted, and is dropped; a term that is
   nearly a combination of the others (variance inflation factor above the limit) is
   dropped, the worst first, so nothing is fitted to noise.
2. *Significant*: of what is left, the second-order term with the smallest |t| (its
   coefficient over its standard error) is dropped while that |t| is below the limit, and
   the bridge refitted.

The six linear terms are always kept: without them there is no calibration, and a schedule
that cannot determine one of them is refused. Outliers (an output residual beyond NASA's
default 2.5 micro-V/V) are flagged and reported, never deleted; check loads stay out of
the fit and are judged on the loads the fitted model recovers, by the same inversion the
tables use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import BalanceCalibration, CalibrationFitParameters
from .loads import load_products, loads_from_outputs

LOAD_NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
_I, _J = np.triu_indices(6)
#: The 27 terms of a bridge's forward model: 6 linear, then the 21 products in H order.
TERM_NAMES = LOAD_NAMES + tuple(f"{LOAD_NAMES[i]}*{LOAD_NAMES[j]}" for i, j in zip(_I, _J))


class CalibrationFitError(ValueError):
    """The loading schedule cannot be fitted (the message says why, in one line)."""


def zero_load_points(loads) -> np.ndarray:
    """Points where all six applied loads are zero, (m,) bool."""
    return np.all(np.asarray(loads, dtype=float) == 0.0, axis=1)


def remove_series_zeros(series, loads, outputs) -> np.ndarray:
    """Outputs relative to the mean of their series' zero-load points (the rig re-zeroed).

    Parameters
    ----------
    series : (m,) array_like
        Series label of each point.
    loads : (m, 6) array_like
        Applied loads. [N, N m]
    outputs : (m, 6) array_like
        Recorded mean outputs. [mV/V]

    Returns
    -------
    (m, 6) ndarray [mV/V]

    Raises
    ------
    CalibrationFitError
        A series has no zero-load point.
    """
    series = np.asarray(series)
    outputs = np.asarray(outputs, dtype=float)
    zero = zero_load_points(loads)
    relative = np.empty_like(outputs)
    for name in dict.fromkeys(series.tolist()):
        members = series == name
        zeros = members & zero
        if not zeros.any():
            raise CalibrationFitError(f"series {name} has no zero-load point (all six loads 0), so its outputs have no reference")
        relative[members] = outputs[members] - outputs[zeros].mean(axis=0)
    return relative


def regressors(loads) -> np.ndarray:
    """The 27 regressors ``[F, H(F)]`` of every point, (m, 27)."""
    loads = np.asarray(loads, dtype=float)
    return np.concatenate([loads, load_products(loads)], axis=1)


def _term_scale(capacity) -> np.ndarray:
    capacity = np.asarray(capacity, dtype=float)
    return np.concatenate([capacity, capacity[_I] * capacity[_J]])


def variance_inflation(z) -> np.ndarray:
    """Variance inflation factors of the columns of ``z`` (a model without intercept).

    ``VIF_j = 1 / (1 - R_j^2) = |z_j|^2 / SSR_j``, with ``SSR_j`` the residual of
    regressing column j on the others by least squares (infinite for an exact combination).
    """
    z = np.asarray(z, dtype=float)
    vif = np.empty(z.shape[1])
    for j in range(z.shape[1]):
        others = np.delete(z, j, axis=1)
        total = float(z[:, j] @ z[:, j])
        if others.shape[1] == 0:
            vif[j] = 1.0
            continue
        coef, *_ = np.linalg.lstsq(others, z[:, j], rcond=None)
        residual = z[:, j] - others @ coef
        ssr = float(residual @ residual)
        vif[j] = total / ssr if ssr > 1e-14 * total else np.inf
    return vif


@dataclass(frozen=True)
class BridgeFit:
    """The selected model of one bridge.

    ``kept`` (27,) bool; ``coefficients``, ``standard_errors``, ``t_values`` (27,) (0 or
    NaN where dropped) in mV/V per unit load (product); ``vif`` (27,) of the final model;
    ``dropped`` maps a term index to the reason; ``residual_std_mvv`` the fit's residual
    standard deviation [mV/V]; ``covariance`` (27, 27) of the coefficients (0 where dropped).
    """

    kept: np.ndarray
    coefficients: np.ndarray
    standard_errors: np.ndarray
    t_values: np.ndarray
    vif: np.ndarray
    dropped: dict
    residual_std_mvv: float
    covariance: np.ndarray


def fit_bridge(x, y, capacity, parameters: CalibrationFitParameters) -> BridgeFit:
    """Select and fit one bridge's model; ``x`` (n, 27) regressors, ``y`` (n,) outputs [mV/V]."""
    scale = _term_scale(capacity)
    z = np.asarray(x, dtype=float) / scale  # loads in units of capacity: comparable columns
    n = z.shape[0]
    kept = np.ones(27, dtype=bool)
    dropped: dict[int, str] = {}
    rms = np.sqrt(np.mean(z**2, axis=0))
    for j in range(27):
        if rms[j] < parameters.min_regressor_fraction:
            if j < 6:
                raise CalibrationFitError(f"the schedule never loads {TERM_NAMES[j]}, so its linear terms cannot be determined")
            kept[j] = False
            dropped[j] = "not determinable: the schedule never combines these loads (regressor zero)"
    if n <= int(kept[:6].sum()):
        raise CalibrationFitError(f"{n} fit points cannot determine even the 6 linear terms")
    while True:
        columns = np.flatnonzero(kept)
        vif = variance_inflation(z[:, columns])
        second = columns >= 6
        if not np.any(second) or np.max(vif[second]) <= parameters.vif_limit:
            break
        worst = columns[second][np.argmax(vif[second])]
        kept[worst] = False
        dropped[int(worst)] = f"not determinable: nearly a combination of the other terms (VIF {np.max(vif[second]):.3g} > {parameters.vif_limit:g})"
    while True:
        columns = np.flatnonzero(kept)
        if n <= columns.size:
            # Too few points for this many terms: drop the latest-ordered product term.
            worst = columns[-1]
            if worst < 6:
                raise CalibrationFitError(f"{n} fit points cannot determine even the 6 linear terms")
            kept[worst] = False
            dropped[int(worst)] = "not determinable: fewer points than terms"
            continue
        a = z[:, columns]
        b, *_ = np.linalg.lstsq(a, y, rcond=None)
        residual = y - a @ b
        dof = n - columns.size
        s2 = float(residual @ residual) / dof
        cov = s2 * np.linalg.inv(a.T @ a)
        se = np.sqrt(np.diag(cov))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(se > 0, b / se, np.inf)
        second = columns >= 6
        if not np.any(second):
            break
        k = np.argmin(np.abs(np.where(second, t, np.inf)))
        if abs(t[k]) >= parameters.t_limit:
            break
        kept[columns[k]] = False
        dropped[int(columns[k])] = f"not significant (|t| = {abs(t[k]):.2g} < {parameters.t_limit:g})"
    coefficients = np.zeros(27)
    standard_errors = np.full(27, np.nan)
    t_values = np.full(27, np.nan)
    vif_all = np.full(27, np.nan)
    covariance = np.zeros((27, 27))
    coefficients[columns] = b / scale[columns]
    standard_errors[columns] = se / scale[columns]
    t_values[columns] = t
    vif_all[columns] = variance_inflation(z[:, columns])
    covariance[np.ix_(columns, columns)] = cov / np.outer(scale[columns], scale[columns])
    return BridgeFit(kept, coefficients, standard_errors, t_values, vif_all, dropped, float(np.sqrt(s2)), covariance)


@dataclass(frozen=True)
class CalibrationFit:
    """A fitted forward calibration: ``c1`` (6, 6), ``c2`` (6, 21), and per bridge its
    :class:`BridgeFit`."""

    c1: np.ndarray
    c2: np.ndarray
    bridges: tuple[BridgeFit, ...]


def fit_forward_calibration(loads, outputs, fit_points, capacity, *, parameters: CalibrationFitParameters = CalibrationFitParameters()) -> CalibrationFit:
    """Fit ``r = C1 F + C2 H(F)`` to a schedule, bridge by bridge, with model selection.

    Parameters
    ----------
    loads : (m, 6) array_like
        Applied loads, balance axes. [N, N m]
    outputs : (m, 6) array_like
        Outputs relative to their series' zero (:func:`remove_series_zeros`). [mV/V]
    fit_points : (m,) bool array_like
        Points used in the fit (not check loads).
    capacity : (6,) array_like
        Rated loads, the scale of the regressors. [N, N m]
    parameters : CalibrationFitParameters, keyword-only

    Raises
    ------
    CalibrationFitError
        Too few points, or a linear term the schedule cannot determine.
    """
    fit_points = np.asarray(fit_points, dtype=bool)
    x = regressors(loads)[fit_points]
    y = np.asarray(outputs, dtype=float)[fit_points]
    bridges = tuple(fit_bridge(x, y[:, k], capacity, parameters) for k in range(6))
    coefficients = np.array([b.coefficients for b in bridges])
    return CalibrationFit(c1=coefficients[:, :6], c2=coefficients[:, 6:], bridges=bridges)


@dataclass(frozen=True)
class CalibrationCheck:
    """A calibration judged on a loading schedule.

    ``recovered`` (m, 6) loads the calibration gives for each point's outputs [N, N m];
    ``residual_pct`` (m, 6) recovered minus applied in % of capacity; ``output_residual_mvv``
    (m, 6) outputs minus the forward model at the applied loads (forward form) [mV/V];
    ``outlier`` (m,) bool; ``two_sigma_fit_pct``, ``two_sigma_check_pct`` (6,) twice the
    RMS residual per load component over the fit and the check points (NaN when none).
    """

    recovered: np.ndarray
    residual_pct: np.ndarray
    output_residual_mvv: np.ndarray
    outlier: np.ndarray
    two_sigma_fit_pct: np.ndarray
    two_sigma_check_pct: np.ndarray


def judge_calibration(calibration: BalanceCalibration, loads, outputs, check, *, outlier_mvv=2.5e-3) -> CalibrationCheck:
    """Recover every point's loads with ``calibration`` (as the tables do) and compare."""
    loads = np.asarray(loads, dtype=float)
    outputs = np.asarray(outputs, dtype=float)
    check = np.asarray(check, dtype=bool)
    recovered = loads_from_outputs(outputs, calibration).loads
    residual_pct = 100.0 * (recovered - loads) / calibration.capacity
    if calibration.form == "forward":
        output_residual = outputs - (loads @ np.asarray(calibration.c1).T + load_products(loads) @ np.asarray(calibration.c2).T)
    else:  # an inverse calibration has no forward model: judge it on the loads alone
        output_residual = np.full_like(outputs, np.nan)
    outlier = np.any(np.abs(output_residual) > outlier_mvv, axis=1) if calibration.form == "forward" else np.zeros(len(loads), dtype=bool)

    def two_sigma(mask):
        return 2.0 * np.sqrt(np.mean(residual_pct[mask] ** 2, axis=0)) if mask.any() else np.full(6, np.nan)

    return CalibrationCheck(recovered, residual_pct, output_residual, outlier, two_sigma(~check), two_sigma(check))


def fit_summary(fit: CalibrationFit, judged: CalibrationCheck, parameters: CalibrationFitParameters) -> dict:
    """The ``[fit]`` table of the fitted calibration.toml (plain TOML types)."""
    kept, dropped = [], []
    for k, bridge in enumerate(fit.bridges):
        for j in range(6, 27):
            if bridge.kept[j]:
                kept.append(f"B{k + 1}:{TERM_NAMES[j]}")
            else:
                dropped.append(f"B{k + 1}:{TERM_NAMES[j]}: {bridge.dropped[j]}")
    return {
        "method": "least squares per bridge; second-order terms dropped when not determinable (zero regressor or VIF above the limit) or not significant (|t| below the limit)",
        "parameters": parameters.as_dict(),
        "second_order_terms_kept": kept,
        "second_order_terms_dropped": dropped,
        "residual_std_uv_v": [round(b.residual_std_mvv * 1e3, 4) for b in fit.bridges],
        "two_sigma_fit_pct_capacity": [round(float(v), 4) for v in judged.two_sigma_fit_pct],
        "two_sigma_check_pct_capacity": [round(float(v), 4) if np.isfinite(v) else -1.0 for v in judged.two_sigma_check_pct],
        "outlier_points": int(judged.outlier.sum()),
    }
