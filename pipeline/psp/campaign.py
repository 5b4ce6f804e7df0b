"""One PSP condition as one job: read its stacks, reduce, build its product.

A job names its folder and carries everything shared by the campaign (camera, markers,
paint calibration), so a local process or a dask worker can run it alone; the product is
returned to the caller, which writes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..config import PspParameters
from ..errors import RawDataError
from ..io.campaign import read_campaign
from ..io.psp import mean_stack, read_condition_meta, read_markers, read_paint_calibration
from ..provenance import cf_global_attrs, input_hashes, provenance_attrs
from .calibration import CalibrationFitError, PaintCalibration, fit_paint_calibration
from .geometry import Pose
from .products import condition_dataset
from .reduce import ConditionError, ConditionInputs, reduce_condition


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


@dataclass(frozen=True)
class ConditionOutcome:
    """The condition's product Dataset, or the one line saying why there is none."""

    folder: Path
    dataset: xr.Dataset | None = None
    failure: str | None = None


@dataclass(frozen=True)
class PspCampaign:
    """What every condition of a campaign shares: camera, model, markers, paint."""

    raw_dir: Path
    shape: tuple[int, int]
    camera_matrix: np.ndarray
    distortion: np.ndarray
    markers: object
    semi_axes_m: np.ndarray
    calibration: PaintCalibration
    chamber: tuple  # (t_k, p_pa, intensity): the paint calibration's data
    parameters: PspParameters
    shared_inputs: tuple[Path, ...]

    def job(self, folder) -> ConditionJob:
        """The job of one condition folder."""
        return ConditionJob(Path(folder), self)


@dataclass(frozen=True)
class ConditionJob:
    """A condition folder and what the campaign's conditions share."""

    folder: Path
    campaign: PspCampaign


def prepare_psp_campaign(raw_dir, parameters: PspParameters = PspParameters()) -> PspCampaign:
    """Read and check what the conditions share; fit the paint calibration.

    Raises
    ------
    RawDataError
        No ``[psp]`` section, too few markers, or a paint calibration that cannot be fitted.
    """
    raw_dir = Path(raw_dir)
    campaign = read_campaign(raw_dir)
    if campaign.psp is None:
        raise RawDataError(raw_dir / "campaign.toml", "no [psp] section: this campaign has no PSP data")
    cam = campaign.psp.camera
    scale = campaign.psp.model_scale
    semi_axes = np.array([campaign.model.length_m / 2, campaign.model.diameter_m / 2, campaign.model.diameter_m / 2]) * scale
    _, markers = read_markers(raw_dir)
    if len(markers) < parameters.min_markers:
        # A campaign-level problem: no condition could find a pose, so say it once.
        raise RawDataError(raw_dir / "psp" / "markers.csv", f"holds {len(markers)} markers; a camera pose needs at least {parameters.min_markers}")
    t_k, p_pa, intensity, cal_path = read_paint_calibration(raw_dir)
    try:
        calibration = fit_paint_calibration(
            t_k,
            p_pa,
            intensity,
            p_ref_pa=campaign.psp.reference_pressure_pa,
            t_ref_k=campaign.psp.reference_temperature_k,
            degree=parameters.calibration_degree,
        )
    except CalibrationFitError as exc:
        raise RawDataError(cal_path, f"cannot be fitted: {exc}") from None
    return PspCampaign(
        raw_dir,
        (cam.height_px, cam.width_px),
        cam.matrix(),
        np.array(cam.distortion, dtype=float),
        markers,
        semi_axes,
        calibration,
        (t_k, p_pa, intensity),
        parameters,
        (raw_dir / "campaign.toml", raw_dir / "psp" / "markers.csv", cal_path),
    )


def reduce_condition_job(job: ConditionJob) -> ConditionOutcome:
    """Read, reduce and describe one condition; a bad condition gives its one line."""
    shared = job.campaign
    try:
        meta = read_condition_meta(job.folder)
        inputs = _condition_inputs(meta, shared.shape)
        result = reduce_condition(inputs, shared.camera_matrix, shared.distortion, shared.markers, shared.semi_axes_m, shared.calibration, shared.parameters)
    except (RawDataError, ConditionError) as exc:
        # A raw-data error names its file (inside the condition's folder); a reduction
        # failure is the condition's as a whole.
        return ConditionOutcome(job.folder, failure=str(exc) if isinstance(exc, RawDataError) else f"{job.folder}: {exc}")
    ds = condition_dataset(
        result,
        condition_id=meta.id,
        alpha_deg=meta.alpha_deg,
        sigma_deg=meta.sigma_deg,
        surface=meta.surface,
        tap_names=[t.name for t in meta.taps],
        taps_xy_px=inputs.taps_xy_px,
        taps_p_pa=inputs.taps_p_pa,
        calibration=shared.calibration,
        semi_axes_m=shared.semi_axes_m,
    )
    hashes = input_hashes([*shared.shared_inputs, job.folder / "meta.toml", *meta.files], shared.raw_dir)
    ds.attrs.update(
        {
            **cf_global_attrs(
                f"Pressure coefficient from PSP, condition {meta.id} (alpha {meta.alpha_deg:g} deg, sigma {meta.sigma_deg:g} deg, {meta.surface})",
                "pressure-sensitive paint, ratio of registered wind-off and wind-on images, Stern-Volmer with A(T), B(T)",
                "raw-format.md, interfaces.md of the rugby-tunnel pipeline; the paper's Sect. 3",
            ),
            **provenance_attrs("psp", hashes, shared.parameters.as_dict()),
        }
    )
    return ConditionOutcome(job.folder, dataset=ds)
