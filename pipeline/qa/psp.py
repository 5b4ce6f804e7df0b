"""PSP figures: C_P maps on the paper's scale (Figs. 5 and 6), calibration, registration, taps."""

from __future__ import annotations

import numpy as np

from .figure import colormap, subplots

#: The paper's colour range for C_P (Sect. 3: red 1.0, blue -2.5).
CP_RANGE = (-2.5, 1.0)


def _crop(ds, pad=12):
    rows, cols = np.nonzero(ds["mask"].values)
    if rows.size == 0:
        return slice(None), slice(None)
    return slice(max(rows.min() - pad, 0), rows.max() + pad), slice(max(cols.min() - pad, 0), cols.max() + pad)


def _label(ds):
    if ds.attrs.get("surface") == "ellipsoid":
        return f"smooth ellipsoid, alpha {ds.attrs['alpha_deg']:g} deg"
    return f"alpha {ds.attrs['alpha_deg']:g} deg, sigma {ds.attrs['sigma_deg']:g} deg"


def cp_maps(datasets, title):
    """C_P maps side by side on the paper's colour scale; masked pixels dark grey."""
    n = len(datasets)
    fig, axes = subplots(1, n, figsize=(3.6 * n + 1.2, 4.6), squeeze=False)
    cmap = colormap("jet").with_extremes(bad="0.15")
    image = None
    for ax, ds in zip(axes[0], datasets):
        rows, cols = _crop(ds)
        cp = ds["cp"].values[rows, cols]
        image = ax.imshow(cp, cmap=cmap, vmin=CP_RANGE[0], vmax=CP_RANGE[1], interpolation="nearest")
        ax.set_title(f"{_label(ds)}\nregistration {ds.attrs['registration_rms_px']:.2f} px", fontsize=9)
        ax.set_xlabel("image column [px]")
        ax.set_ylabel("image row [px]")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(image, ax=axes[0].tolist(), label="pressure coefficient C_P [-]", shrink=0.85)
    fig.suptitle(title)
    return fig


