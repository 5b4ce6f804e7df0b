"""The balance stage: ``raw/balance`` -> ``processed/balance/runs.nc`` and
``processed/tables/coefficients.nc`` (+ QA figures). A thin runner: the campaign logic is
:mod:`pipeline.balance.campaign`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..balance.campaign import loadings_path, reduce_balance_campaign, resolve_calibration
from ..balance.reduce import FLAG_REJECTED, FLAG_ZERO_EXTRAPOLATED
from ..balance.uncertainty import parameter_modes
from ..config import ReductionParameters
from ..io import read_calibration, read_campaign
from ..io.figures import save_figure
from ..io.netcdf import write_dataset_atomic
from ..provenance import cf_global_attrs, input_hashes, provenance_attrs
from ..tables import build_coefficient_table
from .report import StageReport


@dataclass(frozen=True)
class TablesResult:
    """The balance stage in memory: the two products and what went wrong."""

    runs: xr.Dataset
    table: xr.Dataset
    failures: tuple[str, ...]
    provenance: dict


def reduce_tables(raw_dir, *, parameters: ReductionParameters = ReductionParameters(), workers=None, scheduler=None, logs=None, cache=None) -> TablesResult:
    """Reduce a campaign's balance logs to ``runs.nc`` and ``coefficients.nc`` in memory.

    The function behind both ``tables`` and :func:`pipeline.reduce_balance`.
    """
    raw_dir = Path(raw_dir)
    campaign = read_campaign(raw_dir)
    given = read_calibration(raw_dir)
    resolved = resolve_calibration(raw_dir, given)
    calibration = resolved.used
    fitted = resolved.fit is not None
    reduction = reduce_balance_campaign(
        raw_dir, campaign, calibration, parameters, workers=workers, scheduler=scheduler, logs=logs, cache=cache, calibration_sensitivity=fitted
    )
    runs, planned = reduction.runs, reduction.planned_attitudes_deg
    schedule = loadings_path(raw_dir, given)
    inputs = [raw_dir / "campaign.toml", raw_dir / "balance" / "calibration.toml", *reduction.log_paths]
    if given.form == "fit":
        inputs.append(schedule)
    hashes = input_hashes(inputs, raw_dir)
    params = parameters.as_dict()
    model = campaign.model
    prov = provenance_attrs("tables", hashes, params)
    runs.attrs.update(
        {
            **cf_global_attrs(
                f"Balance runs of campaign '{campaign.name}': aerodynamic loads and coefficients",
                f"six-component strut balance, AIAA R-091 calibration ({given.form} form)",
                "conventions.md, raw-format.md, interfaces.md of the rugby-tunnel pipeline",
            ),
            "comment": "loads are wind-on minus wind-off at the same attitude, on the ball, tunnel axes, moments about the ball centre",
            "reference_area_m2": model.reference_area_m2,
            "reference_length_m": model.reference_length_m,
            "diameter_m": model.diameter_m,
            **prov,
        }
    )
    table = build_coefficient_table(
        runs,
        reference_area_m2=model.reference_area_m2,
        reference_length_m=model.reference_length_m,
        diameter_m=model.diameter_m,
        decimals=parameters.attitude_decimals,
        planned_attitudes_deg=planned,
        calibration_modes=None
        if resolved.fit is None or reduction.calibration_sensitivity is None
        else reduction.calibration_sensitivity @ parameter_modes([b.covariance for b in resolved.fit.bridges]),
    )
    table.attrs.update(
        {
            **cf_global_attrs(
                f"Aerodynamic coefficients of the rugby ball against alpha and sigma, campaign '{campaign.name}'",
                "wind-tunnel balance measurements reduced by rugby-tunnel-pipeline",
                "conventions.md of the rugby-tunnel pipeline; the paper's Eqs. 10-13",
            ),
            "comment": "grid points with no valid run are NaN (never filled)",
            **prov,
        }
    )
    return TablesResult(runs, table, tuple(reduction.failures), prov)


def run_tables(
    raw_dir, out_dir, *, parameters: ReductionParameters = ReductionParameters(), plots: bool = True, workers=None, scheduler=None, logs=None, cache=None
) -> StageReport:
    """Run the balance stage on a campaign folder and write its products."""
    out_dir = Path(out_dir)
    report = StageReport("tables")
    result = reduce_tables(raw_dir, parameters=parameters, workers=workers, scheduler=scheduler, logs=logs, cache=cache)
    for line in result.failures:
        report.fail(line)
    runs, table = result.runs, result.table
    report.products.append(write_dataset_atomic(runs, out_dir / "balance" / "runs.nc"))
    report.products.append(write_dataset_atomic(table, out_dir / "tables" / "coefficients.nc"))
    valid = int(np.count_nonzero((runs["flags"].values & FLAG_REJECTED) == 0))
    report.figures.update(
        {
            "wind_on_runs": int(runs.sizes["run"]),
            "runs_reduced": valid,
            "runs_rejected": int(runs.sizes["run"]) - valid,
            "table_shape": tuple(int(v) for v in table["CD"].shape),
            "table_nan_points": int(np.isnan(table["CD"].values).sum()),
            "runs_zero_extrapolated": int(np.count_nonzero(runs["flags"].values & FLAG_ZERO_EXTRAPOLATED)),
        }
    )
    if plots:
        from ..qa.balance import balance_figures

        for name, figure in balance_figures(runs, table).items():
            report.products.append(save_figure(figure, out_dir / "qa" / f"{name}.png", provenance=result.provenance))
    return report
