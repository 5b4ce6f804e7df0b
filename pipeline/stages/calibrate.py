"""The calibrate stage: the balance calibration fitted (form "fit") or judged on the rig's
loading schedule -> ``OUT/calibration/calibration.toml``, ``calibration_fit.nc`` (+ QA)."""

from __future__ import annotations

from pathlib import Path

from ..balance.calibration_products import calibration_fit_dataset
from ..balance.campaign import loadings_path, resolve_calibration
from ..config import CalibrationFitParameters, calibration_document
from ..errors import RawDataError
from ..io import read_calibration
from ..io.figures import save_figure
from ..io.netcdf import write_dataset_atomic
from ..io.raw_writers import write_toml
from ..provenance import cf_global_attrs, input_hashes, provenance_attrs
from .report import StageReport


def run_calibrate(raw_dir, out_dir, *, parameters: CalibrationFitParameters = CalibrationFitParameters(), plots: bool = True) -> StageReport:
    """Fit or judge the campaign's balance calibration on its loading schedule."""
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    report = StageReport("calibrate")
    given = read_calibration(raw_dir)
    schedule = loadings_path(raw_dir, given)
    if given.form != "fit" and not schedule.is_file():
        raise RawDataError(schedule, f"no loading schedule: a {given.form} calibration is used as given and there is nothing to judge it on")
    resolved = resolve_calibration(raw_dir, given, parameters=parameters)
    if resolved.judged is None or resolved.loadings is None:  # the schedule exists: resolve judged it
        raise RawDataError(schedule, "the loading schedule could not be used")
    calibration_file = raw_dir / "balance" / "calibration.toml"
    hashes = input_hashes([calibration_file, schedule], raw_dir)
    prov = provenance_attrs("calibrate", hashes, parameters.as_dict())
    folder = out_dir / "calibration"
    ds = calibration_fit_dataset(resolved)
    verb = "fitted to" if resolved.fit is not None else "judged on"
    ds.attrs.update(
        {
            **cf_global_attrs(
                f"Balance calibration ({given.form} form) {verb} the loading schedule {schedule.name}",
                "six-component balance calibration rig; AIAA R-091 forward model",
                "raw-format.md, interfaces.md of the rugby-tunnel pipeline; Ulbrich and Volden on balance math-model selection (BALFIT)",
            ),
            "calibration_form": given.form,
            **prov,
        }
    )
    report.products.append(write_dataset_atomic(ds, folder / "calibration_fit.nc"))
    if resolved.fit is not None:
        document = calibration_document(resolved.used)
        document["fit"] = {**document["fit"], "source": schedule.name, "input_sha256": hashes[str(schedule.relative_to(raw_dir))]}
        report.products.append(write_toml(folder / "calibration.toml", document, inline=("misalignment_deg",)))
    judged = resolved.judged
    report.figures.update(
        {
            "form": given.form,
            "load_points": int(judged.recovered.shape[0]),
            "check_points": int(resolved.loadings.check.sum()),
            "outliers": int(judged.outlier.sum()),
            "two_sigma_check_pct_max": round(float(max(judged.two_sigma_check_pct)), 4) if resolved.loadings.check.any() else None,
            "two_sigma_fit_pct_max": round(float(max(judged.two_sigma_fit_pct)), 4),
        }
    )
    if resolved.fit is not None:
        report.figures["second_order_terms_dropped"] = int(sum((~b.kept[6:]).sum() for b in resolved.fit.bridges))
    if plots:
        from ..qa.calibration import calibration_figures

        for name, figure in calibration_figures(ds).items():
            report.products.append(save_figure(figure, out_dir / "qa" / f"{name}.png", provenance=prov))
    return report
