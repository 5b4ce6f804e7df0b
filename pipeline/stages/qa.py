"""The QA stage: ``processed/qa/index.html`` from the products of the other stages."""

from __future__ import annotations

import csv
import html
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..balance.reduce import FLAG_CAPACITY, FLAG_REJECTED
from ..errors import PipelineError
from ..io.campaign import read_campaign
from ..io.netcdf import read_dataset
from ..io.text import write_text_atomic
from ..qa.report import Figure, Section, render_report
from .report import StageReport
from .state import read_state, stage_products

CAPTIONS = {
    "balance_zero_drift": (
        "Electrical zero drift",
        "Each bridge's zero over the session, from the no-load acquisitions. Good: a few micro-V/V, smooth, with no-load acquisitions at the start and the end (the reduction interpolates linearly between them).",
    ),
    "balance_calibration": (
        "Calibration convergence and spikes",
        "AIAA R-091 iterations per wind-on run and spikes replaced. Good: a handful of iterations everywhere, no rejected runs, a few spikes at most.",
    ),
    "balance_spectra": (
        "Wind-on load spectra",
        "Power spectra of D, L, Y, M of one wind-on run. Good: a broad shedding hump near St 0.2 on the diameter, a narrow mount-mode peak, mains lines, and nothing unexplained near 0 Hz.",
    ),
    "balance_cy_vs_sigma": (
        "Side force against lace angle (paper Fig. 2)",
        "C_Y against sigma at each alpha with standard errors. Good: C_Y about 0 at alpha 0, one cycle per turn at 30 deg, a fragmented curve at 60 and four cycles at 90 (the four seams).",
    ),
    "balance_coefficients_vs_alpha": (
        "Coefficients against angle of attack",
        "Sigma-mean C_D, C_L, C_M, C_Y with standard errors and the spread over sigma. Good: smooth curves, C_L and C_M near 0 at 0 and 90 deg, C_D rising with alpha, error bars much smaller than the spread.",
    ),
    "psp_calibration": (
        "Paint calibration",
        "Chamber data I_ref/I against P/P_ref per temperature with the fitted A(T) + B(T) P/P_ref. Good: straight parallel-ish lines, residuals of order 1e-3 without a trend.",
    ),
    "psp_registration": (
        "Registration residuals",
        "Marker residuals after mapping wind-on onto wind-off through the model (vectors magnified). Good: RMS well under 1 px, no systematic pattern.",
    ),
    "psp_taps": (
        "Pressure taps",
        "Tap pressure against PSP pressure around each tap, before and after the in-situ correction. Good: after the correction the points lie on the line within a few tens of Pa.",
    ),
    "psp_cp_sigma_sweep": (
        "C_P against lace angle (paper Fig. 5 style)",
        "The angle of attack with the most conditions (its value is in the figure's title), the smooth ellipsoid first when there is one, then each lace angle, on the paper's scale (-2.5 to 1.0). Good (paper, alpha 90): a stagnation line in red, and a deep low-pressure region beside the seam only at sigma 60.",
    ),
    "psp_cp_surface": (
        "C_P on the body surface",
        "Every condition unwrapped onto azimuth from the lace and axial position, so conditions can be compared on the body itself. Good: the stagnation region centred on the dashed line (azimuth = sigma), and at alpha 90 / sigma 60 a low-pressure band just beyond the seam that stands 60 deg from it.",
    ),
    "psp_cp_alpha_sweep": (
        "C_P against angle of attack (paper Fig. 6 style)",
        "The lace angle with the most conditions at different angles of attack (its value is in the title). Good (paper, sigma 60): low pressure beside the seam at alpha 60 only.",
    ),
    "trajectory_spin_sweep": (
        "Spin sweep",
        "Lateral deviation at landing against spin rate, one line per initial roll angle, and the seam side force's own share. Good (the paper's claim): the spread over roll grows for the slowest spins.",
    ),
}
TRAJECTORY_CAPTIONS = {
    "views": (
        "Side and top views (paper Fig. 10)",
        "Height and lateral position against down-field distance, with the seam side force and with C_Y set to zero. Good: hang time near 4.2 s and maximum height near 21.2 m for the paper's kick.",
    ),
    "3d": ("Flight in 3-D", "The path with the ball's long axis drawn along it. Good: a smooth path, the ball turning over as it flies."),
    "angles": (
        "Angles along the flight",
        "Angle of attack, lace angle and C_Y against time. Good: alpha and sigma continuous (sigma wraps at 360), C_Y within the table's range.",
    ),
}


