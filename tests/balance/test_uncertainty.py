"""The fitted calibration's common error: its linearisation against re-reducing the
campaign with a perturbed calibration, and the pieces against finite differences."""

from __future__ import annotations

import re
import shutil

import numpy as np
import xarray as xr

from pipeline.balance.campaign import resolve_calibration
from pipeline.balance.loads import load_products, solve_balance_loads
from pipeline.balance.uncertainty import N_TERMS, load_sensitivity, mean_regressors, parameter_modes
from pipeline.cli import main
from pipeline.io import read_calibration


def test_load_sensitivity_is_the_derivative_of_the_inversion():
    # d(mean F)/d(theta) against central differences of the AIAA inversion itself.
    rng = np.random.default_rng(12)
    c1 = np.eye(6) * 0.03 + rng.normal(0, 1e-3, (6, 6))
    c2 = rng.normal(0, 2e-6, (6, 21))
    loads = np.array([20.0, -5.0, 40.0, 0.5, -1.0, 0.3])
    r = loads @ c1.T + load_products(loads) @ c2.T
    analytic = load_sensitivity(mean_regressors(loads[None]), c1, c2)
    for bridge, term in ((0, 0), (2, 3), (4, 6 + 5), (5, 6 + 20)):
        h = 1e-7 if term < 6 else 1e-9
        moved = []
        for sign in (1, -1):
            d1, d2 = c1.copy(), c2.copy()
            (d1 if term < 6 else d2)[bridge, term if term < 6 else term - 6] += sign * h
            moved.append(solve_balance_loads(r[None], d1, d2, tolerance=1e-13).loads[0])
        numeric = (moved[0] - moved[1]) / (2 * h)
        np.testing.assert_allclose(analytic[:, bridge * N_TERMS + term], numeric, rtol=1e-5, atol=1e-6 * np.abs(numeric).max())


def test_parameter_modes_rebuild_each_bridge_covariance():
    rng = np.random.default_rng(3)
    covs = []
    for _ in range(6):
        a = rng.normal(size=(27, 20))
        cov = a @ a.T
        cov[25:, :] = cov[:, 25:] = 0.0  # two dropped terms
        covs.append(cov)
    modes = parameter_modes(covs)
    full = modes @ modes.T
    for k, cov in enumerate(covs):
        block = full[k * 27 : (k + 1) * 27, k * 27 : (k + 1) * 27]
        np.testing.assert_allclose(block, cov, atol=1e-9 * np.abs(cov).max())
    assert np.allclose(full[:27, 27:], 0.0)


def test_table_modes_predict_a_re_reduction_with_a_perturbed_calibration(small_campaign, tmp_path):
    # Move the fitted calibration by three standard deviations along its most influential
    # mode, write it as a campaign's forward calibration, reduce again: the table moves by
    # three times that mode's column of calibration_modes (the linearisation is exact to
    # second order in a change this small).
    fit_out = tmp_path / "fit"
    assert main(["tables", "--raw", str(small_campaign), "--out", str(fit_out), "--no-plots"]) == 0
    assert main(["calibrate", "--raw", str(small_campaign), "--out", str(fit_out), "--no-plots"]) == 0
    table = xr.open_dataset(fit_out / "tables" / "coefficients.nc")
    modes = table["calibration_modes"].values  # (alpha, sigma, 4, m)
    m = int(np.argmax(np.nansum(modes**2, axis=(0, 1, 2))))
    resolved = resolve_calibration(small_campaign, read_calibration(small_campaign))
    shift = 3.0 * parameter_modes([b.covariance for b in resolved.fit.bridges])[:, m].reshape(6, N_TERMS)
    c1 = resolved.fit.c1 + shift[:, :6]
    c2 = resolved.fit.c2 + shift[:, 6:]
    raw = tmp_path / "raw"
    shutil.copytree(small_campaign, raw)
    text = (fit_out / "calibration" / "calibration.toml").read_text()
    text = re.sub(r"^C1 = .*$", "C1 = " + repr(c1.tolist()), text, flags=re.M)
    text = re.sub(r"^C2 = .*$", "C2 = " + repr(c2.tolist()), text, flags=re.M)
    (raw / "balance" / "calibration.toml").write_text(text.split("\n[fit]")[0] + "\n")
    moved_out = tmp_path / "moved"
    assert main(["tables", "--raw", str(raw), "--out", str(moved_out), "--no-plots"]) == 0
    moved = xr.open_dataset(moved_out / "tables" / "coefficients.nc")
    for c, name in enumerate(("CD", "CL", "CY", "CM")):
        actual = moved[name].values - table[name].values
        predicted = 3.0 * modes[..., c, m]
        scale = np.abs(predicted).max()
        assert scale > 0
        np.testing.assert_allclose(actual, predicted, atol=0.02 * scale + 1e-9, err_msg=name)