def calibration_curves(calibration, chamber):
    """I_ref/I against P/P_ref at each chamber temperature, the fit, and its residuals."""
    t_k, p_pa, intensity = (np.asarray(v, dtype=float) for v in chamber)
    y = calibration.i_ref / intensity
    x = p_pa / calibration.p_ref_pa
    fig, axes = subplots(2, 1, figsize=(8, 7.5), sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    for k, tk in enumerate(np.unique(t_k)):
        sel = t_k == tk
        color = colormap("coolwarm")(k / max(len(np.unique(t_k)) - 1, 1))
        axes[0].plot(x[sel], y[sel], "o", color=color, label=f"{tk:.2f} K")
        xs = np.linspace(x.min(), x.max(), 50)
        axes[0].plot(xs, calibration.a(tk) + calibration.b(tk) * xs, "-", color=color, lw=1)
        axes[1].plot(x[sel], calibration.residuals[sel] * 1e3, "o", color=color)
    axes[0].set_ylabel("I_ref / I [-]")
    axes[0].legend(title="chamber temperature", fontsize=8)
    axes[0].set_title(f"Paint calibration: A(T) + B(T) P/P_ref (I_ref = {calibration.i_ref:.0f}); residual RMS {calibration.residual_rms:.1e}")
    axes[1].axhline(0.0, color="0.5", lw=0.8)
    axes[1].set_ylabel("residual [10^-3]")
    axes[1].set_xlabel("P / P_ref [-]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def registration_vectors(datasets, *, magnify=200.0):
    """Residual marker vectors after registration, magnified, on the wind-off frame."""
    n = len(datasets)
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = subplots(rows, cols, figsize=(3.8 * cols, 3.8 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        ds = datasets[k]
        x, y = ds["marker_x"].values, ds["marker_y"].values
        u, v = ds["registration_residual_x"].values, ds["registration_residual_y"].values
        ax.imshow(np.where(ds["mask"].values > 0, 1.0, np.nan), cmap="Greys", vmin=0, vmax=3)
        ax.quiver(x, y, u * magnify, -v * magnify, angles="xy", scale_units="xy", scale=1, color="C3", width=0.006)
        ax.plot(x, y, "k.", ms=3)
        rows_, cols_ = _crop(ds, pad=20)
        ax.set_xlim(cols_.start, cols_.stop)
        ax.set_ylim(rows_.stop, rows_.start)
        ax.set_title(f"{ds.attrs['condition']}: RMS {ds.attrs['registration_rms_px']:.3f} px", fontsize=9)
        ax.set_xlabel("column [px]")
        ax.set_ylabel("row [px]")
    fig.suptitle(f"Registration residuals at the markers (vectors x{magnify:g}); a good result is well under 1 px")
    fig.tight_layout()
    return fig


def tap_comparison(datasets):
    """Tap pressure against PSP pressure around each tap, before and after the in-situ fit.

    Conditions without taps are left out; None when no condition has any.
    """
    datasets = [d for d in datasets if "tap_pressure" in d and d["tap_pressure"].size]
    if not datasets:
        return None
    fig, axes = subplots(1, 2, figsize=(11, 5))
    lo, hi = np.inf, -np.inf
    for k, ds in enumerate(datasets):
        tap = ds["tap_pressure"].values / 1e3
        before = ds["tap_psp_pressure"].values / 1e3
        after = tap - ds["tap_residual_after"].values / 1e3
        axes[0].plot(tap, before, "o", color=f"C{k % 10}", label=ds.attrs["condition"])
        axes[1].plot(tap, after, "o", color=f"C{k % 10}")
        lo, hi = min(lo, np.nanmin(tap)), max(hi, np.nanmax(tap))
    for ax, name in zip(axes, ("before", "after")):
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8, label="equality")
        ax.set_xlabel("tap pressure [kPa]")
        ax.set_ylabel("PSP pressure around the tap [kPa]")
        ax.set_title(f"{name} the in-situ correction")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    rms_b = np.sqrt(np.nanmean([d.attrs["tap_residual_rms_before_pa"] ** 2 for d in datasets]))
    rms_a = np.sqrt(np.nanmean([d.attrs["tap_residual_rms_after_pa"] ** 2 for d in datasets]))
    fig.suptitle(f"Pressure taps: RMS residual {rms_b:.0f} Pa before, {rms_a:.0f} Pa after (light drift shows as an offset before)")
    fig.tight_layout()
    return fig


def surface_maps(datasets):
    """C_P unwrapped onto the body surface (azimuth from the lace x axial position)."""
    items = [d for d in datasets if "cp_surface" in d]
    if not items:
        return None
    cols = min(4, len(items))
    rows = int(np.ceil(len(items) / cols))
    fig, axes = subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows + 0.8), squeeze=False, sharex=True, sharey=True)
    cmap = colormap("jet").with_extremes(bad="0.85")
    image = None
    for k, ax in enumerate(axes.flat):
        if k >= len(items):
            ax.set_visible(False)
            continue
        ds = items[k]
        az, ax_pos = ds["azimuth"].values, ds["axial"].values
        image = ax.pcolormesh(az, ax_pos, ds["cp_surface"].values, cmap=cmap, vmin=CP_RANGE[0], vmax=CP_RANGE[1], shading="nearest")
        for seam in (0, 90, 180, 270):
            ax.axvline(seam, color="k", lw=0.6, ls=":")
        ax.axvline(ds.attrs["sigma_deg"] % 360, color="w", lw=1.2, ls="--")
        ax.set_title(_label(ds), fontsize=9)
        ax.set_xticks([0, 90, 180, 270, 360])
        if k % cols == 0:
            ax.set_ylabel("axial position x_b / a [-]")
        if k >= len(items) - cols:
            ax.set_xlabel("azimuth from the lace [deg]")
    fig.colorbar(image, ax=axes.ravel().tolist(), label="pressure coefficient C_P [-]", shrink=0.85)
    fig.suptitle("C_P on the body surface (dotted: seams; dashed white: cross-flow stagnation line at azimuth = sigma; grey: not seen)")
    return fig


#: Attitudes closer than this are one attitude when grouping conditions for the layouts. [deg]
ATTITUDE_TOLERANCE_DEG = 0.5


def _groups(datasets, key):
    """Conditions grouped by an attitude (rounded to the tolerance), largest group first."""
    groups: dict[float, list] = {}
    for ds in datasets:
        value = float(ds.attrs[key])
        if key == "sigma_deg":
            value %= 360.0
        anchor = next((g for g in groups if abs(g - value) <= ATTITUDE_TOLERANCE_DEG), value)
        groups.setdefault(anchor, []).append(ds)
    # The paper's layouts: the most conditions first; among equals the larger angle
    # (alpha 90 and sigma 60 in the paper are where the seams act most).
    return sorted(groups.items(), key=lambda item: (-len(item[1]), -item[0]))


def layout_conditions(datasets) -> dict:
    """Choose, by rule, the conditions of the two C_P layouts of the paper.

    ``"sigma_sweep"`` (Fig. 5 style): the angle of attack with the most seamed conditions,
    its lace angles in order, preceded by any smooth-ellipsoid condition at that alpha.
    ``"alpha_sweep"`` (Fig. 6 style): the lace angle with the most seamed conditions at
    distinct angles of attack, when it has at least two. Works for any campaign: a single
    condition gives a one-panel sigma sweep.

    Returns
    -------
    dict
        ``{"sigma_sweep": (alpha_deg, [Dataset, ...]), "alpha_sweep": (sigma_deg, [...])}``,
        each present only when it has a condition.
    """
    seamed = [d for d in datasets if d.attrs.get("surface") != "ellipsoid"]
    smooth = [d for d in datasets if d.attrs.get("surface") == "ellipsoid"]
    chosen = {}
    by_alpha = _groups(seamed, "alpha_deg") or _groups(smooth, "alpha_deg")
    if by_alpha:
        alpha, members = by_alpha[0]
        members = sorted(members, key=lambda d: d.attrs["sigma_deg"])
        if members[0].attrs.get("surface") != "ellipsoid":
            members = [d for d in smooth if abs(d.attrs["alpha_deg"] - alpha) <= ATTITUDE_TOLERANCE_DEG] + members
        chosen["sigma_sweep"] = (alpha, members)
    by_sigma = [(s, m) for s, m in _groups(seamed, "sigma_deg") if len({round(d.attrs["alpha_deg"], 1) for d in m}) >= 2]
    if by_sigma:
        sigma, members = by_sigma[0]
        chosen["alpha_sweep"] = (sigma, sorted(members, key=lambda d: d.attrs["alpha_deg"]))
    return chosen


def psp_figures(datasets: dict, calibration, chamber) -> dict:
    """Every PSP QA figure, by file stem (a figure with nothing to show is left out)."""
    items = list(datasets.values())
    figures = {}
    layouts = layout_conditions(items)
    if "sigma_sweep" in layouts:
        alpha, members = layouts["sigma_sweep"]
        figures["psp_cp_sigma_sweep"] = cp_maps(
            members, f"C_P at alpha {alpha:g} deg against lace angle (cf. paper Fig. 5: alpha 90, low pressure beside the seam at sigma 60)"
        )
    if "alpha_sweep" in layouts:
        sigma, members = layouts["alpha_sweep"]
        figures["psp_cp_alpha_sweep"] = cp_maps(
            members, f"C_P at sigma {sigma:g} deg against angle of attack (cf. paper Fig. 6: sigma 60, low pressure at alpha 60)"
        )
    surface = surface_maps(items)
    if surface is not None:
        figures["psp_cp_surface"] = surface
    figures["psp_calibration"] = calibration_curves(calibration, chamber)
    figures["psp_registration"] = registration_vectors(items)
    taps = tap_comparison(items)
    if taps is not None:
        figures["psp_taps"] = taps
    return figures