def _figure(qa_dir: Path, stem: str, title: str, caption: str, section: Section, make_hint: str):
    if (qa_dir / f"{stem}.png").exists():
        section.figures.append(Figure(f"{stem}.png", title, caption))
    else:
        section.missing.append(f"{title}: not produced ({stem}.png missing; {make_hint}).")


def _fmt(value, digits=3):
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    return f"{number:.{digits}g}" if np.isfinite(number) else "unknown"


def _current(out_dir: Path, stage: str, pattern: str) -> list[Path]:
    """The products matching ``pattern`` that the latest recorded runs of ``stage`` wrote
    (every match in the folder when no run of the stage is recorded there)."""
    recorded = stage_products(out_dir, stage)
    if recorded is None:
        return sorted(out_dir.glob(pattern))
    return [p for p in recorded if p.match(pattern) and p.exists()]


def _latest_run_table(out_dir):
    """Stage statuses and every input that failed, as the latest runs recorded them."""
    rows, failures = [], []
    order = {"calibrate": -1, "tables": 0, "psp": 1, "trajectory": 2}
    for name, entry in sorted(read_state(out_dir).items(), key=lambda item: (order.get(item[0].split(":")[0], 3), item[0])):
        if name == "qa":
            continue
        rows.append([name, entry.get("status", "?"), len(entry.get("products", {})), len(entry.get("failures", []))])
        failures.extend(f"{name}: {line}" for line in entry.get("failures", []))
    return rows, failures


DISPERSION_CAPTIONS = {
    "landing": (
        "Landing points on the pitch",
        "Every sample's landing point and the 95 % ellipse on a plan of the pitch (field axes: X_E down-field from the kicker's goal line, Y_E from the left touch line; 22 m, halfway and 10 m lines), and a close-up with the variance split. Good: an ellipse that fits the kick's purpose; a tables' share that is small means the tunnel's errors (random and calibration) do not limit the prediction.",
    ),
    "hang_time": ("Hang time", "Histogram of the hang time over the samples. Good: a single hump around the nominal flight (paper Fig. 10: 4.2 s)."),
    "spin": (
        "Lateral deviation against spin rate",
        "The kick's spread flown at each spin rate, with the table as measured and with C_Y set to zero: median, 5-95 % band and standard deviation. Where the two curves part, the seam side force adds to the spread; where they coincide, the kick's own spread (attitude, wind) dominates it.",
    ),
}


def _dispersion_section(out_dir: Path, qa_dir: Path) -> Section:
    """The Monte Carlo of each kick: the landing ellipse and the split of its variance."""
    section = Section("Dispersion")
    summaries = _current(out_dir, "dispersion", "trajectory/*_dispersion.json")
    if not summaries:
        section.missing.append("No dispersion products (run make dispersion).")
        return section
    rows = []
    for path in summaries:
        s = json.loads(path.read_text())
        e, share = s["ellipse95_m"], s["landing_variance_share"]
        rows.append(
            [
                s["name"],
                s["samples"],
                s["landed"],
                " ".join(f"{v:.2f}" for v in s["landing_mean_m"]),
                " ".join(f"{v:.2f}" for v in s["landing_std_m"]),
                f"{e['semi_major']:.2f} x {e['semi_minor']:.2f} at {e['angle_deg']:+.0f} deg",
                f"{s['hang_time_mean_s']:.3f} +- {s['hang_time_std_s']:.3f}",
                f"{100 * share['kick_spread']:.4g} %",
                f"{100 * share['tables']:.2g} %",
            ]
        )
        for stem_part, (title, caption) in DISPERSION_CAPTIONS.items():
            _figure(qa_dir, f"dispersion_{s['name']}_{stem_part}", f"{title}: {s['name']}", caption, section, "run make dispersion")
    section.tables.append(
        (
            "Monte Carlo of the kick's spread and the tables' standard errors",
            [
                "kick",
                "samples",
                "landed",
                "mean landing X, Y [m]",
                "std X, Y [m]",
                "95 % ellipse [m]",
                "hang time [s]",
                "variance: kick spread",
                "variance: tables",
            ],
            rows,
        )
    )
    return section


