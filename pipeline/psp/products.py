"""A reduced PSP condition -> the ``psp/<condition>.nc`` Dataset (CF attributes)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from .reduce import ConditionResult
from .surface_grid import surface_grid_cp


def condition_dataset(
    result: ConditionResult, *, condition_id, alpha_deg, sigma_deg, surface, tap_names, taps_xy_px, taps_p_pa, calibration, semi_axes_m=None
) -> xr.Dataset:
    h, w = result.cp.shape
    ds = xr.Dataset(
        coords={
            "y": ("y", np.arange(h, dtype=np.int32), {"long_name": "image row of the wind-off reference image (pixel)", "units": "1"}),
            "x": ("x", np.arange(w, dtype=np.int32), {"long_name": "image column of the wind-off reference image (pixel)", "units": "1"}),
        }
    )
    ds["cp"] = (
        ("y", "x"),
        np.where(result.mask, result.cp, np.nan).astype(np.float32),
        {"long_name": "pressure coefficient (P - p_static) / q", "units": "1"},
    )
    ds["mask"] = (
        ("y", "x"),
        result.mask.astype(np.int8),
        {
            "long_name": "valid paint (1) or masked (0): background, markers, taps, clay, silhouette edges, saturated or dark",
            "units": "1",
            "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "masked valid_paint",
        },
    )
    ds["pressure"] = (
        ("y", "x"),
        np.where(result.mask, result.pressure_pa, np.nan).astype(np.float32),
        {"long_name": "surface pressure after the in-situ tap correction", "units": "Pa"},
    )
    ds["intensity_ratio"] = (
        ("y", "x"),
        np.where(result.mask, result.ratio, np.nan).astype(np.float32),
        {"long_name": "dark-subtracted wind-off over registered wind-on intensity", "units": "1"},
    )
    if semi_axes_m is not None and np.isfinite(result.registration.body_points[..., 0]).any():
        axial, azimuth, grid = surface_grid_cp(np.where(result.mask, result.cp, np.nan), result.registration.body_points, semi_axes_m)
        ds = ds.assign_coords(
            axial=("axial", axial, {"long_name": "axial position on the model, x_b over the semi-length", "units": "1"}),
            azimuth=("azimuth", azimuth, {"long_name": "azimuth from the lace; the cross-flow stagnation line is at azimuth = sigma", "units": "degree"}),
        )
        ds["cp_surface"] = (
            ("axial", "azimuth"),
            grid.astype(np.float32),
            {"long_name": "pressure coefficient on the body-surface grid (bin mean of valid pixels)", "units": "1"},
        )
    n_taps = len(tap_names)
    ds = ds.assign_coords(tap=("tap", np.arange(n_taps, dtype=np.int32), {"long_name": "pressure tap index"}))
    ds["tap_name"] = ("tap", np.array(tap_names, dtype=object), {"long_name": "pressure tap name"})
    xy = np.asarray(taps_xy_px, dtype=float).reshape(-1, 2)
    ds["tap_x"] = ("tap", xy[:, 0], {"long_name": "tap column in the wind-off image (pixel)", "units": "1"})
    ds["tap_y"] = ("tap", xy[:, 1], {"long_name": "tap row in the wind-off image (pixel)", "units": "1"})
    ds["tap_pressure"] = ("tap", np.asarray(taps_p_pa, dtype=float), {"long_name": "pressure measured at the tap", "units": "Pa"})
    ds["tap_psp_pressure"] = ("tap", result.taps.psp_at_taps_pa, {"long_name": "PSP pressure around the tap before the in-situ correction", "units": "Pa"})
    ds["tap_residual_before"] = ("tap", result.taps.residual_before_pa, {"long_name": "tap minus PSP pressure before the in-situ correction", "units": "Pa"})
    ds["tap_residual_after"] = ("tap", result.taps.residual_after_pa, {"long_name": "tap minus PSP pressure after the in-situ correction", "units": "Pa"})
    n_markers = len(result.registration_residual_px)
    ds = ds.assign_coords(marker=("marker", np.arange(n_markers, dtype=np.int32), {"long_name": "marker seen in both images"}))
    ds["marker_index"] = ("marker", result.marker_ids.astype(np.int32), {"long_name": "row of the marker in markers.csv (from 0; -1 unknown)"})
    off_px = np.asarray(result.marker_off_px, dtype=float).reshape(-1, 2)
    ds["marker_x"] = ("marker", off_px[:, 0], {"long_name": "marker centroid column, wind-off (pixel)", "units": "1"})
    ds["marker_y"] = ("marker", off_px[:, 1], {"long_name": "marker centroid row, wind-off (pixel)", "units": "1"})
    ds["registration_residual_x"] = (
        "marker",
        result.registration_residual_px[:, 0],
        {"long_name": "registered wind-on minus wind-off marker column (pixel)", "units": "1"},
    )
    ds["registration_residual_y"] = (
        "marker",
        result.registration_residual_px[:, 1],
        {"long_name": "registered wind-on minus wind-off marker row (pixel)", "units": "1"},
    )
    disp = np.nanmedian(result.registration.displacement_px[result.mask], axis=0) if result.mask.any() else np.array([np.nan, np.nan])
    rms_after = float(np.sqrt(np.nanmean(result.taps.residual_after_pa**2))) if n_taps else np.nan
    rms_before = float(np.sqrt(np.nanmean(result.taps.residual_before_pa**2))) if n_taps else np.nan
    if result.off_fit is not None and result.on_fit is not None:
        ds.attrs.update(
            {
                "wind_off_pose_rms_px": round(result.off_fit.rms_px, 6),
                "wind_on_pose_rms_px": round(result.on_fit.rms_px, 6),
                "wind_off_rvec": [float(v) for v in result.off_fit.pose.rvec],
                "wind_off_tvec_m": [float(v) for v in result.off_fit.pose.tvec_m],
                "wind_on_rvec": [float(v) for v in result.on_fit.pose.rvec],
                "wind_on_tvec_m": [float(v) for v in result.on_fit.pose.tvec_m],
            }
        )
    ds.attrs.update(
        {
            "condition": condition_id,
            "alpha_deg": float(alpha_deg),
            "sigma_deg": float(sigma_deg),
            "surface": surface,
            "registration_rms_px": round(result.registration_rms_px, 6),
            "registration_markers": int(n_markers),
            "registration_method": result.registration_method,
            "model_motion_median_px": [round(float(v), 6) for v in disp],
            "tap_correction": result.taps.kind,
            "tap_correction_offset_pa": result.taps.offset_pa,
            "tap_correction_gain": result.taps.gain,
            "tap_residual_rms_before_pa": rms_before,
            "tap_residual_rms_after_pa": rms_after,
            "paint_A_coefficients": [float(v) for v in calibration.a_coefficients],
            "paint_B_coefficients": [float(v) for v in calibration.b_coefficients],
            "paint_calibration_residual_rms": calibration.residual_rms,
            "valid_pixels": int(result.mask.sum()),
            **{f"masked_{k}_pixels": v for k, v in result.mask_counts.items() if k not in ("valid",)},
        }
    )
    return ds
