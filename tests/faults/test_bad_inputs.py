"""Bad inputs, one parametrised case each: the contract holds for every one.

Each case damages a private copy of the tiny campaign (or its kick, or its products), runs
one command, and the shared checks assert: the exit status of the contract, one stderr
line per bad input naming it (and the reason), no traceback, the raw data unchanged
(SHA-256 of the whole tree before and after), no temporary file left behind. A case's own
``check`` asserts that the rest was processed and that nothing stale looks current.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from faults_support import WIND_OFF_LAST, WIND_ON_LAST, Workspace, record, run_cli, temporaries, tree_hash

pytestmark = pytest.mark.slow


# --------------------------------------------------------------------------- damage
def _set_attr(path: Path, name: str, value) -> None:
    with h5py.File(path, "r+") as handle:
        if value is None:
            del handle.attrs[name]
        else:
            handle.attrs[name] = value


def _rewrite_dataset(path: Path, name: str, data) -> None:
    with h5py.File(path, "r+") as handle:
        del handle[name]
        if data is not None:
            handle.create_dataset(name, data=data)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def _truncate(path: Path, fraction=0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])


def _garbage(path: Path, size=4096) -> None:
    path.write_bytes(np.random.default_rng(20261215).integers(0, 256, size, dtype=np.uint8).tobytes())


def _write_tiff(path: Path, image) -> None:
    import cv2

    assert cv2.imwrite(str(path), image)


def _calibration(ws: Workspace) -> Path:
    return ws.raw / "balance" / "calibration.toml"


def _forward(ws: Workspace) -> None:
    """Give the campaign the virtual balance's true forward calibration (C1, C2)."""
    shutil.copy(ws.raw / "virtual_tunnel_truth" / "balance_calibration.toml", _calibration(ws))
    (ws.raw / "balance" / "loadings.csv").unlink()


def _loadings(ws: Workspace) -> Path:
    return ws.raw / "balance" / "loadings.csv"


def _drop_series_zeros(ws: Workspace) -> None:
    lines = _loadings(ws).read_text().splitlines()
    keep = [lines[0]] + [line for line in lines[1:] if not (line.startswith("3,") and ",0.0,0.0,0.0,0.0,0.0,0.0," in line)]
    _loadings(ws).write_text("\n".join(keep) + "\n")


def _few_loadings(ws: Workspace) -> None:
    lines = _loadings(ws).read_text().splitlines()
    _loadings(ws).write_text("\n".join(lines[:5]) + "\n")


def _meta(ws: Workspace, name="a90_s60") -> Path:
    return ws.condition(name) / "meta.toml"


def _drop_taps(ws: Workspace) -> None:
    for name in ("a90_s60", "a30_s60"):
        text = _meta(ws, name).read_text()
        _meta(ws, name).write_text(text.split("[[taps]]")[0])


def _reattitude(ws: Workspace) -> None:
    # A lab campaign at attitudes the paper never used.
    for name, (alpha, sigma) in (("a90_s60", (45.0, 120.0)), ("a30_s60", (45.0, 150.0))):
        text = _meta(ws, name).read_text()
        text = re.sub(r"^alpha_deg = .*$", f"alpha_deg = {alpha}", text, count=1, flags=re.M)
        text = re.sub(r"^sigma_deg = .*$", f"sigma_deg = {sigma}", text, count=1, flags=re.M)
        _meta(ws, name).write_text(text)


def _few_markers(ws: Workspace) -> None:
    path = ws.raw / "psp" / "markers.csv"
    path.write_text("\n".join(path.read_text().splitlines()[:4]) + "\n")


def _one_temperature(ws: Workspace) -> None:
    path = ws.raw / "psp" / "paint_calibration.csv"
    lines = path.read_text().splitlines()
    first_t = lines[1].split(",")[0]
    path.write_text("\n".join([lines[0]] + [line for line in lines[1:] if line.split(",")[0] == first_t][:2]) + "\n")


def _nan_table(ws: Workspace) -> None:
    table = ws.extra["table"]
    ds = xr.open_dataset(table).load()
    ds["CD"][0, 0] = np.nan
    table.unlink()
    ds.to_netcdf(table)


def _shuffle_sigma(ws: Workspace) -> None:
    table = ws.extra["table"]
    ds = xr.open_dataset(table).load()
    ds = ds.isel(sigma=[1, 0, 2, 3])
    table.unlink()
    ds.to_netcdf(table)