def _calibration_section(out_dir: Path, qa_dir: Path) -> Section | None:
    """The balance calibration: residuals, terms kept and dropped, check loads (None when
    the campaign's calibration was neither fitted nor judged)."""
    from ..qa.calibration import BAND_PCT, terms_table

    fit_path = out_dir / "calibration" / "calibration_fit.nc"
    recorded = stage_products(out_dir, "calibrate")
    if not fit_path.exists() or (recorded is not None and fit_path not in recorded):
        return None
    ds = read_dataset(fit_path)
    form = ds.attrs.get("calibration_form", "?")
    section = Section("Balance calibration")
    verb = "fitted to" if form == "fit" else "judged on"
    section.intro = html.escape(
        f"The {form}-form calibration {verb} the rig's loading schedule: {ds.sizes['point']} load points, "
        f"{int(ds['check'].sum())} of them check loads kept out of the fit, {int(ds['outlier'].sum())} flagged as outliers."
    )
    names = list(ds["component_name"].values)
    section.tables.append(
        (
            "Load residuals, 2 sigma (twice the RMS) in % of capacity",
            ["points", *names],
            [["fit", *(_fmt(v) for v in ds["two_sigma_fit"].values)], ["check", *(_fmt(v) for v in ds["two_sigma_check"].values)]],
        )
    )
    terms = terms_table(ds)
    if terms is not None:
        section.tables.append(("Math model: second-order terms per bridge (the six linear terms are always kept)", *terms))
    for stem, title, caption in (
        (
            "calibration_residuals",
            "Load residuals against load point",
            f"Recovered minus applied load in % of capacity, coloured by rig series, check loads as open diamonds, the grey band +-{BAND_PCT:g} %. Good: points scattered evenly about 0 inside the band, no series offset or trend with load, check loads like the fit points.",
        ),
        (
            "calibration_applied_recovered",
            "Recovered against applied loads",
            "The loads the calibration recovers from the outputs, by the tables' own inversion, against the loads the rig applied. Good: every point on the line of equality over the full range, up and down.",
        ),
    ):
        _figure(qa_dir, stem, title, caption, section, "run make calibration")
    return section


@dataclass(frozen=True)
class LiveStatus:
    """What a live reduction (``watch``) shows at the top of the page.

    ``arrived``: (time, file) of the latest complete files, newest first; ``waiting``: lines
    saying what waits and why; ``rejected``: the failure lines so far; ``refresh_s``: how
    often an open browser reloads the page.
    """

    started: str
    arrived: tuple = ()
    waiting: tuple = ()
    rejected: tuple = ()
    refresh_s: float = 5.0


def _live_section(live: LiveStatus) -> Section:
    section = Section("Live reduction")
    section.intro = html.escape(f"watch running since {live.started}; this page reloads itself every {live.refresh_s:g} s.")
    section.tables.append(("Arrived last (newest first)", ["time (UTC)", "file"], [list(a) for a in live.arrived[:12]] or [["-", "nothing yet"]]))
    section.tables.append(("Waiting", ["what", "why"], [list(w) for w in live.waiting] or [["-", "nothing waits"]]))
    if live.rejected:
        section.missing.extend(live.rejected)
    return section


