"""The PSP stage: ``raw/psp`` -> ``processed/psp/<condition>.nc`` (+ QA figures)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config import PspParameters
from ..errors import RawDataError
from ..io.campaign import read_campaign
from ..io.figures import save_figure
from ..io.netcdf import write_dataset_atomic
from ..io.run_cache import cache_key, file_identity
from ..io.psp import find_conditions, mean_stack, read_condition_meta, read_markers, read_paint_calibration
from ..provenance import cf_global_attrs, input_hashes, provenance_attrs
from ..psp.calibration import CalibrationFitError, fit_paint_calibration
from ..psp.geometry import Pose
from ..psp.products import condition_dataset
from ..psp.reduce import ConditionError, ConditionInputs, reduce_condition
from .report import StageReport


def _condition_inputs(meta, shape):
    dark = mean_stack(meta.frames["dark"], shape=shape).mean if meta.frames["dark"] else np.zeros(shape)
    off = mean_stack(meta.frames["off"], shape=shape)
    on = mean_stack(meta.frames["on"], shape=shape)
    xy = np.array([[t.x_px, t.y_px] for t in meta.taps]).reshape(-1, 2)
    h, w = shape
    outside = [t.name for t in meta.taps if not (0 <= t.x_px < w and 0 <= t.y_px < h)]
    if outside:
        raise RawDataError(meta.folder / "meta.toml", f"taps outside the {w}x{h} image: {', '.join(outside)}")
    return ConditionInputs(
        dark=dark,
        off=off.mean,
        on=on.mean,
        off_max=off.maximum,
        on_max=on.maximum,
        nominal_pose=Pose(np.array(meta.rvec), np.array(meta.tvec_m)) if meta.rvec is not None else None,
        p_static_pa=meta.p_static_pa,
        q_pa=meta.q_pa,
        p_wind_off_pa=meta.p_wind_off_pa,
        t_wind_off_k=meta.t_surface_wind_off_k,
        t_wind_on_k=meta.t_surface_wind_on_k,
        taps_xy_px=xy,
        taps_p_pa=np.array([t.p_pa for t in meta.taps]),
        flat=mean_stack(meta.frames["flat"], shape=shape).mean if meta.frames["flat"] else None,
    )


def _condition_key(folder: Path, shared_inputs, parameters: PspParameters) -> str:
    files = sorted(p for p in [*shared_inputs, *folder.rglob("*")] if p.is_file())
    return cache_key("psp", parameters.as_dict(), [(str(p.parent), file_identity(p)) for p in files])


def run_psp(raw_dir, out_dir, *, parameters: PspParameters = PspParameters(), plots: bool = True, conditions=None, cache=None) -> StageReport:
    """Reduce every PSP condition of a campaign (or the ``conditions`` folders given); a bad
    condition is reported and skipped. With a ``cache`` (:class:`~pipeline.io.run_cache.RunCache`)
    a condition whose files are unchanged is not reduced again."""
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    report = StageReport("psp")
    campaign = read_campaign(raw_dir)
    if campaign.psp is None:
        raise RawDataError(raw_dir / "campaign.toml", "no [psp] section: this campaign has no PSP data")
    cam = campaign.psp.camera
    camera_matrix, distortion = cam.matrix(), np.array(cam.distortion, dtype=float)
    scale = campaign.psp.model_scale
    semi_axes = np.array([campaign.model.length_m / 2, campaign.model.diameter_m / 2, campaign.model.diameter_m / 2]) * scale
    _, markers = read_markers(raw_dir)
    if len(markers) < parameters.min_markers:
        # A campaign-level problem: no condition could find a pose, so say it once.
        raise RawDataError(raw_dir / "psp" / "markers.csv", f"holds {len(markers)} markers; a camera pose needs at least {parameters.min_markers}")
    t_k, p_pa, intensity, cal_path = read_paint_calibration(raw_dir)
    try:
        calibration = fit_paint_calibration(
            t_k, p_pa, intensity,
            p_ref_pa=campaign.psp.reference_pressure_pa,
            t_ref_k=campaign.psp.reference_temperature_k,
            degree=parameters.calibration_degree,
        )
    except CalibrationFitError as exc:
        raise RawDataError(cal_path, f"cannot be fitted: {exc}") from None
    report.figures["paint_calibration_residual_rms"] = round(calibration.residual_rms, 6)
    folders = find_conditions(raw_dir) if conditions is None else sorted(Path(c) for c in conditions)
    if not folders:
        raise RawDataError(raw_dir / "psp" / "conditions", "no PSP condition folders")
    shared_inputs = [raw_dir / "campaign.toml", raw_dir / "psp" / "markers.csv", cal_path]
    datasets = {}
    for folder in tqdm(folders, disable=None, file=sys.stderr, leave=False, desc="PSP conditions", unit="condition"):
        key = _condition_key(folder, shared_inputs, parameters) if cache is not None else None
        cached = cache.get(key) if cache is not None else None
        if cached is not None:
            report.products.append(write_dataset_atomic(cached, out_dir / "psp" / f"{folder.name}.nc"))
            datasets[folder.name] = cached
            continue
        try:
            meta = read_condition_meta(folder)
            inputs = _condition_inputs(meta, (cam.height_px, cam.width_px))
            result = reduce_condition(inputs, camera_matrix, distortion, markers, semi_axes, calibration, parameters)
        except (RawDataError, ConditionError) as exc:
            # A raw-data error names its file (inside the condition's folder); a reduction
            # failure is the condition's as a whole.
            report.fail(str(exc) if isinstance(exc, RawDataError) else f"{folder}: {exc}")
            continue
        ds = condition_dataset(
            result,
            condition_id=meta.id,
            alpha_deg=meta.alpha_deg,
            sigma_deg=meta.sigma_deg,
            surface=meta.surface,
            tap_names=[t.name for t in meta.taps],
            taps_xy_px=inputs.taps_xy_px,
            taps_p_pa=inputs.taps_p_pa,
            calibration=calibration,
            semi_axes_m=semi_axes,
        )
        hashes = input_hashes(shared_inputs + [folder / "meta.toml"] + meta.files, raw_dir)
        ds.attrs.update(
            {
                **cf_global_attrs(
                    f"Pressure coefficient from PSP, condition {meta.id} (alpha {meta.alpha_deg:g} deg, sigma {meta.sigma_deg:g} deg, {meta.surface})",
                    "pressure-sensitive paint, ratio of registered wind-off and wind-on images, Stern-Volmer with A(T), B(T)",
                    "raw-format.md, interfaces.md of the rugby-tunnel pipeline; the paper's Sect. 3",
                ),
                **provenance_attrs("psp", hashes, parameters.as_dict()),
            }
        )
        report.products.append(write_dataset_atomic(ds, out_dir / "psp" / f"{meta.id}.nc"))
        datasets[meta.id] = ds
        if cache is not None:
            cache.put(key, ds)
    report.figures["conditions_processed"] = len(datasets)
    report.figures["conditions_failed"] = len(folders) - len(datasets)
    if datasets:
        report.figures["registration_rms_px_max"] = round(max(d.attrs["registration_rms_px"] for d in datasets.values()), 3)
        report.figures["tap_rms_after_pa_max"] = round(max(d.attrs["tap_residual_rms_after_pa"] for d in datasets.values()), 1)
    if plots and datasets:
        from ..qa import psp as figs

        qa = out_dir / "qa"
        condition_hashes = {}
        for ds in datasets.values():
            condition_hashes.update(json.loads(ds.attrs["input_sha256"]))
        prov = provenance_attrs("psp", condition_hashes, parameters.as_dict())
        for name, fig in figs.psp_figures(datasets, calibration, (t_k, p_pa, intensity)).items():
            report.products.append(save_figure(fig, qa / f"{name}.png", provenance=prov))
    return report
