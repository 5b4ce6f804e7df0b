"""Flight figures: the paper's Fig. 10 views and the spin sweep."""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr

from .figure import new_figure, subplots


def _xyz(ds):
    p = ds["position"].values
    return p[:, 0], p[:, 1], -p[:, 2]


def side_and_top_views(flight: xr.Dataset, no_side_force: xr.Dataset | None = None):
    """Height and lateral position against down-field distance, with and without C_Y."""
    fig, axes = subplots(2, 1, figsize=(9, 7.5), sharex=True)
    x, y, h = _xyz(flight)
    axes[0].plot(x, h, color="C0", label="with seam side force")
    axes[1].plot(x, y, color="C0", label="with seam side force")
    if no_side_force is not None:
        x2, y2, h2 = _xyz(no_side_force)
        axes[0].plot(x2, h2, color="C3", ls="--", label="C_Y set to zero")
        axes[1].plot(x2, y2, color="C3", ls="--", label="C_Y set to zero")
    axes[0].set_ylabel("height -Z_E [m]")
    axes[0].set_title(f"Side view: hang time {flight.attrs['hang_time_s']:.2f} s, max height {flight.attrs['max_height_m']:.2f} m (paper: 4.2 s, 21.2 m)")
    axes[1].set_ylabel("lateral position Y_E [m]")
    axes[1].set_xlabel("down-field position X_E [m]")
    axes[1].set_title(f"Top view: lateral deviation {flight.attrs['lateral_deviation_m']:+.2f} m at landing")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def three_d_view(flight: xr.Dataset, *, every_s: float = 0.25, axis_length_m: float = 1.2):
    """The flight in 3-D with the ball's long axis drawn along the path (cf. paper Fig. 10)."""
    fig = new_figure(figsize=(8.5, 7))
    ax = fig.add_subplot(projection="3d")
    x, y, h = _xyz(flight)
    ax.plot(x, y, h, color="C0", lw=1.5)
    ax.plot(x, y, np.zeros_like(h), color="0.6", lw=0.8, ls="--", label="ground track")
    t = flight["t"].values
    q = flight["quaternion"].values
    c, xi, e, z = q.T
    axis_field = np.column_stack([c * c + xi * xi - e * e - z * z, 2 * (xi * e + c * z), 2 * (z * xi - c * e)])
    step = max(1, int(round(every_s / max(np.median(np.diff(t)), 1e-9))))
    for k in range(0, t.size, step):
        d = axis_field[k] * axis_length_m / 2
        ax.plot([x[k] - d[0], x[k] + d[0]], [y[k] - d[1], y[k] + d[1]], [h[k] + d[2], h[k] - d[2]], color="C1", lw=2)
    ax.set_xlabel("X_E down-field [m]")
    ax.set_ylabel("Y_E lateral [m]")
    ax.set_zlabel("height [m]")
    ax.set_title(f"Kick '{flight.attrs.get('title', '').split(': kick ')[-1]}' (ball axis every {every_s:g} s, enlarged)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def angles_against_time(flight: xr.Dataset):
    """Angle of attack, lace angle and side-force coefficient against time."""
    t = flight["t"].values
    fig, axes = subplots(3, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(t, flight["alpha"].values, color="C0")
    axes[0].set_ylabel("angle of attack alpha [deg]")
    axes[0].set_ylim(0, 180)
    axes[1].plot(t, flight["sigma"].values, ".", ms=2, color="C1")
    axes[1].set_ylabel("lace angle sigma [deg]")
    axes[1].set_ylim(0, 360)
    axes[2].plot(t, flight["CY"].values, color="C2")
    axes[2].axhline(0.0, color="0.6", lw=0.8)
    axes[2].set_ylabel("side force coefficient C_Y [-]")
    axes[2].set_xlabel("time since the kick [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Aerodynamic angles and the seam side force along the flight")
    fig.tight_layout()
    return fig


def spin_sweep_figure(sweep: xr.Dataset):
    """Lateral deviation against spin rate over initial roll angles: the paper's claim."""
    spins = sweep["spin_rate"].values
    lateral = sweep["lateral_deviation"].values  # (spin, roll)
    fig, axes = subplots(2, 1, figsize=(9, 7.5), sharex=True)
    for j, roll in enumerate(sweep["roll"].values):
        axes[0].plot(spins, lateral[:, j], "o-", ms=3, lw=0.8, alpha=0.7, label=f"roll {roll:g} deg" if j % 3 == 0 else None)
    axes[0].set_ylabel("lateral deviation at landing [m]")
    axes[0].set_title("Each line: one initial roll angle (where the lace starts)")
    axes[0].legend(fontsize=7, ncol=2)
    seam = sweep["seam_lateral_deviation"].values
    with warnings.catch_warnings():  # a spin whose kicks all failed is NaN (reported by the stage)
        warnings.simplefilter("ignore", RuntimeWarning)
        spread, seam_rms, seam_max = np.nanstd(lateral, axis=1), np.sqrt(np.nanmean(seam**2, axis=1)), np.nanmax(np.abs(seam), axis=1)
    axes[1].plot(spins, spread, "o-", color="C3", label="spread over roll angle (std)")
    axes[1].plot(spins, seam_rms, "s--", color="C4", label="seam side-force share (rms over roll)")
    axes[1].plot(spins, seam_max, "^:", color="C5", label="seam side-force share (max over roll)")
    axes[1].set_ylabel("lateral deviation [m]")
    axes[1].set_xlabel("spin rate [rev/s]")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xscale("log")
    fig.suptitle("Lateral deviation at landing against spin rate, over the initial roll angle")
    fig.tight_layout()
    return fig
