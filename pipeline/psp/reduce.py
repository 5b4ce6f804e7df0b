"""One PSP condition from mean images to a masked C_P map (pure numpy/OpenCV)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..config import PspParameters
from .calibration import PaintCalibration, stern_volmer_pressure
from .geometry import Pose
from .insitu import TapCorrection, fit_tap_correction
from .markers import PoseFit, find_dark_features, match_markers, refine_pose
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
    nominal_pose: Pose | None
    p_static_pa: float
    q_pa: float
    p_wind_off_pa: float
    t_wind_off_k: float
    t_wind_on_k: float
    taps_xy_px: np.ndarray
    taps_p_pa: np.ndarray
    flat: np.ndarray | None = None  # mean flat-field frame (uniform illumination), dark not yet removed


@dataclass(frozen=True)
class ConditionResult:
    cp: np.ndarray
    mask: np.ndarray
    pressure_pa: np.ndarray
    ratio: np.ndarray
    off_fit: PoseFit | None
    on_fit: PoseFit | None
    registration: Registration
    registration_residual_px: np.ndarray
    registration_rms_px: float
    taps: TapCorrection
    mask_counts: dict
    marker_off_px: np.ndarray
    marker_ids: np.ndarray
    registration_method: str


@dataclass(frozen=True)
class _Registered:
    reg: Registration
    model: np.ndarray  # pixels on the model
    edge: np.ndarray  # silhouette edges (oblique views)
    residual: np.ndarray  # (m, 2) marker residuals [px]
    off_px: np.ndarray  # (m, 2) those markers in the wind-off image
    marker_ids: np.ndarray  # (m,) rows of markers.csv, -1 where unknown
    off_fit: PoseFit | None
    on_fit: PoseFit | None
    method: str


def _register_3d(off_features, on_features, on, inputs, camera_matrix, distortion, markers_b, semi_axes_m, parameters) -> _Registered:
    off_fit = refine_pose(off_features.centroids, markers_b, inputs.nominal_pose, camera_matrix, distortion, semi_axes_m, min_markers=parameters.min_markers)
    on_fit = refine_pose(
        on_features.centroids, markers_b, off_fit.pose, camera_matrix, distortion, semi_axes_m, search_px=10.0, min_markers=parameters.min_markers
    )
    common, i_off, i_on = np.intersect1d(off_fit.marker_ids, on_fit.marker_ids, return_indices=True)
    if common.size < parameters.min_markers:
        raise ConditionError(f"only {common.size} markers seen in both wind-off and wind-on images")
    off_px = off_fit.detected_px[i_off]
    residual = registration_residuals(on_fit.detected_px[i_on], off_px, on_fit.pose, off_fit.pose, camera_matrix, distortion, semi_axes_m)
    reg = register_wind_on(on, off_fit.pose, on_fit.pose, camera_matrix, distortion, semi_axes_m)
    model = np.isfinite(reg.body_points[..., 0])
    edge = model & ~(reg.cos_view >= parameters.min_cos_view)
    return _Registered(reg, model, edge, residual, off_px, common, off_fit, on_fit, "3-D through the ellipsoid and the refined poses")


def _register_2d(off_features, on_features, on, parameters) -> _Registered:
    """Without a nominal pose: a homography fitted to the markers of both images."""
    pairs, _ = match_markers(on_features.centroids, off_features.centroids, gate_px=3.0, search_px=15.0)
    if len(pairs) < max(parameters.min_markers, 4):
        raise ConditionError(f"only {len(pairs)} markers matched between wind-off and wind-on; a 2-D registration needs {max(parameters.min_markers, 4)}")
    on_px = on_features.centroids[pairs[:, 0]]
    off_px = off_features.centroids[pairs[:, 1]]
    homography, _ = cv2.findHomography(on_px, off_px, cv2.RANSAC, 1.0)
    if homography is None:
        raise ConditionError("no homography fits the markers")
    h, w = on.shape
    registered = cv2.warpPerspective(np.asarray(on, np.float32), homography, (w, h), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    yy, xx = np.mgrid[0:h, 0:w]
    grid = np.column_stack([xx.ravel(), yy.ravel()]).astype(np.float64).reshape(-1, 1, 2)
    source = cv2.perspectiveTransform(grid, np.linalg.inv(homography)).reshape(h, w, 2)
    displacement = source - np.stack([xx, yy], axis=-1)
    residual = cv2.perspectiveTransform(on_px.reshape(-1, 1, 2), homography).reshape(-1, 2) - off_px
    model = off_features.model_region
    edge = model & ~cv2.erode(model.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    nan3 = np.full((h, w, 3), np.nan)
    reg = Registration(registered.astype(np.float64), nan3, np.full((h, w), np.nan), displacement)
    return _Registered(reg, model, edge, residual, off_px, np.full(len(pairs), -1), None, None, "2-D homography fitted to the markers")


def flat_field_gain(flat):
    """Pixel response relative to the median of the lit pixels (1 where the flat is unlit)."""
    flat = np.asarray(flat, dtype=float)
    lit = flat > 0.1 * np.percentile(flat, 99.5)
    if not lit.any():
        return np.ones_like(flat)
    return np.where(lit, flat / np.median(flat[lit]), 1.0)


def reduce_condition(
    inputs: ConditionInputs, camera_matrix, distortion, markers_b, semi_axes_m, calibration: PaintCalibration, parameters: PspParameters
) -> ConditionResult:
    """Dark subtraction, markers, registration (3-D with a nominal pose, else 2-D), ratio,
    pressure, taps, mask."""
    off = inputs.off - inputs.dark
    on = inputs.on - inputs.dark
    if inputs.flat is not None:
        gain = flat_field_gain(inputs.flat - inputs.dark)
        off, on = off / gain, on / gain
    lo, hi = parameters.marker_area_px
    features_off = find_dark_features(off, min_area_px=lo, max_area_px=hi)
    features_on = find_dark_features(on, min_area_px=lo, max_area_px=hi)
    try:
        if inputs.nominal_pose is not None:
            done = _register_3d(features_off, features_on, on, inputs, camera_matrix, distortion, markers_b, semi_axes_m, parameters)
        else:
            done = _register_2d(features_off, features_on, on, parameters)
    except ValueError as exc:  # PoseError, ConditionError
        raise ConditionError(str(exc)) from None
    residual = done.residual
    rms = float(np.sqrt(np.nanmean(np.sum(residual**2, axis=1))))
    if not rms <= parameters.registration_limit_px:
        raise ConditionError(f"registration RMS {rms:.2f} px exceeds the limit of {parameters.registration_limit_px:g} px")
    reg, model, oblique = done.reg, done.model, done.edge

    # Unpainted features of either image, carried into the wind-off frame for the wind-on ones.
    maps = _maps(reg)
    dark_on = _carry(features_on.dark_mask, maps) > 0.5
    dark = model & (features_off.dark_mask | dark_on)
    taps = np.zeros_like(model)
    h, w = model.shape
    yy, xx = np.ogrid[:h, :w]
    for x, y in inputs.taps_xy_px:
        taps |= (xx - x) ** 2 + (yy - y) ** 2 <= 2.5**2
    saturated = model & ((inputs.off_max >= parameters.saturation_counts) | (_carry(inputs.on_max, maps) >= parameters.saturation_counts))
    level = np.median(off[model & ~dark]) if np.any(model & ~dark) else 0.0
    dim = model & ((off < parameters.dark_fraction * level) | ~(reg.registered > parameters.dark_fraction * level))
    valid = model & ~oblique & ~dark & ~taps & ~saturated & ~dim

    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(valid, off / reg.registered, np.nan)
    pressure = stern_volmer_pressure(ratio, calibration, p_wind_off_pa=inputs.p_wind_off_pa, t_wind_off_k=inputs.t_wind_off_k, t_wind_on_k=inputs.t_wind_on_k)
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
    return ConditionResult(
        cp, valid, pressure, ratio, done.off_fit, done.on_fit, reg, residual, rms, tap_fit, counts, done.off_px, done.marker_ids, done.method
    )


def _maps(reg: Registration):
    h, w = reg.registered.shape
    yy, xx = np.mgrid[0:h, 0:w]
    d = np.nan_to_num(reg.displacement_px, nan=-1e6)
    return (xx + d[..., 0]).astype(np.float32), (yy + d[..., 1]).astype(np.float32)


def _carry(image, maps):
    """A wind-on image (mask, maximum) carried into the wind-off frame, nearest neighbour."""
    return cv2.remap(np.asarray(image, dtype=np.float32), *maps, cv2.INTER_NEAREST, borderValue=0)
