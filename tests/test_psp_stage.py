"""The PSP stage end to end on virtual-tunnel images (truth: the rendered C_P)."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main

pytestmark = pytest.mark.slow


def _truth(raw, condition):
    return np.load(raw / "virtual_tunnel_truth" / "psp" / f"{condition}.npz")["cp_truth"]


def _block_rms(error, block=8, min_valid=48):
    h, w = error.shape
    b = error[: h // block * block, : w // block * block].reshape(h // block, block, w // block, block)
    count = np.sum(np.isfinite(b), axis=(1, 3))
    means = np.nansum(b, axis=(1, 3)) / np.maximum(count, 1)
    return float(np.sqrt(np.mean(means[count >= min_valid] ** 2)))


@pytest.fixture(scope="module")
def reduced(small_psp_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("psp_out")
    status = main(["psp", "--raw", str(small_psp_campaign), "--out", str(out)])
    return status, out


def test_cp_matches_the_truth(reduced, small_psp_campaign):
    status, out = reduced
    assert status == 0
    for condition in ("a90_s60", "a90_s00", "a30_s60"):
        ds = xr.open_dataset(out / "psp" / f"{condition}.nc")
        truth = _truth(small_psp_campaign, condition)
        valid = ds["mask"].values.astype(bool)
        assert valid.sum() > 30_000
        error = np.where(valid, ds["cp"].values - truth, np.nan)
        # 8 frames here: shot noise is ~0.25 in C_P per pixel; 8x8 blocks average it away
        # and leave the systematic part (illumination change with the model's motion).
        assert np.sqrt(np.nanmean(error**2)) < 0.4, condition
        assert _block_rms(error) < 0.25, condition
        assert abs(np.nanmean(error)) < 0.08, condition
        assert ds.attrs["registration_rms_px"] < 0.5
        assert ds.attrs["tap_residual_rms_after_pa"] < ds.attrs["tap_residual_rms_before_pa"] / 3
        assert np.all(np.isnan(ds["cp"].values[~valid]))


def test_seam_low_pressure_only_at_sigma_60(reduced):
    # Fig. 5: the seam at 60 deg from stagnation lowers the pressure beside it (C_P well
    # below the ellipsoid's -1); at sigma 0 (Fig. 5b) and at alpha 30 (Fig. 6b) it does not.
    _, out = reduced

    def low_area(condition):
        cp = xr.open_dataset(out / "psp" / f"{condition}.nc")["cp"].values
        smooth = cv2.blur(np.nan_to_num(cp, nan=0.0), (9, 9)) / np.maximum(cv2.blur(np.isfinite(cp).astype(float), (9, 9)), 1e-9)
        return int(np.count_nonzero((smooth < -1.8) & np.isfinite(cp)))

    assert low_area("a90_s60") > 2000
    assert low_area("a90_s00") < 200
    assert low_area("a30_s60") < 200


def test_products_are_cf_compliant_and_carry_provenance(reduced):
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    _, out = reduced
    CheckSuite.load_all_available_checkers()
    path = out / "psp" / "a90_s60.nc"
    report = out / "cf.txt"
    passed, errors = ComplianceChecker.run_checker(str(path), ["cf:1.8"], 0, "normal", output_filename=str(report), output_format="text")
    assert passed and not errors, report.read_text()
    ds = xr.open_dataset(path)
    assert {"alpha_deg", "sigma_deg", "registration_rms_px", "input_sha256", "software_version"} <= set(ds.attrs)
    assert "psp/conditions/a90_s60/on_000.tif" in ds.attrs["input_sha256"]
    for name in ("psp_cp_sigma_sweep", "psp_cp_alpha_sweep", "psp_calibration", "psp_registration", "psp_taps"):
        assert (out / "qa" / f"{name}.png").stat().st_size > 10_000


def test_bad_conditions_are_reported_and_the_rest_processed(small_psp_campaign, tmp_path, capsys):
    raw = tmp_path / "raw"
    shutil.copytree(small_psp_campaign, raw)
    conditions = raw / "psp" / "conditions"
    for path in (conditions / "a90_s00").glob("on_*.tif"):  # missing stack
        path.unlink()
    cv2.imwrite(str(conditions / "a30_s60" / "off_003.tif"), np.zeros((100, 100), np.uint16))  # mixed sizes
    status = main(["psp", "--raw", str(raw), "--out", str(tmp_path / "out"), "--no-plots"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert status == 1
    assert "Traceback" not in "\n".join(err)
    assert len(err) == 2, err
    assert any("a90_s00" in line and "no on_NNN.tif" in line for line in err)
    assert any("a30_s60" in line and "off_003.tif" in line and "differs" in line for line in err)
    assert (tmp_path / "out" / "psp" / "a90_s60.nc").exists()


def test_markers_taps_and_calibration_failures(small_psp_campaign, tmp_path, capsys):
    raw = tmp_path / "raw"
    shutil.copytree(small_psp_campaign, raw)
    conditions = raw / "psp" / "conditions"
    for path in (conditions / "a90_s00").glob("off_*.tif"):  # no markers to be found
        frame = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(path), np.full_like(frame, 30000))
    meta = conditions / "a30_s60" / "meta.toml"
    meta.write_text(meta.read_text().replace('[[taps]]\nname = "T1"\nx_px = ', '[[taps]]\nname = "T1"\nx_px = 9999.0\nold_x = '))
    status = main(["psp", "--raw", str(raw), "--out", str(tmp_path / "out"), "--no-plots"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert status == 1 and len(err) == 2, err
    assert any("a90_s00" in line and "markers" in line for line in err)
    assert any("a30_s60" in line and "outside" in line for line in err)
    (raw / "psp" / "paint_calibration.csv").write_text("temperature_k,pressure_pa,intensity\n293.15,100000.0,40000.0\n")
    status = main(["psp", "--raw", str(raw), "--out", str(tmp_path / "out"), "--no-plots"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert status == 2 and len(err) == 1 and "paint_calibration.csv" in err[0] and "cannot be fitted" in err[0]


def test_without_a_nominal_pose_a_2d_registration_is_used(small_psp_campaign, tmp_path):
    # raw-format.md allows a condition without [camera_pose]: then a homography fitted to
    # the markers of both images registers wind-on onto wind-off (less exact than 3-D on a
    # curved model, but within the same limit here, where the motion is about a pixel).
    raw = tmp_path / "raw"
    shutil.copytree(small_psp_campaign, raw)
    meta = raw / "psp" / "conditions" / "a90_s60" / "meta.toml"
    text = meta.read_text()
    start = text.index("[camera_pose]")
    end = text.index("[[taps]]")
    meta.write_text(text[:start] + text[end:])
    assert main(["psp", "--raw", str(raw), "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    ds = xr.open_dataset(tmp_path / "out" / "psp" / "a90_s60.nc")
    assert ds.attrs["registration_method"].startswith("2-D")
    assert ds.attrs["registration_rms_px"] < 0.5
    error = np.where(ds["mask"].values > 0, ds["cp"].values - _truth(raw, "a90_s60"), np.nan)
    assert _block_rms(error) < 0.3


def test_body_surface_grid_puts_stagnation_at_sigma(reduced):
    # The grid's azimuth is measured from the lace so that the cross-flow stagnation line
    # lies at azimuth = sigma (conventions.md); at alpha 90 the C_P maximum must be there.
    _, out = reduced
    for condition, sigma in (("a90_s60", 60.0), ("a90_s00", 0.0)):
        ds = xr.open_dataset(out / "psp" / f"{condition}.nc")
        middle = ds["cp_surface"].sel(axial=slice(-0.3, 0.3)).mean("axial")
        peak = float(middle["azimuth"].values[int(np.nanargmax(middle.values))])
        assert abs((peak - sigma + 180.0) % 360.0 - 180.0) < 15.0, (condition, peak)
        assert float(middle.max()) > 0.8