def _hide_markers(ws: Workspace) -> None:
    import cv2

    for path in sorted(ws.condition().glob("on_*.tif")):
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        # Fill every dark blob with its surroundings' level: a closing wider than a marker.
        closed = cv2.morphologyEx(image, cv2.MORPH_CLOSE, np.ones((41, 41), np.uint8))
        assert cv2.imwrite(str(path), closed)


def _drop_table_variable(ws: Workspace) -> None:
    table = ws.extra["table"]
    ds = xr.open_dataset(table).load().drop_vars("CY")
    table.unlink()
    ds.to_netcdf(table)


# --------------------------------------------------------------------------- checks
def _rejected(ws: Workspace, run_id: str, reason: str):
    """The run is in runs.nc, flagged rejected with its reason, and the rest was reduced."""
    runs = xr.open_dataset(ws.out / "balance" / "runs.nc").load()
    ids = list(runs["run_id"].values)
    assert run_id in ids, ids
    k = ids.index(run_id)
    assert int(runs["flags"].values[k]) & 8, "not flagged rejected"
    assert re.search(reason, str(runs["rejection_reason"].values[k])), runs["rejection_reason"].values[k]
    assert runs.sizes["run"] == 12
    assert int(((runs["flags"].values & 8) == 0).sum()) == 11
    table = xr.open_dataset(ws.out / "tables" / "coefficients.nc")
    assert table["CD"].shape == (3, 4)
    assert int(np.isnan(table["CD"].values).sum()) == 1


def _table_nan_at_last(ws: Workspace):
    table = xr.open_dataset(ws.out / "tables" / "coefficients.nc")
    assert np.isnan(float(table["CD"].sel(alpha=90.0, sigma=270.0)))
    assert int(np.isnan(table["CD"].values).sum()) == 1


def _nothing_written(ws: Workspace):
    products = [p for p in ws.out.rglob("*") if p.is_file() and not p.name.startswith(".")] if ws.out.exists() else []
    assert not products, products


def _one_condition_left(ws: Workspace):
    assert (ws.out / "psp" / "a30_s60.nc").exists()
    assert not (ws.out / "psp" / "a90_s60.nc").exists(), "the failed condition's old product looks current"


def _no_taps_ok(ws: Workspace):
    for name in ("a90_s60", "a30_s60"):
        ds = xr.open_dataset(ws.out / "psp" / f"{name}.nc")
        assert ds.attrs["tap_correction"] == "none"
        assert int(ds["mask"].sum()) > 1000
    assert not (ws.out / "qa" / "psp_taps.png").exists()
    assert (ws.out / "qa" / "psp_cp_sigma_sweep.png").exists()


def _maps_at_other_attitudes(ws: Workspace):
    assert (ws.out / "qa" / "psp_cp_sigma_sweep.png").exists()
    assert not (ws.out / "qa" / "psp_cp_alpha_sweep.png").exists()  # one alpha: no alpha sweep


def _tables_still_written(ws: Workspace):
    assert (ws.out / "tables" / "coefficients.nc").exists()


# --------------------------------------------------------------------------- cases
@dataclass(frozen=True)
class Case:
    id: str
    what: str
    command: str  # tables | psp | trajectory | all
    damage: Callable[[Workspace], None]
    status: int
    names: tuple[str, ...]  # each must appear in stderr (path fragments of the bad inputs)
    reason: str = ""  # a regular expression the stderr must match
    lines: int | None = 1  # stderr lines expected (None: at least one)
    check: Callable[[Workspace], None] | None = None
    needs_products: bool = False  # start from the clean products of a previous run


def _log(ws: Workspace, run_id=WIND_ON_LAST) -> Path:
    return ws.log(run_id)


