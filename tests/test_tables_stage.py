"""The balance stage end to end on a virtual-tunnel campaign (truth: reference-model.md)."""

from __future__ import annotations

import hashlib

import h5py
import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main
from pipeline.virtual_tunnel import reference_coefficients

pytestmark = pytest.mark.slow


def _tree_hash(folder):
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


@pytest.fixture(scope="module")
def reduced(small_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("processed")
    before = _tree_hash(small_campaign)
    status = main(["tables", "--raw", str(small_campaign), "--out", str(out)])
    return {"status": status, "out": out, "raw_unchanged": before == _tree_hash(small_campaign)}


def test_stage_succeeds_and_never_writes_raw(reduced):
    assert reduced["status"] == 0
    assert reduced["raw_unchanged"]


def test_table_matches_the_stand_in_truth(reduced):
    table = xr.open_dataset(reduced["out"] / "tables" / "coefficients.nc")
    a, s = np.meshgrid(table.alpha.values, table.sigma.values, indexing="ij")
    truth = reference_coefficients(a, s)
    z_all = []
    for name in ("CD", "CL", "CY", "CM"):
        err = table[name].values - truth[name]
        # "within a few thousandths" (issue 2); 8-s records here, so a little noisier than the demo.
        assert np.sqrt(np.mean(err**2)) < 0.002, name
        z_all.append(err / table[f"{name}_std_error"].values)
    z = np.concatenate([v.ravel() for v in z_all])
    # Honest errors: normalised errors have unit RMS. 192 values: the RMS of chi with 192
    # degrees of freedom is within about +-0.15 of 1 at 3 sigma; allow a little for bias.
    assert 0.75 < np.sqrt(np.mean(z**2)) < 1.3


def test_cy_cycles_per_turn(reduced):
    # Fig. 2: one cycle per turn at alpha 30, four at 90 (sign changes: 2 and 8).
    table = xr.open_dataset(reduced["out"] / "tables" / "coefficients.nc")

    def sign_changes(alpha):
        cy = table["CY"].sel(alpha=alpha).values
        cy = cy[np.abs(cy) > 0.005]
        return int(np.sum(np.sign(cy) != np.sign(np.roll(cy, 1))))

    assert sign_changes(30.0) == 2
    assert sign_changes(90.0) == 8
    assert np.nanmax(np.abs(table["CY"].sel(alpha=0.0).values)) < 0.003


def test_products_are_cf_compliant(reduced):
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite.load_all_available_checkers()
    for product in ("tables/coefficients.nc", "balance/runs.nc"):
        report = reduced["out"] / f"{product}.cf.txt"
        passed, errors = ComplianceChecker.run_checker(
            str(reduced["out"] / product), ["cf:1.8"], 0, "normal", output_filename=str(report), output_format="text"
        )
        assert not errors, product
        assert passed, report.read_text()


def test_table_layout_and_provenance(reduced):
    table = xr.open_dataset(reduced["out"] / "tables" / "coefficients.nc")
    assert table.attrs["Conventions"].startswith("CF-")
    assert table.attrs["reference_area_m2"] == pytest.approx(0.028353, rel=1e-4)
    assert table.attrs["reference_length_m"] == pytest.approx(0.300)
    assert "balance/calibration.toml" in table.attrs["input_sha256"]
    assert table["CD"].attrs["ancillary_variables"] == "CD_std_error"
    assert list(table.alpha.values) == [0, 30, 60, 90]
    assert np.all(np.diff(table.sigma.values) > 0)


def test_qa_figures_written(reduced):
    qa = reduced["out"] / "qa"
    for name in ("balance_cy_vs_sigma", "balance_coefficients_vs_alpha", "balance_spectra", "balance_zero_drift", "balance_calibration"):
        assert (qa / f"{name}.png").stat().st_size > 10_000


def test_rerun_reproduces_products(reduced, small_campaign, tmp_path):
    status = main(["tables", "--raw", str(small_campaign), "--out", str(tmp_path), "--no-plots"])
    assert status == 0
    for product in ("tables/coefficients.nc", "balance/runs.nc"):
        assert (tmp_path / product).read_bytes() == (reduced["out"] / product).read_bytes(), product


def test_bad_inputs_are_reported_and_the_rest_reduced(campaign_copy, tmp_path, capsys):
    runs = campaign_copy / "balance" / "runs"
    on_files = {}
    for path in sorted(runs.glob("*.h5")):
        with h5py.File(path, "r") as h:
            if h.attrs["kind"] == "wind_on":
                on_files[(float(h.attrs["alpha_deg"]), float(h.attrs["sigma_deg"]))] = (path, str(h.attrs["wind_off_run"]))
    # 1. not HDF5 at all
    junk, _ = on_files[(30.0, 0.0)]
    junk.write_bytes(b"garbage")
    # 2. truncated
    cut, _ = on_files[(30.0, 90.0)]
    cut.write_bytes(cut.read_bytes()[:3000])
    # 3. clipped samples
    clipped, _ = on_files[(60.0, 120.0)]
    with h5py.File(clipped, "r+") as h:
        counts = h["counts"][...]
        counts[100:110, 2] = 32767
        h["counts"][...] = counts
    # 4. its wind-off removed
    orphan, off_id = on_files[(90.0, 30.0)]
    (runs / f"{off_id}.h5").unlink()
    # 5. nonsense attribute
    silly, _ = on_files[(0.0, 180.0)]
    with h5py.File(silly, "r+") as h:
        h.attrs["t_air_k"] = -5.0
    status = main(["tables", "--raw", str(campaign_copy), "--out", str(tmp_path), "--no-plots"])
    err = capsys.readouterr().err
    assert status == 1
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    for path in (junk, cut, clipped, orphan, silly):
        assert sum(str(path) in line for line in lines) == 1, (path, lines)
    assert any("clipped" in line for line in lines)
    assert any("wind-off" in line and "missing" in line for line in lines)
    table = xr.open_dataset(tmp_path / "tables" / "coefficients.nc")
    assert np.isnan(table["CD"].sel(alpha=60.0, sigma=120.0))
    assert np.isnan(table["CD"].sel(alpha=90.0, sigma=30.0))
    # Runs that could not be read at all leave their attitude out or NaN; the rest is reduced.
    assert int(np.isfinite(table["CD"].values).sum()) == 48 - 5
    runs_ds = xr.open_dataset(tmp_path / "balance" / "runs.nc")
    assert "clipped" in " ".join(str(v) for v in runs_ds["rejection_reason"].values)


def test_an_unreadable_attitude_stays_on_the_grid_as_nan(campaign_copy, tmp_path):
    # Regression with a reason: every wind-on at alpha 60 unreadable must leave an alpha 60
    # row of NaN (its wind-off runs say it was planned), not a table without that row,
    # which a flight would silently interpolate across.
    for path in sorted((campaign_copy / "balance" / "runs").glob("*.h5")):
        with h5py.File(path, "r") as h:
            doomed = h.attrs["kind"] == "wind_on" and float(h.attrs["alpha_deg"]) == 60.0
        if doomed:
            path.write_bytes(b"lost")
    assert main(["tables", "--raw", str(campaign_copy), "--out", str(tmp_path), "--no-plots"]) == 1
    table = xr.open_dataset(tmp_path / "tables" / "coefficients.nc")
    assert list(table.alpha.values) == [0, 30, 60, 90]
    assert np.all(np.isnan(table["CD"].sel(alpha=60.0).values))
    assert np.all(np.isfinite(table["CD"].sel(alpha=90.0).values))


def test_missing_calibration_is_fatal_with_one_line(campaign_copy, tmp_path, capsys):
    (campaign_copy / "balance" / "calibration.toml").unlink()
    status = main(["tables", "--raw", str(campaign_copy), "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "calibration.toml" in err[0]


def test_demo_refuses_to_touch_a_campaign(small_campaign, tmp_path, capsys):
    before = _tree_hash(small_campaign)
    assert main(["demo", "--raw", str(small_campaign), "--if-missing"]) == 0
    assert main(["demo", "--raw", str(small_campaign)]) == 2
    assert _tree_hash(small_campaign) == before
    other = tmp_path / "not-a-campaign"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["demo", "--raw", str(other)]) == 2
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
