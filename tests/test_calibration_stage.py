"""The calibrate stage and the three calibration forms end to end (issue 9).

Truth: the virtual balance's forward calibration, kept beside the campaign in
``virtual_tunnel_truth/balance_calibration.toml`` (the pipeline never reads it).
"""

from __future__ import annotations

import shutil
import tomllib

import numpy as np
import pytest
import xarray as xr

from pipeline.balance.loads import calibration_outputs, load_products
from pipeline.cli import main
from pipeline.config import calibration_document, calibration_from_mapping
from pipeline.io.raw_writers import write_toml

pytestmark = pytest.mark.slow
COEFFICIENTS = ("CD", "CL", "CY", "CM")


def _truth(raw):
    path = raw / "virtual_tunnel_truth" / "balance_calibration.toml"
    return calibration_from_mapping(tomllib.loads(path.read_text()), path)


@pytest.fixture(scope="module")
def calibrated(small_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("calibrated")
    assert main(["calibrate", "--raw", str(small_campaign), "--out", str(out)]) == 0
    assert main(["tables", "--raw", str(small_campaign), "--out", str(out), "--no-plots"]) == 0
    return out


def _tables_with(calibration, small_campaign, tmp_path, name):
    raw = tmp_path / name
    shutil.copytree(small_campaign, raw)
    (raw / "balance" / "loadings.csv").unlink()
    write_toml(raw / "balance" / "calibration.toml", calibration_document(calibration), inline=("misalignment_deg",))
    out = tmp_path / f"{name}_out"
    assert main(["tables", "--raw", str(raw), "--out", str(out), "--no-plots"]) == 0
    return xr.open_dataset(out / "tables" / "coefficients.nc").load()


def test_fit_recovers_check_loads_and_reports_the_uncombined_pair(calibrated):
    ds = xr.open_dataset(calibrated / "calibration" / "calibration_fit.nc")
    # Done-when of issue 9: check loads within 0.1 % of capacity (2 sigma) per component.
    assert np.all(ds["two_sigma_check"].values < 0.1), ds["two_sigma_check"].values
    assert np.all(ds["two_sigma_fit"].values < 0.1)
    assert int(ds["check"].sum()) >= 15 and int(ds["outlier"].sum()) == 0
    j = list(ds["term_name"].values).index("Fx*Mz")
    assert not ds["term_kept"].values[:, j].any()
    assert all("never combines" in reason for reason in ds["drop_reason"].values[:, j])
    fitted = tomllib.loads((calibrated / "calibration" / "calibration.toml").read_text())
    assert fitted["form"] == "forward"
    assert sum("Fx*Mz: not determinable" in line for line in fitted["fit"]["second_order_terms_dropped"]) == 6
    assert len(fitted["fit"]["two_sigma_check_pct_capacity"]) == 6


def test_fitted_c1_is_close_to_the_truth(calibrated, small_campaign):
    fitted = calibration_from_mapping(tomllib.loads((calibrated / "calibration" / "calibration.toml").read_text()), "fitted")
    truth = _truth(small_campaign)
    # 200 points at 0.4 micro-V/V of noise on a 1.5 mV/V full scale: C1 to a few 1e-4.
    assert np.abs(fitted.c1 - truth.c1).max() / np.abs(truth.c1).max() < 1e-3


def test_tables_from_the_fit_agree_with_the_true_calibration(calibrated, small_campaign, tmp_path):
    fit_table = xr.open_dataset(calibrated / "tables" / "coefficients.nc").load()
    true_table = _tables_with(_truth(small_campaign), small_campaign, tmp_path, "true")
    for name in COEFFICIENTS:
        difference = np.abs(fit_table[name].values - true_table[name].values)
        # Same logs, so the difference is the calibration's error alone: within the
        # standard errors of the tables (done-when of issue 9).
        assert np.all(difference < true_table[f"{name}_std_error"].values), name


def test_an_inverse_calibration_gives_the_forward_tables(calibrated, small_campaign, tmp_path):
    # Fit K1, K2 to the true forward model over the campaign's load range (weight and
    # aerodynamic loads stay within 40 % of capacity), as a lab's inverse sheet would be.
    truth = _truth(small_campaign)
    rng = np.random.default_rng(20261215)
    loads = rng.uniform(-0.4, 0.4, (4000, 6)) * truth.capacity
    outputs = calibration_outputs(loads, truth.c1, truth.c2)
    design = np.concatenate([outputs, load_products(outputs)], axis=1)
    k, *_ = np.linalg.lstsq(design, loads, rcond=None)
    from dataclasses import replace

    inverse = replace(truth, form="inverse", c1=None, c2=None, k1=k[:6].T, k2=k[6:].T)
    inverse_table = _tables_with(inverse, small_campaign, tmp_path, "inverse")
    true_table = _tables_with(truth, small_campaign, tmp_path, "forward")
    for name in COEFFICIENTS:
        difference = np.abs(inverse_table[name].values - true_table[name].values)
        assert np.all(difference < true_table[f"{name}_std_error"].values), name


def test_the_fitted_file_is_a_campaign_calibration(calibrated, small_campaign, tmp_path):
    # OUT/calibration/calibration.toml, put in a campaign, reduces to the same table.
    fitted = calibration_from_mapping(tomllib.loads((calibrated / "calibration" / "calibration.toml").read_text()), "fitted")
    again = _tables_with(fitted, small_campaign, tmp_path, "refit")
    fit_table = xr.open_dataset(calibrated / "tables" / "coefficients.nc").load()
    for name in COEFFICIENTS:
        np.testing.assert_array_equal(again[name].values, fit_table[name].values)


def test_a_given_calibration_is_judged_on_the_schedule(small_campaign, tmp_path, capsys):
    raw = tmp_path / "judge"
    shutil.copytree(small_campaign, raw)
    write_toml(raw / "balance" / "calibration.toml", calibration_document(_truth(small_campaign)), inline=("misalignment_deg",))
    out = tmp_path / "judge_out"
    assert main(["calibrate", "--raw", str(raw), "--out", str(out), "--no-plots"]) == 0
    assert not (out / "calibration" / "calibration.toml").exists()  # nothing fitted
    ds = xr.open_dataset(out / "calibration" / "calibration_fit.nc")
    assert ds.attrs["calibration_form"] == "forward" and "term_kept" not in ds
    # The truth judged on its own rig: noise only (0.4 micro-V/V is 0.027 % of capacity).
    assert np.all(ds["two_sigma_fit"].values < 0.1)


def test_calibration_product_is_cf_compliant(calibrated):
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite.load_all_available_checkers()
    report = calibrated / "calibration_fit.cf.txt"
    passed, errors = ComplianceChecker.run_checker(
        str(calibrated / "calibration" / "calibration_fit.nc"), ["cf:1.8"], 0, "normal", output_filename=str(report), output_format="text"
    )
    assert not errors
    assert passed, report.read_text()
