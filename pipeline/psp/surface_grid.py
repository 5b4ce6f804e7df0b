"""C_P on a body-surface grid (axial position x azimuth), for comparing conditions."""

from __future__ import annotations

import numpy as np


def surface_grid_cp(cp, body_points_m, semi_axes_m, *, axial_bins=46, azimuth_step_deg=3.0, min_pixels=3):
    """Bin-average C_P seen in the image onto the model's surface coordinates.

    Parameters
    ----------
    cp : (h, w) ndarray
        C_P in the wind-off frame, NaN where masked.
    body_points_m : (h, w, 3) ndarray
        Body-axis surface point of each pixel (NaN off the model). [m]
    semi_axes_m : (3,) array_like
        The model's semi-axes. [m]
    axial_bins : int
        Bins of ``x_b / a`` over [-1, 1].
    azimuth_step_deg : float
        Bin width of the azimuth, measured from the lace (+z_b) in the sense that puts the
        cross-flow stagnation line at ``azimuth = sigma``; the four seams sit at 0, 90, 180
        and 270 deg. [deg]

    Returns
    -------
    axial : (n_x,) ndarray, bin centres of ``x_b / a`` [1]
    azimuth_deg : (n_phi,) ndarray, bin centres [deg]
    grid : (n_x, n_phi) ndarray, mean C_P (NaN where fewer than ``min_pixels`` pixels)
    """
    ok = np.isfinite(cp) & np.isfinite(body_points_m[..., 0])
    p = body_points_m[ok]
    values = cp[ok]
    a = float(np.asarray(semi_axes_m)[0])
    axial = np.clip(p[:, 0] / a, -1.0, 1.0 - 1e-12)
    # sigma turns about +x_b from the stagnation direction to the lace (conventions.md), so
    # measured back from the lace the stagnation line is at +sigma.
    beta = np.degrees(np.arctan2(p[:, 2], p[:, 1]))  # from +y_b about +x_b
    phi = np.mod(90.0 - beta, 360.0)
    n_phi = int(round(360.0 / azimuth_step_deg))
    ix = np.floor((axial + 1.0) / 2.0 * axial_bins).astype(int)
    jp = np.minimum(np.floor(phi / azimuth_step_deg).astype(int), n_phi - 1)
    total = np.zeros((axial_bins, n_phi))
    count = np.zeros((axial_bins, n_phi))
    np.add.at(total, (ix, jp), values)
    np.add.at(count, (ix, jp), 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        grid = np.where(count >= min_pixels, total / count, np.nan)
    axial_centres = -1.0 + (np.arange(axial_bins) + 0.5) * 2.0 / axial_bins
    azimuth_centres = (np.arange(n_phi) + 0.5) * azimuth_step_deg
    return axial_centres, azimuth_centres, grid
