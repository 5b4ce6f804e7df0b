"""The trajectory stage: a table and a kick file -> ``trajectory/<name>.nc`` and ``.json``."""

from __future__ import annotations

import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np
import xarray as xr
from tqdm import tqdm

from ..config import KickConfig
from ..errors import ConfigError, ProductError
from ..io.figures import save_figure
from ..io.kick import read_kick, read_kick_table
from ..io.netcdf import read_dataset, write_dataset_atomic
from ..io.text import write_json_atomic, write_text_atomic
from ..provenance import cf_global_attrs, file_sha256, provenance_attrs, provenance_document
from ..tables import validate_coefficient_table
from ..trajectory.aerodynamics import CoefficientLookup
from ..trajectory.flight import FlightError, flight_dataset, flight_summary, simulate_flight
from ..trajectory.products import failure_lines, fly_kick_table, spin_sweep
from .report import StageReport


def load_lookup(path, *, side_force=True) -> tuple[CoefficientLookup, xr.Dataset]:
    """Read a coefficient table and turn it into the flight's lookup, or say why not."""
    path = Path(path)
    table = read_dataset(path)
    return flight_lookup(table, path, side_force=side_force), table


def flight_lookup(table: xr.Dataset, path, *, side_force=True) -> CoefficientLookup:
    """The flight's lookup of a coefficient table, or a one-line ``ProductError`` naming
    ``path`` (the table's file, or what stands for it) when a flight cannot use it."""
    problems = validate_coefficient_table(table)
    if problems:
        raise ProductError(path, "; ".join(problems))
    alpha = table["alpha"].values
    if alpha[0] != 0.0 or alpha[-1] != 90.0:
        raise ProductError(path, f"alpha spans {alpha[0]:g} to {alpha[-1]:g} deg; a flight needs 0 to 90")
    for name in ("CD", "CL", "CY", "CM"):
        missing = int(np.count_nonzero(~np.isfinite(table[name].values)))
        if missing:
            raise ProductError(path, f"{name} has {missing} missing (NaN) grid points; a flight needs a complete table")
    return CoefficientLookup.from_table(table, side_force=side_force)


def _flight_product(kick, lookup, hashes, label, kick_path):
    try:
        result = simulate_flight(kick, lookup)
    except FlightError as exc:
        raise ConfigError(kick_path, str(exc)) from None
    ds = flight_dataset(result, lookup)
    ds.attrs.update(provenance_attrs("trajectory", hashes, {"kick": dataclasses.asdict(kick), "variant": label}))
    return result, ds


def _progress(label):
    return lambda it, total=None: tqdm(it, total=total, disable=None, file=sys.stderr, leave=False, desc=label)


