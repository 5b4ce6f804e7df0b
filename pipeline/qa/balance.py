"""Figures an experimenter checks before trusting a balance campaign."""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr

from ..balance.reduce import FLAG_REJECTED
from .figure import subplots


def cy_against_sigma(table: xr.Dataset):
    """C_Y against sigma, one panel per alpha (the paper's Fig. 2), with standard errors."""
    alphas = table["alpha"].values
    n = alphas.size
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = subplots(rows, cols, figsize=(3.4 * cols, 2.6 * rows + 0.6), sharex=True, sharey=True, squeeze=False)
    sigma = table["sigma"].values
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        cy = table["CY"].isel(alpha=k).values
        se = table["CY_std_error"].isel(alpha=k).values
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.errorbar(sigma, cy, yerr=se, fmt="o-", ms=3, lw=1, capsize=2, color="C0")
        ax.set_title(f"alpha = {alphas[k]:g} deg", fontsize=10)
        ax.set_xticks(np.arange(0, 361, 90))
        ax.grid(alpha=0.3)
        if k % cols == 0:
            ax.set_ylabel("side force coefficient C_Y [-]")
        if k >= n - cols:
            ax.set_xlabel("lace angle sigma [deg]")
    fig.suptitle("Side force against lace angle (cf. paper Fig. 2): ~0 at 0 deg, one cycle at 30, four at 90")
    fig.tight_layout()
    return fig


def coefficients_against_alpha(table: xr.Dataset):
    """C_D, C_L, C_M, C_Y against alpha: sigma-mean with error bars, and the sigma range."""
    alpha = table["alpha"].values
    fig, axes = subplots(2, 2, figsize=(10, 7), sharex=True)
    labels = {
        "CD": "drag coefficient C_D [-]",
        "CL": "lift coefficient C_L [-]",
        "CM": "pitching moment coefficient C_M [-]",
        "CY": "side force coefficient C_Y [-]",
    }
    for ax, name in zip(axes.flat, ("CD", "CL", "CM", "CY")):
        values = table[name].values
        se = table[f"{name}_std_error"].values
        count = np.sum(np.isfinite(values), axis=1)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():  # an alpha with no valid run yet stays NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(values, axis=1)
            mean_se = np.sqrt(np.nansum(se**2, axis=1)) / np.maximum(count, 1)
            low, high = np.nanmin(values, axis=1), np.nanmax(values, axis=1)
        ax.fill_between(alpha, low, high, color="C0", alpha=0.2, label="range over sigma")
        ax.errorbar(alpha, mean, yerr=mean_se, fmt="o-", color="C0", capsize=3, label="mean over sigma +- s.e.")
        ax.set_ylabel(labels[name])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("angle of attack alpha [deg]")
        ax.set_xticks(np.arange(0, 91, 15))
    fig.suptitle("Coefficients against angle of attack (mean over lace angle; band: spread over sigma)")
    fig.tight_layout()
    return fig


def wind_on_spectra(runs: xr.Dataset, *, diameter_m=0.19):
    """Power spectra of D, L, Y, M of one wind-on run: shedding and mount-mode peaks."""
    if "frequency" not in runs.coords:
        return None
    run_id = runs.attrs.get("spectrum_run_id", "?")
    freq = runs["frequency"].values
    sel = runs["run_id"].values == run_id
    speed = float(runs["speed"].values[sel][0]) if sel.any() else np.nan
    alpha = float(runs["alpha"].values[sel][0]) if sel.any() else np.nan
    sigma = float(runs["sigma"].values[sel][0]) if sel.any() else np.nan
    f_shed = 0.2 * speed / diameter_m
    fig, axes = subplots(2, 1, figsize=(9, 7), sharex=True)
    for name, color in zip(("D", "L", "Y"), ("C0", "C1", "C2")):
        axes[0].loglog(freq[1:], runs[f"psd_{name}"].values[1:], color=color, lw=1, label=name)
    axes[1].loglog(freq[1:], runs["psd_M"].values[1:], color="C3", lw=1, label="M")
    for ax in axes:
        if np.isfinite(f_shed):
            ax.axvline(f_shed, color="k", ls="--", lw=0.8, label=f"St 0.2 shedding ({f_shed:.1f} Hz)")
        ax.axvline(50.0, color="0.5", ls=":", lw=0.8, label="mains 50 Hz")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("force PSD [N^2/Hz]")
    axes[1].set_ylabel("moment PSD [N^2 m^2/Hz]")
    axes[1].set_xlabel("frequency [Hz]")
    fig.suptitle(f"Wind-on run {run_id} (alpha {alpha:g} deg, sigma {sigma:g} deg): shedding near St 0.2, mount mode, mains")
    fig.tight_layout()
    return fig


def zero_drift(runs: xr.Dataset):
    """The electrical zero of each bridge over the session, relative to the first no-load."""
    t0 = float(runs["zero_time"].values.min())
    hours = (runs["zero_time"].values - t0) / 3600.0
    outputs = runs["zero_output"].values
    fig, ax = subplots(figsize=(9, 4.5))
    for k, channel in enumerate(runs["channel_name"].values):
        ax.plot(hours, (outputs[:, k] - outputs[0, k]) * 1e3, "o-", label=str(channel))
    run_hours = (runs["start_time"].values - t0) / 3600.0
    ax.plot(run_hours, np.zeros_like(run_hours), "|", color="0.6", ms=8, label="wind-on runs")
    ax.set_xlabel("time since first no-load acquisition [h]")
    ax.set_ylabel("zero drift [micro-V/V]")
    ax.set_title("Electrical zero of the bridges (interpolated linearly in time between no-load acquisitions)")
    ax.grid(alpha=0.3)
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    return fig


def calibration_health(runs: xr.Dataset):
    """Calibration iterations, replaced spikes and rejections, run by run."""
    index = np.arange(runs.sizes["run"])
    rejected = (runs["flags"].values.astype(int) & FLAG_REJECTED) != 0
    fig, axes = subplots(2, 1, figsize=(10, 5.5), sharex=True)
    axes[0].plot(index[~rejected], runs["calibration_iterations"].values[~rejected], ".", label="reduced")
    if rejected.any():
        axes[0].plot(index[rejected], np.zeros(rejected.sum()), "rx", ms=8, label="rejected")
    axes[0].set_ylabel("AIAA R-091 iterations [-]")
    axes[0].legend(fontsize=8)
    axes[0].grid(alpha=0.3)
    axes[1].bar(index, runs["spike_count"].values, color="C1")
    axes[1].set_ylabel("spikes replaced [samples]")
    axes[1].set_xlabel("wind-on run (acquisition order)")
    axes[1].grid(alpha=0.3)
    fig.suptitle(f"Calibration convergence and spikes: {int(rejected.sum())} of {index.size} runs rejected")
    fig.tight_layout()
    return fig


def balance_figures(runs: xr.Dataset, table: xr.Dataset) -> dict:
    """Every balance QA figure, by file stem."""
    figures = {
        "balance_cy_vs_sigma": cy_against_sigma(table),
        "balance_coefficients_vs_alpha": coefficients_against_alpha(table),
        "balance_zero_drift": zero_drift(runs),
        "balance_calibration": calibration_health(runs),
    }
    spectra = wind_on_spectra(runs, diameter_m=float(runs.attrs.get("diameter_m", 0.19)))
    if spectra is not None:
        figures["balance_spectra"] = spectra
    return figures
