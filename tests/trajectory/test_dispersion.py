"""The Monte Carlo dispersion: no spread gives no dispersion, small spreads match linear
propagation, the tables' share scales with their errors, and a seed fixes the products."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main
from pipeline.config import kick_from_mapping
from pipeline.stages.trajectory import load_lookup
from pipeline.trajectory.aerodynamics import CoefficientLookup
from pipeline.trajectory.dispersion import SPREAD_COLUMNS, drawn_kicks, landing_statistics, run_dispersion
from pipeline.trajectory.integrator import fly_batch

KICK = Path(__file__).resolve().parents[2] / "kicks" / "paper-fig10.toml"
#: A tenth of the paper kick's plausible spread: small enough for the flight to be linear
#: in it (the bilinear table's kinks make larger spreads measurably non-linear).
SMALL = {"speed_mps": 0.05, "elevation_deg": 0.1, "azimuth_deg": 0.1, "spin_rev_s": 0.01, "pitch_deg": 0.2, "roll_deg": 1.0, "wind_mps": [0.05, 0.05, 0.0]}


@pytest.fixture(scope="module")
def table(small_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("dispersion_tables")
    assert main(["tables", "--raw", str(small_campaign), "--out", str(out), "--no-plots"]) == 0
    path = out / "tables" / "coefficients.nc"
    return path, load_lookup(path)[1]


def _kick(spread=None, **dispersion):
    return kick_from_mapping({"spread": spread or {}, "dispersion": {"spin_study_samples": 4, **dispersion}})


def test_no_spread_and_no_table_errors_give_no_dispersion(table):
    result = run_dispersion(_kick(samples=50, table_errors=False), table[1], spin_study=False, workers=1)
    stats = landing_statistics(result.total)
    assert stats.n_landed == 50
    # Every sample is the nominal kick, bit for bit (the covariance is rounding only).
    assert np.ptp(result.total.landing_x_m) == 0.0 and np.ptp(result.total.landing_y_m) == 0.0
    np.testing.assert_allclose(stats.cov_m2, 0.0, atol=1e-20)
    assert stats.hang_std_s < 1e-12
    assert result.spread_only is None and result.tables_only is None


def test_small_spreads_match_linear_propagation(table):
    # Monte Carlo landing covariance against J Sigma J^T, J from central differences of
    # single flights (tight tolerance), within the sampling error of 4000 samples.
    n = 4000
    kick = _kick(SMALL, samples=n, table_errors=False)
    result = run_dispersion(kick, table[1], spin_study=False, workers=2)
    mc = landing_statistics(result.total).cov_m2
    grid = CoefficientLookup.from_table(table[1])
    sigma = np.array([SMALL.get(name, 0.0) if component is None else SMALL["wind_mps"][component] for name, field, component in SPREAD_COLUMNS])
    steps = np.eye(len(SPREAD_COLUMNS)) * 0.5  # half a standard deviation
    z = np.concatenate([steps, -steps])
    flown = fly_batch(drawn_kicks(kick, z), grid, rtol=1e-10, atol=1e-10)
    xy = np.column_stack([flown.landing_x_m, flown.landing_y_m])
    k = len(SPREAD_COLUMNS)
    jacobian_per_sd = (xy[:k] - xy[k:]) / 1.0  # per standard deviation (steps of +-0.5)
    linear = jacobian_per_sd.T @ jacobian_per_sd
    assert np.all(sigma >= 0)
    rel = np.sqrt(2.0 / (n - 1))  # relative standard error of a variance estimate
    for i in range(2):
        assert mc[i, i] == pytest.approx(linear[i, i], rel=4 * rel)
    scale = np.sqrt(mc[0, 0] * mc[1, 1])
    assert abs(mc[0, 1] - linear[0, 1]) < 4 * scale / np.sqrt(n - 1)


def test_doubling_the_table_errors_doubles_their_share(table):
    # The tables alone: twice every standard error gives twice the landing std (the same
    # random numbers, a nearly linear flight).
    kick = _kick(samples=400)
    one = run_dispersion(kick, table[1], spin_study=False, workers=1)
    two = run_dispersion(kick, table[1], spin_study=False, workers=1, error_scale=2.0)
    s1 = np.sqrt(np.diag(landing_statistics(one.tables_only).cov_m2))
    s2 = np.sqrt(np.diag(landing_statistics(two.tables_only).cov_m2))
    assert np.all(s1 > 0)
    np.testing.assert_allclose(s2 / s1, 2.0, rtol=0.05)
    # With no kick spread the tables are the only source: total == tables alone.
    np.testing.assert_array_equal(one.total.landing_x_m, one.tables_only.landing_x_m)


def test_dispersion_command_products_and_seed(table, tmp_path, capfd):
    kick_path = tmp_path / "kick.toml"
    text = KICK.read_text().replace("samples = 2000", "samples = 300").replace("spin_study_samples = 100", "spin_study_samples = 5")
    kick_path.write_text(text)
    runs = []
    for label in ("a", "b"):
        out = tmp_path / label
        assert main(["dispersion", "--tables", str(table[0]), "--kick", str(kick_path), "--out", str(out)]) == 0
        runs.append(out)
    doc = json.loads((runs[0] / "trajectory" / "paper-fig10_dispersion.json").read_text())
    for key in (
        "name",
        "samples",
        "landing_mean_m",
        "landing_std_m",
        "landing_cov_m2",
        "ellipse95_m",
        "hang_time_mean_s",
        "hang_time_std_s",
        "max_height_mean_m",
        "max_height_std_m",
        "landing_variance_share",
    ):
        assert key in doc, key
    assert doc["samples"] == 300 and set(doc["ellipse95_m"]) == {"semi_major", "semi_minor", "angle_deg"}
    # The small campaign's calibration is fitted: its common error is drawn and flown alone.
    split = doc["table_errors_split"]
    assert split["calibration_common_error"] is True and sum(split["calibration_variance_m2"]) > 0
    share = doc["landing_variance_share"]
    assert 0.0 <= share["tables"] <= 1.0 and share["kick_spread"] == pytest.approx(1.0 - share["tables"], abs=1e-3)
    for product in ("trajectory/paper-fig10_dispersion.nc", "trajectory/paper-fig10_dispersion.json"):
        assert (runs[0] / product).read_bytes() == (runs[1] / product).read_bytes(), product
    ds = xr.open_dataset(runs[0] / "trajectory" / "paper-fig10_dispersion.nc")
    assert ds.sizes["sample"] == 300 and "speed_mps" in ds and "spin_study_lateral_deviation_m" in ds
    for suffix in ("landing", "hang_time", "spin"):
        assert (runs[0] / "qa" / f"dispersion_paper-fig10_{suffix}.png").stat().st_size > 10_000
    kick_path.write_text(text.replace("seed = 1", "seed = 2"))
    assert main(["dispersion", "--tables", str(table[0]), "--kick", str(kick_path), "--out", str(tmp_path / "c"), "--no-plots"]) == 0
    other = json.loads((tmp_path / "c" / "trajectory" / "paper-fig10_dispersion.json").read_text())
    assert other["landing_mean_m"] != doc["landing_mean_m"]
    capfd.readouterr()
    assert main(["dispersion", "--tables", str(table[0]), "--kick", str(kick_path), "--out", str(tmp_path / "d"), "--samples", "1"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--samples 1" in err[0]