def run_trajectory(tables, kick_path, out_dir, *, plots=False, sweep=False, workers=None, scheduler=None) -> StageReport:
    """Simulate one kick from a table; optionally the plots and the spin sweep."""
    out_dir = Path(out_dir)
    report = StageReport("trajectory")
    kick = read_kick(kick_path)
    lookup, table = load_lookup(tables)
    no_cy_lookup = CoefficientLookup.from_table(table, side_force=False)
    hashes = {"tables": file_sha256(tables), "kick": file_sha256(kick_path)}
    result, ds = _flight_product(kick, lookup, hashes, "tables as measured", kick_path)
    folder = out_dir / "trajectory"
    report.products.append(write_dataset_atomic(ds, folder / f"{kick.name}.nc"))
    summary = flight_summary(result)
    prov = provenance_attrs("trajectory", hashes, {"kick": dataclasses.asdict(kick)})
    summary["provenance"] = provenance_document(prov)
    report.products.append(write_json_atomic(summary, folder / f"{kick.name}.json"))
    report.figures.update(
        {"hang_time_s": summary["hang_time_s"], "max_height_m": summary["max_height_m"], "lateral_deviation_m": summary["lateral_deviation_m"]}
    )
    if plots:
        from ..qa import trajectory as figs

        _, no_cy = _flight_product(kick, no_cy_lookup, hashes, "C_Y set to zero", kick_path)
        qa = out_dir / "qa"
        for suffix, fig in (
            ("views", figs.side_and_top_views(ds, no_cy)),
            ("3d", figs.three_d_view(ds)),
            ("angles", figs.angles_against_time(ds)),
        ):
            report.products.append(save_figure(fig, qa / f"trajectory_{kick.name}_{suffix}.png", provenance=prov))
    if sweep:
        sweep_ds, sweep_failures = spin_sweep(kick, lookup, workers=workers, scheduler=scheduler, progress=_progress("spin sweep"))
        for line in sweep_failures:
            report.fail(f"{kick_path}: {line}")
        sweep_ds.attrs.update(
            {
                **cf_global_attrs(
                    f"Spin-rate and roll-angle sweep about kick '{kick.name}'",
                    "six-degree-of-freedom flights from the alpha-sigma table",
                    "paper Sect. 5: slowly spinning kicks fluctuate from side to side",
                ),
                **provenance_attrs("trajectory", hashes, {"spins_rev_s": list(kick.sweep.spins_rev_s), "rolls_deg": list(kick.sweep.rolls_deg)}),
            }
        )
        report.products.append(write_dataset_atomic(sweep_ds, folder / "spin_sweep.nc"))
        report.products.append(_write_sweep_csv(sweep_ds, folder / "spin_sweep.csv"))
        if plots:
            from ..qa.trajectory import spin_sweep_figure

            report.products.append(save_figure(spin_sweep_figure(sweep_ds), out_dir / "qa" / "trajectory_spin_sweep.png", provenance=prov))
    return report


def run_kick_table(tables, kicks_path, out_dir, *, defaults: KickConfig | None = None, workers=None, scheduler=None) -> StageReport:
    """Fly every row of a ``--kicks`` table: ``trajectory/<csv stem>.nc`` (interfaces.md).

    Parameters
    ----------
    tables : path
        The coefficient table.
    kicks_path : path
        CSV, one row per kick; a missing column takes the value of ``defaults``.
    defaults : KickConfig, optional, keyword-only
        Default the paper's Fig. 10 kick.
    """
    out_dir, kicks_path = Path(out_dir), Path(kicks_path)
    report = StageReport("trajectory")
    defaults = defaults or KickConfig()
    rows = read_kick_table(kicks_path)
    _, table = load_lookup(tables)
    ds = fly_kick_table(table, rows, defaults, workers=workers, scheduler=scheduler, progress=_progress(kicks_path.name))
    status = ds["status"].values
    for line in [*rows.problems, *failure_lines(kicks_path, rows.names, status)]:
        report.fail(line)
    hashes = {"tables": file_sha256(tables), "kicks": file_sha256(kicks_path)}
    ds.attrs.update(
        {
            **cf_global_attrs(
                f"Six-degree-of-freedom flights of the kicks of {kicks_path.name}",
                "paper Eqs. 1, 3-9, 12-17, Dormand-Prince 5(4) per kick (pipeline.trajectory.integrator)",
                "interfaces.md: Many kicks",
            ),
            **provenance_attrs("trajectory", hashes, {"defaults": dataclasses.asdict(defaults)}),
        }
    )
    report.products.append(write_dataset_atomic(ds, out_dir / "trajectory" / f"{kicks_path.stem}.nc"))
    report.figures.update({"kicks": len(rows.names), "landed": int(np.count_nonzero(status == 0))})
    return report


def _write_sweep_csv(sweep: xr.Dataset, path: Path) -> Path:
    with warnings.catch_warnings():  # rows of failed kicks are NaN (and reported)
        warnings.simplefilter("ignore", RuntimeWarning)
        return write_text_atomic(_sweep_csv_text(sweep), path)