def run_qa(raw_dir, out_dir, *, live: LiveStatus | None = None) -> StageReport:
    """Write ``OUT/qa/index.html`` from what the other stages produced (with ``live``,
    the page of a running ``watch``: what arrived, what waits, what was rejected)."""
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    qa_dir = out_dir / "qa"
    report = StageReport("qa")
    try:
        campaign = read_campaign(raw_dir)
        name, model = campaign.name, campaign.model
    except PipelineError as exc:
        report.fail(str(exc))
        name, model = raw_dir.name, None
    overview = Section("Campaign and conditions")
    if model is not None:
        overview.tables.append(
            (
                "Model (full-size ball)",
                ["length [m]", "diameter [m]", "S [m^2]", "l [m]", "mass [kg]"],
                [[model.length_m, model.diameter_m, model.reference_area_m2, model.reference_length_m, model.mass_kg]],
            )
        )
    rows, failures = _latest_run_table(out_dir)
    if rows:
        overview.tables.append(("Latest run of each stage", ["stage", "status", "products", "inputs that failed"], rows))
    if failures:
        overview.missing.extend(f"Failed in the latest run, {line}" for line in failures)
    calibration = _calibration_section(out_dir, qa_dir)
    balance = Section("Balance health")
    coefficients = Section("Aerodynamic coefficients")
    psp = Section("Pressure-sensitive paint")
    flight = Section("Trajectory")

    runs_path, table_path = out_dir / "balance" / "runs.nc", out_dir / "tables" / "coefficients.nc"
    if runs_path.exists() and table_path.exists():
        runs, table = read_dataset(runs_path), read_dataset(table_path)
        flags = runs["flags"].values.astype(int)
        rejected = (flags & FLAG_REJECTED) != 0
        overview.tables.append(
            (
                "Balance campaign",
                [
                    "wind-on runs",
                    "reduced",
                    "rejected",
                    "over capacity",
                    "no-load zeros",
                    "alpha values [deg]",
                    "sigma values",
                    "grid points without a valid run",
                ],
                [
                    [
                        runs.sizes["run"],
                        int((~rejected).sum()),
                        int(rejected.sum()),
                        int(((flags & FLAG_CAPACITY) != 0).sum()),
                        runs.sizes["zero_run"],
                        " ".join(f"{a:g}" for a in table["alpha"].values),
                        table.sizes["sigma"],
                        int(np.isnan(table["CD"].values).sum()),
                    ]
                ],
            )
        )
        if rejected.any():
            balance.tables.append(
                (
                    "Rejected runs",
                    ["run", "alpha [deg]", "sigma [deg]", "reason"],
                    [
                        [runs["run_id"].values[k], _fmt(runs["alpha"].values[k]), _fmt(runs["sigma"].values[k]), runs["rejection_reason"].values[k]]
                        for k in np.flatnonzero(rejected)
                    ],
                )
            )
        else:
            balance.intro = "<span class='ok'>No wind-on run was rejected.</span>"
    else:
        balance.missing.append("No balance products (run make tables).")
    for stem in ("balance_zero_drift", "balance_calibration", "balance_spectra"):
        _figure(qa_dir, stem, *CAPTIONS[stem], balance, "run make tables")
    for stem in ("balance_cy_vs_sigma", "balance_coefficients_vs_alpha"):
        _figure(qa_dir, stem, *CAPTIONS[stem], coefficients, "run make tables")

    psp_files = _current(out_dir, "psp", "psp/*.nc")
    any_taps = False
    if psp_files:
        rows = []
        for path in psp_files:
            cond = read_dataset(path)
            any_taps = any_taps or cond.sizes.get("tap", 0) > 0
            a = cond.attrs
            rows.append(
                [
                    a.get("condition"),
                    _fmt(a.get("alpha_deg")),
                    _fmt(a.get("sigma_deg")),
                    a.get("surface"),
                    f"{a.get('registration_rms_px', np.nan):.3f}",
                    a.get("valid_pixels"),
                    f"{a.get('tap_residual_rms_before_pa', np.nan):.0f}",
                    f"{a.get('tap_residual_rms_after_pa', np.nan):.0f}",
                    a.get("tap_correction"),
                ]
            )
        overview.tables.append(
            (
                "PSP conditions",
                [
                    "condition",
                    "alpha [deg]",
                    "sigma [deg]",
                    "surface",
                    "registration RMS [px]",
                    "valid pixels",
                    "tap RMS before [Pa]",
                    "tap RMS after [Pa]",
                    "correction",
                ],
                rows,
            )
        )
        report.figures["psp_conditions"] = len(psp_files)
    else:
        psp.missing.append("No PSP products (run make psp, with a campaign that has PSP data).")
    for stem in ("psp_calibration", "psp_registration", "psp_taps", "psp_cp_sigma_sweep", "psp_cp_alpha_sweep", "psp_cp_surface"):
        if stem == "psp_taps" and psp_files and not any_taps:
            psp.intro = "No condition has pressure taps: the in-situ correction was not applied and there is no tap figure."
            continue
        if stem == "psp_cp_alpha_sweep" and psp_files and not (qa_dir / f"{stem}.png").exists():
            continue  # a campaign with one angle of attack per lace angle has no alpha sweep
        _figure(qa_dir, stem, *CAPTIONS[stem], psp, "run make psp")

    summaries = [p for p in _current(out_dir, "trajectory", "trajectory/*.json") if not p.name.endswith("_dispersion.json")]
    if summaries:
        rows = []
        for path in summaries:
            s = json.loads(path.read_text())
            rows.append(
                [
                    s["name"],
                    f"{s['hang_time_s']:.3f}",
                    f"{s['max_height_m']:.2f}",
                    " ".join(f"{v:.1f}" for v in s["landing_position_m"]),
                    f"{s['range_m']:.2f}",
                    f"{s['lateral_deviation_m']:+.2f}",
                ]
            )
            for stem_part, (title, caption) in TRAJECTORY_CAPTIONS.items():
                _figure(qa_dir, f"trajectory_{s['name']}_{stem_part}", f"{title}: {s['name']}", caption, flight, "run make trajectory")
        flight.tables.append(
            (
                "Kicks (paper Fig. 10: hang time 4.2 s, maximum height 21.2 m)",
                ["kick", "hang time [s]", "max height [m]", "landing X, Y [m]", "range [m]", "lateral [m]"],
                rows,
            )
        )
    else:
        flight.missing.append("No trajectory products (run make trajectory).")
    sweep = out_dir / "trajectory" / "spin_sweep.csv"
    if sweep.exists():
        with open(sweep, newline="") as handle:
            rows = list(csv.reader(handle))
        flight.tables.append(("Spin sweep: lateral deviation at landing over the initial roll angle", rows[0], rows[1:]))
    _figure(qa_dir, "trajectory_spin_sweep", *CAPTIONS["trajectory_spin_sweep"], flight, "run make trajectory (it runs the sweep)")
    dispersion = _dispersion_section(out_dir, qa_dir)

    page = render_report(
        f"QA report: campaign '{name}'",
        f"raw data {raw_dir} -> products {out_dir}; read this page before trusting the campaign",
        [*([_live_section(live)] if live else []), overview, *([calibration] if calibration else []), balance, coefficients, psp, flight, dispersion],
        refresh_s=live.refresh_s if live else None,
    )
    report.products.append(write_text_atomic(page, qa_dir / "index.html"))
    sections = [s for s in (calibration, balance, coefficients, psp, flight, dispersion) if s is not None]
    report.figures["figures_on_page"] = sum(len(s.figures) for s in sections)
    report.figures["missing_on_page"] = sum(len(s.missing) for s in sections)
    report.figures["problems_on_page"] = len(failures)
    return report
