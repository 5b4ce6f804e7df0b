"""One PSP condition from mean images to a masked C_P map (pure numpy/OpenCV)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..config import PspParameters
from .calibration import PaintCalibration, stern_volmer_pressure
from .geometry import Pose
from .insitu import TapCorrection, fit_tap_correction
from .markers import PoseFit, find_dark_features, refine_pose
from .registration import Registration, register_wind_on, registration_residuals


class ConditionError(ValueError):
    """A condition that cannot be reduced (too few markers, poor registration, ...)."""


@dataclass(frozen=True)
class ConditionInputs:
    """What one condition's reduction needs, all as arrays and SI numbers."""

    dark: np.ndarray
    off: np.ndarray
    on: np.ndarray
    off_max: np.ndarray
    on_max: np.ndarray
    nominal_pose: Pose
    p_static_pa: float
    q_pa: float
    p_wind_off_pa: float
    t_wind_off_k: float
    t_wind_on_k: float
    taps_xy_px: np.ndarray
    taps_p_pa: np.ndarray


@dataclass(frozen=True)
class ConditionResult:
    cp: np.ndarray
    mask: np.ndarray
    pressure_pa: np.ndarray
    ratio: np.ndarray
    off_fit: PoseFit
    on_fit: PoseFit
    registration: Registration
    registration_residual_px: np.ndarray
    registration_rms_px: float
    taps: TapCorrection
    mask_counts: dict


def reduce_condition(inputs: ConditionInputs, camera_matrix, distortion, markers_b, semi_axes_m, calibration: PaintCalibration, parameters: PspParameters) -> ConditionResult:
    """Dark subtraction, markers, poses, 3-D registration, ratio, pressure, taps, mask."""
    off = inputs.off - inputs.dark
    on = inputs.on - inputs.dark
    lo, hi = parameters.marker_area_px
    features_off = find_dark_features(off, min_area_px=lo, max_area_px=hi)
    features_on = find_dark_features(on, min_area_px=lo, max_area_px=hi)
    try:
        off_fit = refine_pose(features_off.centroids, markers_b, inputs.nominal_pose, camera_matrix, distortion, semi_axes_m, min_markers=parameters.min_markers)
        on_fit = refine_pose(features_on.centroids, markers_b, off_fit.pose, camera_matrix, distortion, semi_axes_m, search_px=10.0, min_markers=parameters.min_markers)
    except ValueError as exc:
        raise ConditionError(str(exc)) from None
    common, i_off, i_on = np.intersect1d(off_fit.marker_ids, on_fit.marker_ids, return_indices=True)
    if common.size < parameters.min_markers:
        raise ConditionError(f"only {common.size} markers seen in both wind-off and wind-on images")
    residual = registration_residuals(on_fit.detected_px[i_on], off_fit.detected_px[i_off], on_fit.pose, off_fit.pose, camera_matrix, distortion, semi_axes_m)
    rms = float(np.sqrt(np.nanmean(np.sum(residual**2, axis=1))))
    if not rms <= parameters.registration_limit_px:
        raise ConditionError(f"registration RMS {rms:.2f} px exceeds the limit of {parameters.registration_limit_px:g} px")
    reg = register_wind_on(on, off_fit.pose, on_fit.pose, camera_matrix, distortion, semi_axes_m)

    model = np.isfinite(reg.body_points[..., 0])
    oblique = model & ~(reg.cos_view >= parameters.min_cos_view)
    # Unpainted features of either image, carried into the wind-off frame for the wind-on ones.
    dark_on = cv2.remap(features_on.dark_mask.astype(np.float32), *_maps(reg), cv2.INTER_NEAREST, borderValue=0) > 0.5
    dark = model & (features_off.dark_mask | dark_on)
    taps = np.zeros_like(model)
    h, w = model.shape
    yy, xx = np.ogrid[:h, :w]
    for x, y in inputs.taps_xy_px:
        taps |= (xx - x) ** 2 + (yy - y) ** 2 <= 2.5**2
    saturated = model & ((inputs.off_max >= parameters.saturation_counts) | (_remap(inputs.on_max, reg) >= parameters.saturation_counts))
    level = np.median(off[model & ~dark]) if np.any(model & ~dark) else 0.0
    dim = model & ((off < parameters.dark_fraction * level) | ~(reg.registered > parameters.dark_fraction * level))
    valid = model & ~oblique & ~dark & ~taps & ~saturated & ~dim

    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(valid, off / reg.registered, np.nan)
    pressure = stern_volmer_pressure(
        ratio, calibration, p_wind_off_pa=inputs.p_wind_off_pa, t_wind_off_k=inputs.t_wind_off_k, t_wind_on_k=inputs.t_wind_on_k
    )
    tap_fit = fit_tap_correction(pressure, valid, inputs.taps_xy_px, inputs.taps_p_pa, q_pa=inputs.q_pa)
    pressure = np.where(valid, tap_fit.apply(pressure), np.nan)
    cp = (pressure - inputs.p_static_pa) / inputs.q_pa
    counts = {
        "model": int(model.sum()),
        "valid": int(valid.sum()),
        "oblique": int(oblique.sum()),
        "unpainted": int(dark.sum()),
        "taps": int((taps & model).sum()),
        "saturated": int(saturated.sum()),
        "dim": int(dim.sum()),
    }
    return ConditionResult(cp, valid, pressure, ratio, off_fit, on_fit, reg, residual, rms, tap_fit, counts)


def _maps(reg: Registration):
    h, w = reg.registered.shape
    yy, xx = np.mgrid[0:h, 0:w]
    d = np.nan_to_num(reg.displacement_px, nan=-1e6)
    return (xx + d[..., 0]).astype(np.float32), (yy + d[..., 1]).astype(np.float32)


def _remap(image, reg: Registration):
    return cv2.remap(np.asarray(image, dtype=np.float32), *_maps(reg), cv2.INTER_NEAREST, borderValue=0)
