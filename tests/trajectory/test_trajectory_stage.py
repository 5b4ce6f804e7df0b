"""The trajectory command: products, the demo figures, and one-line errors for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main

KICK = Path(__file__).resolve().parents[2] / "kicks" / "paper-fig10.toml"


@pytest.fixture(scope="module")
def demo_table(small_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("traj_tables")
    assert main(["tables", "--raw", str(small_campaign), "--out", str(out), "--no-plots"]) == 0
    return out / "tables" / "coefficients.nc"


@pytest.mark.slow
def test_fig10_end_to_end_from_the_tables_stage(demo_table, tmp_path):
    # Issue 3: hang time 4.2 +- 0.1 s and max height 21.2 +- 0.4 m from the measured table.
    assert main(["trajectory", "--tables", str(demo_table), "--kick", str(KICK), "--out", str(tmp_path), "--plots"]) == 0
    summary = json.loads((tmp_path / "trajectory" / "paper-fig10.json").read_text())
    assert summary["hang_time_s"] == pytest.approx(4.2, abs=0.1)
    assert summary["max_height_m"] == pytest.approx(21.2, abs=0.4)
    assert set(summary) >= {"name", "hang_time_s", "max_height_m", "landing_position_m", "range_m", "lateral_deviation_m"}
    ds = xr.open_dataset(tmp_path / "trajectory" / "paper-fig10.nc")
    for name in ("position", "velocity", "quaternion", "angular_velocity", "alpha", "sigma", "aerodynamic_force", "CY"):
        assert name in ds
    assert ds["t"].values[-1] == pytest.approx(summary["hang_time_s"], abs=1e-4)
    assert ds["height"].values[-1] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(np.linalg.norm(ds["quaternion"].values, axis=1), 1.0, atol=1e-12)
    for name in ("views", "3d", "angles"):
        assert (tmp_path / "qa" / f"trajectory_paper-fig10_{name}.png").stat().st_size > 10_000


def test_bare_call_writes_products_only(demo_table, tmp_path):
    assert main(["trajectory", "--tables", str(demo_table), "--kick", str(KICK), "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in (tmp_path / "trajectory").iterdir()) == ["paper-fig10.json", "paper-fig10.nc"]
    assert not (tmp_path / "qa").exists()


def test_trajectory_product_is_cf_compliant(demo_table, tmp_path):
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    assert main(["trajectory", "--tables", str(demo_table), "--kick", str(KICK), "--out", str(tmp_path)]) == 0
    CheckSuite.load_all_available_checkers()
    report = tmp_path / "cf.txt"
    passed, errors = ComplianceChecker.run_checker(
        str(tmp_path / "trajectory" / "paper-fig10.nc"), ["cf:1.8"], 0, "normal", output_filename=str(report), output_format="text"
    )
    assert passed and not errors, report.read_text()


def _run_bad(capsys, *args):
    status = main(["trajectory", *map(str, args)])
    err = capsys.readouterr().err.strip().splitlines()
    return status, err


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('name = "x"\n[initial]\nsped_mps = 25.0\n', "unknown key 'sped_mps'"),
        ('name = "x"\nwhatever = 1\n', "unknown key 'whatever'"),
        ('name = "x"\n[initial]\nspeed_mps = nan\n', "not finite"),
        ('name = "x"\n[initial]\nspeed_mps = inf\n', "not finite"),
        ('name = "x"\n[initial]\nelevation_deg = 120.0\n', "outside"),
        ('name = "x"\n[ball]\nmass_kg = -1.0\n', "outside"),
        ('name = "x"\n[air]\nwind_mps = [1.0, 2.0]\n', "list of 3"),
        ('name = "x"\n[simulation]\nmax_time_s = 1.0\n', "has not landed"),
        ("this is = = not toml", "not valid TOML"),
    ],
)
def test_bad_kick_files(demo_table, tmp_path, capsys, text, fragment):
    kick = tmp_path / "bad.toml"
    kick.write_text(text)
    status, err = _run_bad(capsys, "--tables", demo_table, "--kick", kick, "--out", tmp_path)
    assert status == 2
    assert len(err) == 1 and fragment in err[0], err


def test_bad_tables(demo_table, tmp_path, capsys):
    table = xr.open_dataset(demo_table).load()
    cases = {
        "missing_variable.nc": table.drop_vars("CY"),
        "non_monotonic.nc": table.isel(sigma=[0, 2, 1] + list(range(3, table.sizes["sigma"]))),
        "with_nan.nc": table.assign(CD=table["CD"].where(table["alpha"] != 30.0)),
    }
    fragments = {"missing_variable.nc": "'CY' is missing", "non_monotonic.nc": "ascending", "with_nan.nc": "NaN"}
    for name, ds in cases.items():
        path = tmp_path / name
        ds.to_netcdf(path)
        status, err = _run_bad(capsys, "--tables", path, "--kick", KICK, "--out", tmp_path)
        assert status == 2 and len(err) == 1 and fragments[name] in err[0] and name in err[0], err
    status, err = _run_bad(capsys, "--tables", tmp_path / "absent.nc", "--kick", KICK, "--out", tmp_path)
    assert status == 2 and "missing" in err[0]
    junk = tmp_path / "junk.nc"
    junk.write_text("not netcdf")
    status, err = _run_bad(capsys, "--tables", junk, "--kick", KICK, "--out", tmp_path)
    assert status == 2 and len(err) == 1 and "junk.nc" in err[0]


def _kicks(path, rows, header="name,speed_mps,spin_rev_s,roll_deg"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def test_kicks_table_product_and_a_refused_row(demo_table, tmp_path, capfd):
    # interfaces.md "Many kicks": one row per kick, inputs echoed, outcomes and status; a
    # bad row is one stderr line (exit 1) and the other rows are flown.
    kicks = _kicks(tmp_path / "batch.csv", ["fig10,25,0.5,0", "fast,27,2.0,45", "bad,fast,1.0,0", "slow,22,0.2,90"])
    status = main(["trajectory", "--tables", str(demo_table), "--kicks", str(kicks), "--out", str(tmp_path / "out"), "--workers", "1"])
    err = capfd.readouterr().err.strip().splitlines()
    assert status == 1
    assert len(err) == 1 and "batch.csv: row 4 (bad): 'speed_mps' = 'fast' is not a number" in err[0]
    ds = xr.open_dataset(tmp_path / "out" / "trajectory" / "batch.nc")
    assert list(ds["name"].values) == ["fig10", "fast", "bad", "slow"]
    assert list(ds["status"].values) == [0, 0, 4, 0]
    assert np.isnan(ds["hang_time_s"].values[2]) and ds["speed_mps"].values[3] == 22.0
    # The first row is the paper's kick: the batch agrees with the single-kick product.
    assert main(["trajectory", "--tables", str(demo_table), "--kick", str(KICK), "--out", str(tmp_path / "one")]) == 0
    single = json.loads((tmp_path / "one" / "trajectory" / "paper-fig10.json").read_text())
    assert ds["hang_time_s"].values[0] == pytest.approx(single["hang_time_s"], abs=2e-4)
    assert ds["lateral_deviation_m"].values[0] == pytest.approx(single["lateral_deviation_m"], abs=5e-3)
    np.testing.assert_allclose(ds["range_m"].values, ds["landing_x_m"].values - ds["x_m"].values)


def test_kicks_table_with_an_unknown_column_is_one_line(demo_table, tmp_path, capfd):
    kicks = _kicks(tmp_path / "batch.csv", ["a,25,0.5,0"], header="name,sped_mps,spin_rev_s,roll_deg")
    status = main(["trajectory", "--tables", str(demo_table), "--kicks", str(kicks), "--out", str(tmp_path / "out")])
    err = capfd.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "unknown column 'sped_mps'" in err[0]
    assert not (tmp_path / "out" / "trajectory" / "batch.nc").exists()


def test_a_kick_that_does_not_land_is_reported(demo_table, tmp_path, capfd):
    kicks = _kicks(tmp_path / "batch.csv", ["up,25,0.5,0", "ground,25,0.5,0"], header="name,speed_mps,spin_rev_s,z_m")
    kicks.write_text("name,speed_mps,z_m\nup,25,-0.5\nground,25,0.0\n")
    status = main(["trajectory", "--tables", str(demo_table), "--kicks", str(kicks), "--out", str(tmp_path / "out")])
    err = capfd.readouterr().err.strip().splitlines()
    assert status == 1 and len(err) == 1 and "kick 'ground': starts at or below the ground" in err[0]
    ds = xr.open_dataset(tmp_path / "out" / "trajectory" / "batch.nc")
    assert list(ds["status"].values) == [0, 2]