CASES = [
    # ---- balance logs (tables)
    Case(
        "log-truncated",
        "a wind-on log cut to half its bytes",
        "tables",
        lambda ws: _truncate(_log(ws)),
        1,
        ("0025.h5",),
        "HDF5|truncated",
        check=lambda ws: _rejected(ws, "0025", "HDF5|truncated"),
    ),
    Case(
        "log-garbage",
        "a wind-on log of random bytes",
        "tables",
        lambda ws: _garbage(_log(ws)),
        1,
        ("0025.h5",),
        "not a readable HDF5",
        check=lambda ws: _rejected(ws, "0025", "HDF5"),
    ),
    Case(
        "log-empty",
        "a wind-on log of zero bytes",
        "tables",
        lambda ws: _log(ws).write_bytes(b""),
        1,
        ("0025.h5",),
        "empty file",
        check=lambda ws: _rejected(ws, "0025", "empty"),
    ),
    Case(
        "log-counts-float",
        "counts stored as float32",
        "tables",
        lambda ws: _rewrite_dataset(_log(ws), "counts", np.zeros((3000, 6), np.float32)),
        1,
        ("0025.h5",),
        "dtype",
        check=lambda ws: _rejected(ws, "0025", "dtype"),
    ),
    Case(
        "log-counts-5-columns",
        "counts of shape (n, 5)",
        "tables",
        lambda ws: _rewrite_dataset(_log(ws), "counts", np.zeros((3000, 5), np.int16)),
        1,
        ("0025.h5",),
        "shape",
        check=lambda ws: _rejected(ws, "0025", "shape"),
    ),
    Case(
        "log-no-q",
        "the q_pa dataset missing",
        "tables",
        lambda ws: _rewrite_dataset(_log(ws), "q_pa", None),
        1,
        ("0025.h5",),
        "missing dataset 'q_pa'",
        check=lambda ws: _rejected(ws, "0025", "q_pa"),
    ),
    Case(
        "log-q-short",
        "q_pa shorter than counts",
        "tables",
        lambda ws: _rewrite_dataset(_log(ws), "q_pa", np.full(100, 137.0, np.float32)),
        1,
        ("0025.h5",),
        "q_pa has shape",
        check=_table_nan_at_last,
    ),
    Case(
        "log-no-start",
        "the start_utc attribute missing",
        "tables",
        lambda ws: _set_attr(_log(ws), "start_utc", None),
        1,
        ("0025.h5",),
        "start_utc",
        check=lambda ws: _rejected(ws, "0025", "start_utc"),
    ),
    Case(
        "log-bad-time",
        "start_utc that is not a time",
        "tables",
        lambda ws: _set_attr(_log(ws), "start_utc", "yesterday"),
        1,
        ("0025.h5",),
        "ISO 8601",
        check=_table_nan_at_last,
    ),
    Case(
        "log-alpha-text",
        "alpha_deg holding a word",
        "tables",
        lambda ws: _set_attr(_log(ws), "alpha_deg", "ninety"),
        1,
        ("0025.h5",),
        "alpha_deg",
        check=_table_nan_at_last,
    ),
    Case(
        "log-alpha-range", "alpha_deg = 120", "tables", lambda ws: _set_attr(_log(ws), "alpha_deg", 120.0), 1, ("0025.h5",), "outside", check=_table_nan_at_last
    ),
    Case("log-kind", 'kind = "windy"', "tables", lambda ws: _set_attr(_log(ws), "kind", "windy"), 1, ("0025.h5",), "kind", check=_table_nan_at_last),
    Case("log-p-inf", "p_atm_pa infinite", "tables", lambda ws: _set_attr(_log(ws), "p_atm_pa", np.inf), 1, ("0025.h5",), "p_atm_pa", check=_table_nan_at_last),
    Case(
        "log-gain-negative",
        "a negative amplifier gain",
        "tables",
        lambda ws: _set_attr(_log(ws), "gain", -1000.0),
        1,
        ("0025.h5",),
        "gain",
        check=_table_nan_at_last,
    ),
    Case(
        "log-q-nan",
        "NaN samples in q_pa",
        "tables",
        lambda ws: _rewrite_dataset(_log(ws), "q_pa", np.full(3000, np.nan, np.float32)),
        1,
        ("0025.h5",),
        "non-finite",
        check=lambda ws: _rejected(ws, "0025", "non-finite"),
    ),
    Case(
        "log-clipped",
        "a sample at the A/D rail (+32767)",
        "tables",
        lambda ws: _clip(_log(ws)),
        1,
        ("0025.h5",),
        "clipped",
        check=lambda ws: _rejected(ws, "0025", "clipped"),
    ),
    Case(
        "log-duplicate-id",
        "a second file with a run_id already used",
        "tables",
        lambda ws: shutil.copy(_log(ws), ws.raw / "balance" / "runs" / "9999.h5"),
        1,
        ("9999.h5",),
        "already used",
        check=_tables_still_written,
    ),
    Case(
        "wind-off-missing",
        "a wind-on whose wind-off file is absent",
        "tables",
        lambda ws: _log(ws, WIND_OFF_LAST).unlink(),
        1,
        ("0025.h5",),
        "wind-off run '0024' is missing",
        check=lambda ws: _rejected(ws, "0025", "missing"),
    ),
    Case(
        "wind-off-garbage",
        "a wind-off log of random bytes (its wind-on cannot be tared)",
        "tables",
        lambda ws: _garbage(_log(ws, WIND_OFF_LAST)),
        1,
        ("0024.h5", "0025.h5"),
        "wind-off run 0024 .0024.h5. could not be read",
        lines=2,
        check=lambda ws: _rejected(ws, "0025", "0024"),
    ),
    Case(
        "no-load-none",
        "every no_load acquisition removed",
        "tables",
        lambda ws: [_log(ws, r).unlink() for r in ("0001", "0026")],
        2,
        ("runs",),
        "no usable no_load",
        check=_nothing_written,
    ),
    Case(
        "logs-none",
        "an empty balance/runs folder",
        "tables",
        lambda ws: [p.unlink() for p in (ws.raw / "balance" / "runs").glob("*.h5")],
        2,
        ("runs",),
        "no balance logs",
        check=_nothing_written,
    ),
    # ---- campaign and calibration configuration (tables)
    Case(
        "campaign-missing",
        "campaign.toml absent",
        "tables",
        lambda ws: (ws.raw / "campaign.toml").unlink(),
        2,
        ("campaign.toml",),
        "missing",
        check=_nothing_written,
    ),
    Case(
        "campaign-is-folder",
        "campaign.toml is a folder",
        "tables",
        lambda ws: _make_folder(ws.raw / "campaign.toml"),
        2,
        ("campaign.toml",),
        "folder",
        check=_nothing_written,
    ),
    Case(
        "campaign-not-toml",
        "campaign.toml that is not TOML",
        "tables",
        lambda ws: (ws.raw / "campaign.toml").write_text("model = [unclosed\n"),
        2,
        ("campaign.toml",),
        "not valid TOML",
        check=_nothing_written,
    ),
    Case(
        "campaign-binary",
        "campaign.toml of random bytes",
        "tables",
        lambda ws: _garbage(ws.raw / "campaign.toml"),
        2,
        ("campaign.toml",),
        "TOML",
        check=_nothing_written,
    ),
    Case(
        "campaign-format",
        "a campaign of an unknown format",
        "tables",
        lambda ws: _edit(ws.raw / "campaign.toml", "rugby-tunnel-campaign/1", "rugby-tunnel-campaign/9"),
        2,
        ("campaign.toml",),
        "format",
        check=_nothing_written,
    ),
    Case(
        "campaign-diameter-text",
        'model.diameter_m = "19 cm"',
        "tables",
        lambda ws: _edit(ws.raw / "campaign.toml", "diameter_m = 0.19", 'diameter_m = "19 cm"'),
        2,
        ("campaign.toml",),
        "diameter_m",
        check=_nothing_written,
    ),
    Case(
        "campaign-nozzle-text",
        'tunnel.nozzle_width_m = "wide"',
        "tables",
        lambda ws: _edit(ws.raw / "campaign.toml", "nozzle_width_m = 1.5", 'nozzle_width_m = "wide"'),
        2,
        ("campaign.toml",),
        "nozzle_width_m",
        check=_nothing_written,
    ),
    Case(
        "campaign-section-kind",
        "tunnel.test_section = 3",
        "tables",
        lambda ws: _edit(ws.raw / "campaign.toml", 'test_section = "open-jet"', "test_section = 3"),
        2,
        ("campaign.toml",),
        "test_section",
        check=_nothing_written,
    ),
    Case(
        "calibration-missing",
        "balance/calibration.toml absent",
        "tables",
        lambda ws: _calibration(ws).unlink(),
        2,
        ("calibration.toml",),
        "missing",
        check=_nothing_written,
    ),
    Case(
        "calibration-is-folder",
        "calibration.toml is a folder",
        "tables",
        lambda ws: _make_folder(_calibration(ws)),
        2,
        ("calibration.toml",),
        "folder",
        check=_nothing_written,
    ),
    Case(
        "calibration-capacity-text",
        "capacity holding a string",
        "tables",
        lambda ws: _edit(_calibration(ws), "capacity = [60.0,", 'capacity = ["sixty",'),
        2,
        ("calibration.toml",),
        "capacity",
        check=_nothing_written,
    ),
    Case(
        "calibration-capacity-short",
        "capacity of five numbers",
        "tables",
        lambda ws: _edit(_calibration(ws), "capacity = [60.0,", "capacity = ["),
        2,
        ("calibration.toml",),
        "capacity",
        check=_nothing_written,
    ),
    Case(
        "calibration-iterations-text",
        'max_iterations = "fifty"',
        "tables",
        lambda ws: _edit(_calibration(ws), "max_iterations = 50", 'max_iterations = "fifty"'),
        2,
        ("calibration.toml",),
        "max_iterations",
        check=_nothing_written,
    ),
    Case(
        "calibration-iterations-fraction",
        "max_iterations = 2.5",
        "tables",
        lambda ws: _edit(_calibration(ws), "max_iterations = 50", "max_iterations = 2.5"),
        2,
        ("calibration.toml",),
        "whole number",
        check=_nothing_written,
    ),
    Case(
        "calibration-centre-text",
        'model_centre_m = "middle"',
        "tables",
        lambda ws: _sub(_calibration(ws), r"model_centre_m = \[[^\]]*\]", 'model_centre_m = "middle"'),
        2,
        ("calibration.toml",),
        "model_centre_m",
        check=_nothing_written,
    ),
    Case(
        "calibration-centre-two",
        "model_centre_m of two numbers",
        "tables",
        lambda ws: _sub(_calibration(ws), r"model_centre_m = \[[^\]]*\]", "model_centre_m = [0.0, 0.1]"),
        2,
        ("calibration.toml",),
        "model_centre_m",
        check=_nothing_written,
    ),
    Case(
        "calibration-misalignment-text",
        'misalignment roll = "a bit"',
        "tables",
        lambda ws: _sub(_calibration(ws), r"roll = [-0-9.e]+", 'roll = "a bit"'),
        2,
        ("calibration.toml",),
        "misalignment",
        check=_nothing_written,
    ),
    Case(
        "calibration-c1-shape",
        "C1 with a row missing",
        "tables",
        lambda ws: _forward(ws) or _sub(_calibration(ws), r"^C1 = \[\[[^\]]*\], ", "C1 = [", flags=re.M),
        2,
        ("calibration.toml",),
        "C1",
        check=_nothing_written,
    ),
    Case(
        "calibration-c1-singular",
        "C1 all zeros",
        "tables",
        lambda ws: _forward(ws) or _sub(_calibration(ws), r"^C1 = .*$", "C1 = [" + ", ".join(["[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"] * 6) + "]", flags=re.M),
        2,
        ("calibration.toml",),
        "singular",
        check=_nothing_written,
    ),
    Case(
        "calibration-c2-text",
        "C2 holding a string",
        "tables",
        lambda ws: _forward(ws) or _sub(_calibration(ws), r"^C2 = \[\[[-0-9.e]+", 'C2 = [["x"', flags=re.M),
        2,
        ("calibration.toml",),
        "C2",
        check=_nothing_written,
    ),
    # ---- the calibration rig's schedule (calibrate)
    Case(
        "loadings-missing",
        'form "fit" without loadings.csv',
        "calibrate",
        lambda ws: _loadings(ws).unlink(),
        2,
        ("loadings.csv",),
        "missing",
        check=_nothing_written,
    ),
    Case(
        "loadings-is-folder",
        "loadings.csv is a folder",
        "calibrate",
        lambda ws: _make_folder(_loadings(ws)),
        2,
        ("loadings.csv",),
        "folder",
        check=_nothing_written,
    ),
    Case(
        "loadings-cell-text",
        "a non-numeric output cell",
        "calibrate",
        lambda ws: _sub(_loadings(ws), r"^(1,3,false,[^\n]*,)[-0-9.e]+$", r"\g<1>n/a", flags=re.M),
        2,
        ("loadings.csv", "row 5", "B6_mv_v"),
        "not a number",
        check=_nothing_written,
    ),
    Case(
        "loadings-column-missing",
        "no B3_mv_v column",
        "calibrate",
        lambda ws: _sub(_loadings(ws), r"B3_mv_v", "B3_volts"),
        2,
        ("loadings.csv",),
        "B3_mv_v",
        check=_nothing_written,
    ),
    Case(
        "loadings-no-zero",
        "a series without a zero-load point",
        "calibrate",
        _drop_series_zeros,
        2,
        ("loadings.csv",),
        "series 3 has no zero-load point",
        check=_nothing_written,
    ),
    Case("loadings-too-few", "four load points", "calibrate", _few_loadings, 2, ("loadings.csv",), "never loads|cannot determine", check=_nothing_written),
    Case(
        "loadings-under-tables",
        'a non-numeric cell, seen by the tables stage (form "fit")',
        "tables",
        lambda ws: _sub(_loadings(ws), r"^(1,3,false,[^\n]*,)[-0-9.e]+$", r"\g<1>n/a", flags=re.M),
        2,
        ("loadings.csv", "row 5"),
        "not a number",
        check=_nothing_written,
    ),
    Case(
        "calibration-form",
        'form = "matrix" (none of the three)',
        "calibrate",
        lambda ws: _edit(_calibration(ws), 'form = "fit"', 'form = "matrix"'),
        2,
        ("calibration.toml",),
        "form 'matrix' is not one of",
        check=_nothing_written,
    ),
    Case(
        "calibration-k1-shape",
        "an inverse calibration whose K1 is 5 x 6",
        "tables",
        lambda ws: _sub(_calibration(ws), r'^form = "fit"$', 'form = "inverse"\nK1 = [' + ", ".join(["[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]"] * 5) + "]", flags=re.M),
        2,
        ("calibration.toml",),
        "K1",
        check=_nothing_written,
    ),
    Case(
        "calibrate-nothing-to-judge",
        "calibrate on a forward calibration with no loading schedule",
        "calibrate",
        _forward,
        2,
        ("loadings.csv",),
        "nothing to judge",
        check=_nothing_written,
    ),
    # ---- PSP (psp)
    Case(
        "tiff-truncated",
        "one wind-on frame cut short",
        "psp",
        lambda ws: _truncate(ws.condition() / "on_001.tif", 0.3),
        1,
        ("a90_s60", "on_001.tif"),
        "TIFF",
        check=_one_condition_left,
        needs_products=True,
    ),
    Case(
        "tiff-garbage",
        "one wind-off frame of random bytes",
        "psp",
        lambda ws: _garbage(ws.condition() / "off_000.tif"),
        1,
        ("a90_s60", "off_000.tif"),
        "TIFF",
        check=_one_condition_left,
        needs_products=True,
    ),
    Case(
        "tiff-empty",
        "one dark frame of zero bytes",
        "psp",
        lambda ws: (ws.condition() / "dark_000.tif").write_bytes(b""),
        1,
        ("a90_s60", "dark_000.tif"),
        "empty",
        check=_one_condition_left,
    ),
    Case(
        "tiff-missing-on",
        "every wind-on frame of a condition removed",
        "psp",
        lambda ws: [p.unlink() for p in ws.condition().glob("on_*.tif")],
        1,
        ("a90_s60",),
        "no on_NNN.tif",
        check=_one_condition_left,
        needs_products=True,
    ),
    Case(
        "tiff-size",
        "one frame of another size",
        "psp",
        lambda ws: _write_tiff(ws.condition() / "on_002.tif", np.zeros((100, 120), np.uint16)),
        1,
        ("a90_s60", "on_002.tif"),
        "size",
        check=_one_condition_left,
    ),
    Case(
        "tiff-8-bit",
        "one frame in 8 bits",
        "psp",
        lambda ws: _write_tiff(ws.condition() / "on_002.tif", np.zeros((512, 640), np.uint8)),
        1,
        ("a90_s60", "on_002.tif"),
        "uint16|16-bit",
        check=_one_condition_left,
    ),
    Case(
        "tiff-rgb",
        "one frame with three channels",
        "psp",
        lambda ws: _write_tiff(ws.condition() / "off_001.tif", np.zeros((512, 640, 3), np.uint16)),
        1,
        ("a90_s60", "off_001.tif"),
        "channels",
        check=_one_condition_left,
    ),
    Case("meta-missing", "a condition without meta.toml", "psp", lambda ws: _meta(ws).unlink(), 1, ("a90_s60",), "missing", check=_one_condition_left),
    Case(
        "meta-not-toml",
        "meta.toml that is not TOML",
        "psp",
        lambda ws: _meta(ws).write_text("alpha_deg = = 3\n"),
        1,
        ("a90_s60",),
        "TOML",
        check=_one_condition_left,
    ),
    Case(
        "meta-q-text",
        'q_pa = "high"',
        "psp",
        lambda ws: _sub(_meta(ws), r"^q_pa = .*$", 'q_pa = "high"', flags=re.M),
        1,
        ("a90_s60",),
        "q_pa",
        check=_one_condition_left,
    ),
    Case(
        "meta-pose-short",
        "camera_pose rvec of two numbers",
        "psp",
        lambda ws: _sub(_meta(ws), r"^rvec = .*$", "rvec = [1.0, 2.0]", flags=re.M),
        1,
        ("a90_s60",),
        "camera_pose",
        check=_one_condition_left,
    ),
    Case(
        "meta-taps-not-tables",
        "taps = 5",
        "psp",
        lambda ws: _meta(ws).write_text(_meta(ws).read_text().split("[[taps]]")[0].replace("[camera_pose]", "taps = 5\n\n[camera_pose]")),
        1,
        ("a90_s60",),
        "taps",
        check=_one_condition_left,
    ),
    Case(
        "pose-far-off",
        "a nominal camera pose 0.6 rad and 5 cm off (markers cannot be matched)",
        "psp",
        lambda ws: (
            _sub(_meta(ws), r"^tvec_m = \[([-0-9.e]+)", "tvec_m = [0.05", flags=re.M) or _sub(_meta(ws), r"^rvec = \[([-0-9.e]+)", "rvec = [-1.45", flags=re.M)
        ),
        1,
        ("a90_s60",),
        "marker|registration|pose",
        check=_one_condition_left,
    ),
    Case(
        "markers-hidden",
        "every marker painted over in the wind-on frames (none found)",
        "psp",
        lambda ws: _hide_markers(ws),
        1,
        ("a90_s60",),
        "marker",
        check=_one_condition_left,
    ),
    Case(
        "tap-outside",
        "a tap outside the image",
        "psp",
        lambda ws: _sub(_meta(ws), r"^x_px = .*$", "x_px = 5000.0", flags=re.M),
        1,
        ("a90_s60",),
        "outside",
        check=_one_condition_left,
    ),
    Case("taps-none", "conditions without [[taps]] (optional in the format)", "psp", _drop_taps, 0, (), lines=0, check=_no_taps_ok),
    Case(
        "attitudes-other",
        "conditions at attitudes the paper never used (alpha 45, sigma 120 and 150)",
        "psp",
        _reattitude,
        0,
        (),
        lines=0,
        check=_maps_at_other_attitudes,
    ),
    Case("markers-too-few", "markers.csv with three markers", "psp", _few_markers, 2, ("markers.csv",), "at least", check=_nothing_written),
    Case(
        "markers-text",
        "a marker coordinate that is a word",
        "psp",
        lambda ws: _sub(ws.raw / "psp" / "markers.csv", r"^M01,[^,]+,", "M01,left,", flags=re.M),
        2,
        ("markers.csv",),
        "not a number",
        check=_nothing_written,
    ),
    Case(
        "paint-unfittable",
        "paint calibration at one temperature with two points",
        "psp",
        _one_temperature,
        2,
        ("paint_calibration.csv",),
        "fitted",
        check=_nothing_written,
    ),
    Case(
        "paint-header",
        "paint calibration without the intensity column",
        "psp",
        lambda ws: _sub(ws.raw / "psp" / "paint_calibration.csv", r"intensity", "counts"),
        2,
        ("paint_calibration.csv",),
        "header",
        check=_nothing_written,
    ),
    Case(
        "distortion-length",
        "camera distortion of three numbers",
        "psp",
        lambda ws: _edit(ws.raw / "campaign.toml", "distortion = [0.0, 0.0, 0.0, 0.0, 0.0]", "distortion = [0.0, 0.0, 0.0]"),
        2,
        ("campaign.toml",),
        "distortion",
        check=_nothing_written,
    ),
    Case(
        "distortion-text",
        'camera distortion = "none"',
        "psp",
        lambda ws: _edit(ws.raw / "campaign.toml", "distortion = [0.0, 0.0, 0.0, 0.0, 0.0]", 'distortion = "none"'),
        2,
        ("campaign.toml",),
        "distortion",
        check=_nothing_written,
    ),
    Case(
        "camera-width-fraction",
        "camera width_px = 640.5",
        "psp",
        lambda ws: _edit(ws.raw / "campaign.toml", "width_px = 640", "width_px = 640.5"),
        2,
        ("campaign.toml",),
        "width_px",
        check=_nothing_written,
    ),
    Case(
        "psp-none",
        "a campaign without [psp] asked for PSP",
        "psp",
        lambda ws: _sub(ws.raw / "campaign.toml", r"\[psp\][\s\S]*\Z", ""),
        2,
        ("campaign.toml",),
        r"no \[psp\]",
        check=_nothing_written,
    ),
    # ---- kicks and tables (trajectory)
    Case("kick-is-folder", "the kick path is a folder", "trajectory", lambda ws: _make_folder(ws.kick), 2, ("kick.toml",), "folder", needs_products=True),
    Case(
        "kick-unknown-key",
        "a kick file with an unknown key",
        "trajectory",
        lambda ws: _edit(ws.kick, "[initial]", "[initial]\nsped_mps = 3.0"),
        2,
        ("kick.toml",),
        "unknown key 'sped_mps'",
        needs_products=True,
    ),
    Case(
        "kick-out-of-range",
        "speed_mps = 500",
        "trajectory",
        lambda ws: _sub(ws.kick, r"^speed_mps = .*$", "speed_mps = 500.0", flags=re.M),
        2,
        ("kick.toml",),
        "outside",
        needs_products=True,
    ),
    Case(
        "kick-nan",
        "pitch_deg = nan",
        "trajectory",
        lambda ws: _sub(ws.kick, r"^pitch_deg = .*$", "pitch_deg = nan", flags=re.M),
        2,
        ("kick.toml",),
        "finite",
        needs_products=True,
    ),
    Case(
        "kick-never-lands",
        "max_time_s shorter than the flight",
        "trajectory",
        lambda ws: _edit(ws.kick, "[sweep]", "[simulation]\nmax_time_s = 1.0\n\n[sweep]"),
        2,
        ("kick.toml",),
        "land",
        needs_products=True,
    ),
    Case(
        "kick-sweep-text",
        "a sweep spin that is a word",
        "trajectory",
        lambda ws: _edit(ws.kick, "spins_rev_s = [0.25, 2.0]", 'spins_rev_s = ["slow"]'),
        2,
        ("kick.toml",),
        "sweep",
        needs_products=True,
    ),
    Case("table-nan", "a coefficient table with a NaN point", "trajectory", _nan_table, 2, ("coefficients.nc",), "NaN", needs_products=True),
    Case("table-no-cy", "a coefficient table without CY", "trajectory", _drop_table_variable, 2, ("coefficients.nc",), "CY", needs_products=True),
    Case(
        "table-garbage",
        "a coefficient table of random bytes",
        "trajectory",
        lambda ws: _garbage(ws.extra["table"]),
        2,
        ("coefficients.nc",),
        "NetCDF",
        needs_products=True,
    ),
    Case(
        "table-non-monotonic",
        "a coefficient table whose sigma is not ascending",
        "trajectory",
        _shuffle_sigma,
        2,
        ("coefficients.nc",),
        "ascending",
        needs_products=True,
    ),
    Case("table-missing", "no coefficient table", "trajectory", lambda ws: ws.extra["table"].unlink(), 2, ("coefficients.nc",), "missing", needs_products=True),
]


