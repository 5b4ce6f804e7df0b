"""Dispersion figures: landing points on the pitch, hang times, lateral spread against spin."""

from __future__ import annotations

import math
import warnings

import numpy as np
import xarray as xr

from .figure import subplots

#: The pitch drawn (World Rugby's largest field of play, conventions.md's field axes): goal
#: lines at X_E = 0 and 100 m, touch lines at Y_E = 0 and 70 m.
PITCH_LENGTH_M = 100.0
PITCH_WIDTH_M = 70.0


def _pitch(ax):
    """Touch lines, goal lines, 22 m and halfway lines (solid), 10 m lines (dashed)."""
    style = {"color": "0.35", "lw": 1.0}
    for y in (0.0, PITCH_WIDTH_M):
        ax.plot([0, PITCH_LENGTH_M], [y, y], **style)
    for x in (0.0, PITCH_LENGTH_M):
        ax.plot([x, x], [0, PITCH_WIDTH_M], **{**style, "lw": 1.6})
    for x in (22.0, PITCH_LENGTH_M - 22.0, PITCH_LENGTH_M / 2):
        ax.plot([x, x], [0, PITCH_WIDTH_M], **style)
    for x in (PITCH_LENGTH_M / 2 - 10.0, PITCH_LENGTH_M / 2 + 10.0):
        ax.plot([x, x], [0, PITCH_WIDTH_M], color="0.55", lw=0.8, ls="--")
    for x, label in ((0.0, "goal line"), (22.0, "22 m"), (50.0, "halfway"), (78.0, "22 m"), (100.0, "goal line")):
        ax.text(x, -2.0, label, ha="center", va="bottom", fontsize=7, color="0.3")


def _ellipse_xy(mean, ellipse):
    t = np.linspace(0, 2 * np.pi, 200)
    a, b, angle = ellipse["semi_major"], ellipse["semi_minor"], math.radians(ellipse["angle_deg"])
    x = a * np.cos(t) * math.cos(angle) - b * np.sin(t) * math.sin(angle)
    y = a * np.cos(t) * math.sin(angle) + b * np.sin(t) * math.cos(angle)
    return mean[0] + x, mean[1] + y


def landing_plan(ds: xr.Dataset, summary: dict):
    """Landing points and the 95 % ellipse on a plan of the pitch, and a close-up."""
    fig, axes = subplots(1, 2, figsize=(13, 5.6), gridspec_kw={"width_ratios": [1.55, 1]})
    ok = ds["status"].values == 0
    x, y = ds["landing_x_m"].values[ok], ds["landing_y_m"].values[ok]
    x0 = float(ds["landing_x_m"].values[ok].mean() - ds["range_m"].values[ok].mean())
    y0 = float(ds["landing_y_m"].values[ok].mean() - ds["lateral_deviation_m"].values[ok].mean())
    ex, ey = _ellipse_xy(summary["landing_mean_m"], summary["ellipse95_m"])
    for k, ax in enumerate(axes):
        if k == 0:
            _pitch(ax)
        ax.scatter(x, y, s=3, alpha=0.25, color="C0", lw=0, label=f"landing points ({ok.sum()} samples)")
        ax.plot(ex, ey, color="C3", lw=1.5, label="95 % ellipse")
        ax.plot(*summary["landing_mean_m"], "+", color="C3", ms=10, mew=1.5, label="mean landing point")
        ax.set_xlabel("X_E, down-field from the kicker's goal line [m]")
        ax.set_ylabel("Y_E, from the left touch line [m]")
        ax.set_aspect("equal")
        ax.invert_yaxis()  # Z_E is down: seen from above, Y_E points down the page
        ax.grid(alpha=0.2)
    axes[0].plot([x0], [y0], "k^", ms=7, label="kick point")
    axes[0].set_xlim(-5, PITCH_LENGTH_M + 5)
    axes[0].set_ylim(PITCH_WIDTH_M + 5, -5)
    axes[0].legend(fontsize=7, loc="lower right")
    e = summary["ellipse95_m"]
    axes[0].set_title(f"Kick '{summary['name']}': landing on the pitch")
    pad = 1.3 * e["semi_major"] + 0.5
    mx, my = summary["landing_mean_m"]
    axes[1].set_xlim(mx - pad, mx + pad)
    axes[1].set_ylim(my + pad, my - pad)
    share = summary["landing_variance_share"]
    axes[1].set_title(
        f"Close-up: 95 % ellipse {e['semi_major']:.2f} x {e['semi_minor']:.2f} m at {e['angle_deg']:+.0f} deg\n"
        f"variance share: kick spread {100 * share['kick_spread']:.4g} %, tables {100 * share['tables']:.2g} %",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def hang_time_histogram(ds: xr.Dataset, summary: dict):
    """Histogram of the hang time over the samples."""
    fig, ax = subplots(1, 1, figsize=(7.5, 4.5))
    ok = ds["status"].values == 0
    ax.hist(ds["hang_time_s"].values[ok], bins=40, color="C0", alpha=0.8)
    ax.axvline(summary["hang_time_mean_s"], color="C3", lw=1.5, label=f"mean {summary['hang_time_mean_s']:.3f} s (std {summary['hang_time_std_s']:.3f} s)")
    ax.axvline(4.2, color="k", ls="--", lw=1.0, label="paper Fig. 10: 4.2 s")
    ax.set_xlabel("hang time [s]")
    ax.set_ylabel("samples")
    ax.set_title(f"Hang time over {int(ok.sum())} samples of kick '{summary['name']}'")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def lateral_against_spin(ds: xr.Dataset):
    """The spread of the lateral deviation against spin rate, with and without C_Y."""
    spins = ds["spin_rate"].values
    with_cy = ds["spin_study_lateral_deviation_m"].values
    without = ds["spin_study_lateral_deviation_no_side_force_m"].values
    fig, axes = subplots(2, 1, figsize=(9, 7.5), sharex=True)
    with warnings.catch_warnings():  # a spin rate whose samples all failed is NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        for values, colour, label in ((with_cy, "C0", "seam side force (table as measured)"), (without, "C3", "C_Y set to zero")):
            lo, mid, hi = np.nanpercentile(values, [5, 50, 95], axis=1)
            axes[0].fill_between(spins, lo, hi, color=colour, alpha=0.2, label=f"5-95 %, {label}")
            axes[0].plot(spins, mid, "o-", color=colour, ms=3, label=f"median, {label}")
            axes[1].plot(spins, np.nanstd(values, axis=1), "o-", color=colour, label=label)
    axes[0].set_ylabel("lateral deviation at landing [m]")
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"The kick's spread at each spin rate ({with_cy.shape[1]} samples each)")
    axes[1].set_ylabel("std of the lateral deviation [m]")
    axes[1].set_xlabel("spin rate [rev/s]")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xscale("log")
    fig.suptitle("Lateral deviation at landing against spin rate: the kick's spread, with and without the seam side force")
    fig.tight_layout()
    return fig
