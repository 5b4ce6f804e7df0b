"""The fitted calibration's uncertainty carried to the coefficients: an error common to
the whole table.

A fitted forward calibration ``r = C1 F + C2 H(F)`` has, per bridge ``k``, 27 coefficients
``theta_k`` (row ``k`` of ``[C1 | C2]``) with the fit's covariance; the bridges are fitted
independently, so the 162 parameters have a block-diagonal covariance. Every run is
reduced with the same calibration, so an error in it moves every table point together:
it is a common (systematic) error, unlike a run's random error.

It is carried linearly. Differentiating the forward model at a record's mean loads gives
the change of the mean loads for a change of the calibration,

    dF = -J^-1 E dtheta,   J = C1 + C2 dH/dF (at the mean loads),
    E[k, 27k:27k+27] = [mean F, mean H(F)]  (the record's regressors, averaged),

and the coefficients are linear in the wind-on minus wind-off mean loads (axes, moment
transfer, ``1 / (q S [l])``). A run's coefficient sensitivity is therefore a (4, 162)
matrix; a table point's is the same weighted mean as its coefficients'. With
``Sigma_theta = L L^T`` (per-bridge eigen-decomposition), the table's common error is
``S w`` with ``S = G L`` its modes and ``w ~ N(0, I)``: what the dispersion draws.
"""

from __future__ import annotations

import numpy as np

from .axes import balance_to_ball_centre_matrix, misalignment_rotation, tunnel_to_wind_loads
from .loads import product_slope

N_TERMS = 27  # per bridge: 6 linear, 21 second-order
N_PARAMETERS = 6 * N_TERMS
_I, _J = np.triu_indices(6)


def mean_regressors(balance_loads: np.ndarray) -> np.ndarray:
    """A record's averaged regressors ``[mean F, mean H(F)]`` (27,) from loads (n, 6)."""
    f = np.asarray(balance_loads, dtype=float)
    second = (f.T @ f) / f.shape[0]
    return np.concatenate([f.mean(axis=0), second[_I, _J]])


def load_sensitivity(regressors: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """``d(mean F) / d theta`` (6, 162), balance axes, at a record's averaged regressors."""
    jacobian = np.asarray(c1, dtype=float) + np.asarray(c2, dtype=float) @ product_slope(regressors[:6])  # at the mean loads
    e = np.zeros((6, N_PARAMETERS))
    for k in range(6):
        e[k, k * N_TERMS : (k + 1) * N_TERMS] = regressors
    return -np.linalg.solve(jacobian, e)


def coefficient_map(calibration, *, q_pa: float, reference_area_m2: float, reference_length_m: float) -> np.ndarray:
    """The linear map from balance-axis aerodynamic loads to ``CD CL CY CM`` (4, 6)."""
    rotation = misalignment_rotation(*np.radians(calibration.misalignment_deg))
    tunnel = balance_to_ball_centre_matrix(rotation, calibration.model_centre_m).T  # row i: image of e_i
    reference = reference_area_m2 * np.array([1, 1, 1, reference_length_m, reference_length_m, reference_length_m])
    return (tunnel_to_wind_loads(tunnel / reference) / q_pa).T


def run_sensitivity(on_regressors, off_regressors, calibration, *, q_pa, reference_area_m2, reference_length_m) -> np.ndarray:
    """A wind-on run's ``d(CD, CL, CY, CM) / d theta`` (4, 162): wind-on minus wind-off."""
    c1, c2 = calibration.c1, calibration.c2
    d_loads = load_sensitivity(on_regressors, c1, c2) - load_sensitivity(off_regressors, c1, c2)
    return coefficient_map(calibration, q_pa=q_pa, reference_area_m2=reference_area_m2, reference_length_m=reference_length_m) @ d_loads


def parameter_modes(bridge_covariances) -> np.ndarray:
    """``L`` (162, m) with ``L L^T`` the block-diagonal covariance of the 162 parameters.

    Each bridge's (27, 27) covariance is decomposed into its eigenvectors scaled by the
    square roots of the positive eigenvalues (dropped terms have zero variance and give no
    mode).
    """
    columns = []
    for k, cov in enumerate(bridge_covariances):
        cov = np.asarray(cov, dtype=float)
        values, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
        keep = values > values.max() * 1e-12 if values.max() > 0 else np.zeros_like(values, dtype=bool)
        block = np.zeros((N_PARAMETERS, int(keep.sum())))
        block[k * N_TERMS : (k + 1) * N_TERMS] = vectors[:, keep] * np.sqrt(values[keep])
        columns.append(block)
    return np.concatenate(columns, axis=1)