def _clip(path: Path) -> None:
    with h5py.File(path, "r+") as handle:
        counts = handle["counts"][...]
        counts[1500, 2] = 32767
        handle["counts"][...] = counts


def _make_folder(path: Path) -> None:
    path.unlink()
    path.mkdir()
    (path / "inside.txt").write_text("a folder where a file should be\n")


def _sub(path: Path, pattern: str, new: str, flags=0) -> None:
    text = path.read_text()
    changed, n = re.subn(pattern, new, text, count=1, flags=flags)
    assert n == 1, f"{pattern!r} not in {path}"
    path.write_text(changed)


def _argv(case: Case, ws: Workspace):
    if case.command == "trajectory":
        return ["trajectory", "--tables", ws.extra["table"], "--kick", ws.kick, "--out", ws.out, "--sweep"]
    return [case.command, "--raw", ws.raw, "--out", ws.out, *(["--no-plots"] if case.command in ("tables", "calibrate") else [])]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, workspace: Workspace, tiny_products, capfd):
    ws = workspace
    if case.needs_products or case.command == "trajectory":
        shutil.copytree(tiny_products, ws.out)
    ws.extra["table"] = ws.out / "tables" / "coefficients.nc"
    case.damage(ws)
    before = tree_hash(ws.raw)
    outcome = run_cli(_argv(case, ws), capfd)
    record(case.id, case.what, case.command, outcome, ws)

    assert "Traceback" not in outcome.stderr + outcome.stdout
    assert outcome.status == case.status, outcome.stderr
    if case.lines is not None:
        assert len(outcome.lines) == case.lines, outcome.lines
    for name in case.names:
        assert name in outcome.stderr, (name, outcome.stderr)
    if case.reason:
        assert re.search(case.reason, outcome.stderr), outcome.stderr
    for line in outcome.lines:  # every line names an input of this case
        assert str(ws.root) in line, line
    assert tree_hash(ws.raw) == before, "raw data was written to"
    assert not temporaries(ws.out), temporaries(ws.out)
    if case.check is not None:
        case.check(ws)
