"""The Python API gives the command line's numbers, to the last bit, and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import pipeline
from pipeline.cli import main

KICK = Path(__file__).resolve().parents[1] / "kicks" / "paper-fig10.toml"


@pytest.fixture(scope="module")
def cli_products(small_full_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("api_cli")
    raw = small_full_campaign
    assert main(["tables", "--raw", str(raw), "--out", str(out), "--no-plots"]) == 0
    assert main(["psp", "--raw", str(raw), "--out", str(out), "--no-plots"]) == 0
    table = out / "tables" / "coefficients.nc"
    assert main(["trajectory", "--tables", str(table), "--kick", str(KICK), "--out", str(out)]) == 0
    kicks = out.parent / "batch.csv"
    kicks.write_text("name,speed_mps,spin_rev_s,roll_deg\na,25.0,0.5,0.0\nb,27.5,1.25,30.0\nc,22.0,0.2,200.0\n")
    assert main(["trajectory", "--tables", str(table), "--kicks", str(kicks), "--out", str(out), "--workers", "1"]) == 0
    return out, raw, table


def _same_data(a: xr.Dataset, b: xr.Dataset):
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_public_names():
    for name in ("open_table", "fly", "fly_many", "disperse", "reduce_balance", "reduce_psp", "PipelineError"):
        assert name in pipeline.__all__ and callable(getattr(pipeline, name))
    assert issubclass(pipeline.ConfigError, pipeline.PipelineError)


def test_reduce_balance_is_the_tables_command(cli_products):
    out, raw, _ = cli_products
    runs, table = pipeline.reduce_balance(raw, workers=1)
    _same_data(runs, xr.open_dataset(out / "balance" / "runs.nc", decode_times=False))
    _same_data(table, xr.open_dataset(out / "tables" / "coefficients.nc"))


def test_reduce_psp_is_the_psp_command(cli_products):
    out, raw, _ = cli_products
    for path in sorted((out / "psp").glob("*.nc")):
        _same_data(pipeline.reduce_psp(raw, path.stem), xr.open_dataset(path))


def test_fly_is_the_trajectory_command(cli_products):
    out, _, table_path = cli_products
    table = pipeline.open_table(table_path)
    flight = pipeline.fly(table, KICK)
    summary = json.loads((out / "trajectory" / "paper-fig10.json").read_text())
    assert {k: v for k, v in summary.items() if k != "provenance"} == flight.summary
    _same_data(flight.history, xr.open_dataset(out / "trajectory" / "paper-fig10.nc"))
    # The defaults are the paper's kick; a path works as well as a Dataset.
    assert pipeline.fly(table_path).summary == flight.summary
    # An override changes the flight and only it.
    faster = pipeline.fly(table, speed_mps=27.0, roll_deg=30.0)
    assert faster.kick.initial.speed_mps == 27.0 and faster.kick.initial.roll_deg == 30.0
    assert faster.summary["hang_time_s"] > flight.summary["hang_time_s"]


def test_fly_many_is_the_kicks_command(cli_products):
    out, _, table = cli_products
    expected = xr.open_dataset(out / "trajectory" / "batch.nc")
    columns = {"name": ["a", "b", "c"], "speed_mps": [25.0, 27.5, 22.0], "spin_rev_s": [0.5, 1.25, 0.2], "roll_deg": [0.0, 30.0, 200.0]}
    _same_data(pipeline.fly_many(table, columns, workers=1), expected)
    records = [dict(zip(columns, values)) for values in zip(*columns.values())]
    _same_data(pipeline.fly_many(table, records, workers=1), expected)


def test_errors_are_one_line_pipeline_errors(cli_products, tmp_path):
    _, raw, table = cli_products
    with pytest.raises(pipeline.ConfigError, match="unknown \\[initial\\] key 'sped_mps'"):
        pipeline.fly(table, sped_mps=3.0)
    with pytest.raises(pipeline.ConfigError, match="outside"):
        pipeline.fly(table, speed_mps=500.0)
    with pytest.raises(pipeline.ProductError, match="missing"):
        pipeline.open_table(tmp_path / "none.nc")
    with pytest.raises(pipeline.RawDataError, match="no such PSP condition"):
        pipeline.reduce_psp(raw, "a45_s999")
    with pytest.raises(pipeline.RawDataError, match="no such campaign folder"):
        pipeline.reduce_balance(tmp_path / "nowhere")
    for exc in (pipeline.ConfigError, pipeline.ProductError, pipeline.RawDataError):
        assert issubclass(exc, pipeline.PipelineError)