def _sweep_csv_text(sweep: xr.Dataset) -> str:
    lateral = sweep["lateral_deviation"].values
    seam = sweep["seam_lateral_deviation"].values
    lines = ["spin_rev_s,lateral_mean_m,lateral_std_over_roll_m,lateral_min_m,lateral_max_m,seam_share_rms_m,seam_share_max_abs_m,hang_time_mean_s"]
    for k, spin in enumerate(sweep["spin_rate"].values):
        row = lateral[k]
        lines.append(
            f"{spin:g},{np.nanmean(row):.3f},{np.nanstd(row):.3f},{np.nanmin(row):.3f},{np.nanmax(row):.3f},"
            f"{np.sqrt(np.nanmean(seam[k] ** 2)):.3f},{np.nanmax(np.abs(seam[k])):.3f},"
            f"{np.nanmean(sweep['hang_time'].values[k]):.3f}"
        )
    return "\n".join(lines) + "\n"


def run_dispersion_stage(tables, kick_path, out_dir, *, samples=None, plots=True, workers=None, scheduler=None) -> StageReport:
    """The Monte Carlo of a kick: ``trajectory/<name>_dispersion.{nc,json}`` and its figures."""
    from ..trajectory.dispersion import dispersion_dataset, dispersion_summary, run_dispersion

    out_dir, kick_path = Path(out_dir), Path(kick_path)
    if samples is not None and not 2 <= samples <= 1_000_000:
        raise ConfigError(None, f"--samples {samples}: a dispersion needs 2 to 1000000 samples")
    report = StageReport("dispersion")
    kick = read_kick(kick_path)
    _, table = load_lookup(tables)
    missing = [
        f"{name}_std_error" for name in ("CD", "CL", "CY", "CM") if f"{name}_std_error" not in table or not np.isfinite(table[f"{name}_std_error"].values).all()
    ]
    if missing and kick.dispersion.table_errors:
        raise ProductError(tables, f"{', '.join(missing)} missing or not finite; the table errors cannot be drawn (or set table_errors = false)")
    result = run_dispersion(kick, table, samples=samples, workers=workers, scheduler=scheduler, progress=_progress("dispersion"))
    failed = int(np.count_nonzero(result.total.status != 0))
    if failed:
        report.fail(
            f"{kick_path}: {failed} of {result.samples} dispersion samples did not land within max_time_s = {kick.simulation.max_time_s:g} s (left out of the statistics)"
        )
    if failed == result.samples:
        raise ConfigError(kick_path, "no dispersion sample landed")
    summary = dispersion_summary(kick.name, result)
    ds = dispersion_dataset(result)
    hashes = {"tables": file_sha256(tables), "kick": file_sha256(kick_path)}
    prov = provenance_attrs("trajectory", hashes, {"kick": dataclasses.asdict(kick), "samples": result.samples})
    ds.attrs.update(
        {
            **cf_global_attrs(
                f"Monte Carlo dispersion of kick '{kick.name}': its spread and the tables' standard errors",
                "six-degree-of-freedom flights of drawn kicks on drawn tables (pipeline.trajectory.dispersion)",
                "interfaces.md: Dispersion",
            ),
            **prov,
        }
    )
    folder = out_dir / "trajectory"
    report.products.append(write_dataset_atomic(ds, folder / f"{kick.name}_dispersion.nc"))
    summary["provenance"] = provenance_document(prov)
    report.products.append(write_json_atomic(summary, folder / f"{kick.name}_dispersion.json"))
    report.figures.update(
        {
            "samples": result.samples,
            "ellipse95_semi_major_m": summary["ellipse95_m"]["semi_major"],
            "ellipse95_semi_minor_m": summary["ellipse95_m"]["semi_minor"],
            "tables_share": summary["landing_variance_share"]["tables"],
        }
    )
    if plots:
        from ..qa import dispersion as figs

        qa = out_dir / "qa"
        for suffix, fig in (("landing", figs.landing_plan(ds, summary)), ("hang_time", figs.hang_time_histogram(ds, summary))):
            report.products.append(save_figure(fig, qa / f"dispersion_{kick.name}_{suffix}.png", provenance=prov))
        if "spin_rate" in ds.coords:
            report.products.append(save_figure(figs.lateral_against_spin(ds), qa / f"dispersion_{kick.name}_spin.png", provenance=prov))
    return report
