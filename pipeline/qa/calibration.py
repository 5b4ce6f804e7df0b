"""Balance-calibration figures: load residuals per point, applied against recovered."""

from __future__ import annotations

import xarray as xr

from .figure import colormap, subplots

#: The accuracy band drawn on the residual plots (a good strain-gauge balance). [% capacity]
BAND_PCT = 0.1


def _series_colours(series):
    names = list(dict.fromkeys(series.tolist()))
    cmap = colormap("tab20")
    return names, {name: cmap(k % 20) for k, name in enumerate(names)}


def load_residuals(ds: xr.Dataset):
    """Recovered minus applied load, % of capacity, against load point, per component."""
    residual = ds["load_residual"].values
    series = ds["series"].values
    check = ds["check"].values.astype(bool)
    outlier = ds["outlier"].values.astype(bool)
    names, colours = _series_colours(series)
    fig, axes = subplots(3, 2, figsize=(12, 9), sharex=True, sharey=True)
    point = ds["point"].values
    for k, ax in enumerate(axes.T.ravel()):
        ax.axhspan(-BAND_PCT, BAND_PCT, color="0.9", zorder=0, label=f"+-{BAND_PCT:g} % of capacity")
        for name in names:
            sel = (series == name) & ~check
            ax.plot(point[sel], residual[sel, k], "o", ms=3, color=colours[name])
        ax.plot(point[check], residual[check, k], "D", ms=5, mfc="none", mec="k", label="check loads (not fitted)")
        if outlier.any():
            ax.plot(point[outlier], residual[outlier, k], "x", ms=8, color="C3", label="outlier (output residual > limit)")
        two_fit = float(ds["two_sigma_fit"].values[k])
        two_check = float(ds["two_sigma_check"].values[k])
        ax.set_title(f"{ds['component_name'].values[k]}: 2 sigma {two_fit:.3f} % (fit), {two_check:.3f} % (check)", fontsize=9)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.grid(alpha=0.3)
        ax.set_ylabel("residual [% of capacity]")
    for ax in axes[-1]:
        ax.set_xlabel("load point (row order; colour = rig series)")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Balance calibration ({ds.attrs.get('calibration_form', '?')} form): load residuals; a good calibration stays inside the grey band")
    fig.tight_layout()
    return fig


def applied_against_recovered(ds: xr.Dataset):
    """Recovered load against applied load, per component, with the line of equality."""
    applied, recovered = ds["applied_load"].values, ds["recovered_load"].values
    check = ds["check"].values.astype(bool)
    fig, axes = subplots(2, 3, figsize=(12, 7))
    for k, ax in enumerate(axes.ravel()):
        unit = ds["component_units"].values[k]
        cap = float(ds["capacity"].values[k])
        ax.plot([-cap, cap], [-cap, cap], "k-", lw=0.7, label="equality")
        ax.plot(applied[~check, k], recovered[~check, k], "o", ms=3, color="C0", label="fit points")
        ax.plot(applied[check, k], recovered[check, k], "D", ms=5, mfc="none", mec="C3", label="check loads")
        ax.set_xlabel(f"applied {ds['component_name'].values[k]} [{unit}]")
        ax.set_ylabel(f"recovered {ds['component_name'].values[k]} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Balance calibration: loads recovered from the outputs (the tables' inversion) against the loads applied")
    fig.tight_layout()
    return fig


def calibration_figures(ds: xr.Dataset) -> dict:
    """Every calibration QA figure, by file stem."""
    return {"calibration_residuals": load_residuals(ds), "calibration_applied_recovered": applied_against_recovered(ds)}


def terms_table(ds: xr.Dataset):
    """Header and rows: per bridge, the second-order terms kept and those dropped, by reason."""
    if "term_kept" not in ds:
        return None
    header = ["bridge", "residual std [micro-V/V]", "second-order terms kept", "dropped: not determinable", "dropped: not significant (|t|)"]
    rows = []
    names = ds["term_name"].values
    for k, channel in enumerate(ds["channel_name"].values):
        kept = [names[j] for j in range(6, ds.sizes["term"]) if ds["term_kept"].values[k, j]]
        reasons = ds["drop_reason"].values[k]
        undetermined = [names[j] for j in range(6, ds.sizes["term"]) if reasons[j].startswith("not determinable")]
        insignificant = [
            f"{names[j]} ({reasons[j].split('= ')[1].split(' ')[0]})" for j in range(6, ds.sizes["term"]) if reasons[j].startswith("not significant")
        ]
        rows.append(
            [channel, f"{ds['residual_std'].values[k] * 1e3:.2f}", f"{len(kept)} of 21", ", ".join(undetermined) or "none", ", ".join(insignificant) or "none"]
        )
    return header, rows
