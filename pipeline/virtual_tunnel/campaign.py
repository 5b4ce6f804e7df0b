"""Write a complete demo campaign (``raw-format.md``) from the stand-in ball."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from ..config import BALANCE_LOG_FORMAT, CAMPAIGN_FORMAT, BalanceCalibration, calibration_document
from ..io.loadings import LOAD_COLUMNS as LOADING_LOAD_COLUMNS
from ..io.raw_writers import write_balance_log, write_csv, write_npz, write_tiff16, write_toml
from .balance import BalanceRig, loading_schedule, make_rig, synthesize_record
from .psp import PspDemoSettings, marker_positions, paint_calibration_rows, render_condition
from .reference_model import DIAMETER_M, LENGTH_M, REFERENCE_AREA_M2, REFERENCE_LENGTH_M

CHANNELS = ("B1", "B2", "B3", "B4", "B5", "B6")
LOAD_NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")

SESSION_START = datetime(2026, 12, 1, 9, 0, 0, tzinfo=UTC)


@dataclass(frozen=True)
class BalanceDemoSettings:
    """What the virtual tunnel acquires; the defaults are the demo campaign.

    The attitude grid (alpha 0-90 by 15 deg, sigma 0-350 by 10 deg) resolves the four
    seam cycles at alpha 90; each wind-on record is 16 s at 1 kHz as in the paper.
    """

    alpha_deg: tuple[float, ...] = tuple(float(a) for a in range(0, 91, 15))
    sigma_deg: tuple[float, ...] = tuple(float(s) for s in range(0, 360, 10))
    wind_on_s: float = 16.0
    wind_off_s: float = 4.0
    no_load_s: float = 4.0
    settle_s: float = 20.0
    sample_rate_hz: float = 1000.0
    speed_mps: float = 15.0
    p_atm_pa: float = 101_000.0
    t_air_k: float = 293.0
    seed: int = 20261214
    calibration_form: str = "fit"  # the lab has its rig's loading schedule ("forward": C1, C2)


def _iso(stamp: datetime) -> str:
    return stamp.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def campaign_document(name="demo", include_psp: bool = False) -> dict:
    from .psp import CAMERA, MODEL_SCALE

    doc = {
        "format": CAMPAIGN_FORMAT,
        "name": name,
        "model": {
            "name": "rugby ball, four seams, lace (virtual tunnel stand-in)",
            "length_m": LENGTH_M,
            "diameter_m": DIAMETER_M,
            "reference_area_m2": round(REFERENCE_AREA_M2, 6),
            "reference_length_m": REFERENCE_LENGTH_M,
            "mass_kg": 0.42,
            "inertia_longitudinal_kg_m2": 0.0026,
            "inertia_transverse_kg_m2": 0.0033,
        },
        "tunnel": {"test_section": "open-jet", "nozzle_width_m": 1.5, "nozzle_height_m": 1.0},
    }
    if include_psp:
        doc["psp"] = {
            "model_scale": MODEL_SCALE,
            "reference_pressure_pa": 101325.0,
            "reference_temperature_k": 293.15,
            "camera": {**CAMERA, "distortion": [0.0, 0.0, 0.0, 0.0, 0.0]},
        }
    return doc


def rig_calibration(rig: BalanceRig) -> BalanceCalibration:
    """The true forward calibration of the virtual balance."""
    return BalanceCalibration(
        channels=CHANNELS,
        loads=LOAD_NAMES,
        capacity=rig.capacity,
        max_iterations=50,
        tolerance=1e-9,
        model_centre_m=rig.model_centre_m,
        misalignment_deg=(float(rig.misalignment_deg[0]), float(rig.misalignment_deg[1]), float(rig.misalignment_deg[2])),
        form="forward",
        c1=rig.c1,
        c2=rig.c2,
    )


def _attrs(run_id, kind, start, settings, rig, alpha=math.nan, sigma=math.nan, wind_off=None, rng=None):
    attrs = {
        "format": BALANCE_LOG_FORMAT,
        "run_id": run_id,
        "kind": kind,
        "alpha_deg": float(alpha),
        "sigma_deg": float(sigma),
        "start_utc": _iso(start),
        "sample_rate_hz": settings.sample_rate_hz,
        "adc_bits": rig.adc_bits,
        "adc_range_v": rig.adc_range_v,
        "gain": rig.gain,
        "excitation_v": rig.excitation_v,
        "p_atm_pa": settings.p_atm_pa + (rng.normal(0, 30.0) if rng is not None else 0.0),
        "t_air_k": settings.t_air_k + (rng.normal(0, 0.2) if rng is not None else 0.0),
        "speed_nominal_mps": settings.speed_mps,
    }
    if wind_off is not None:
        attrs["wind_off_run"] = wind_off
    return attrs


def write_balance_campaign(raw_dir, settings: BalanceDemoSettings = BalanceDemoSettings(), *, progress=None):
    """Write ``balance/calibration.toml`` and ``balance/runs/*.h5`` of the demo.

    Returns
    -------
    list of dict
        One entry per wind-on run: ``run_id``, ``alpha_deg``, ``sigma_deg`` (the truth the
        tests compare with comes from :func:`reference_coefficients`).
    """
    raw_dir = Path(raw_dir)
    rig = make_rig(np.random.default_rng([settings.seed, 0]))
    truth = rig_calibration(rig)
    # The truth beside the campaign (never read by the pipeline), and what the lab has.
    write_toml(raw_dir / "virtual_tunnel_truth" / "balance_calibration.toml", calibration_document(truth), inline=("misalignment_deg",))
    if settings.calibration_form == "fit":
        rows = loading_schedule(rig, np.random.default_rng([settings.seed, 4]))
        header = ["series", "point", "check", *LOADING_LOAD_COLUMNS, *(f"{c}_mv_v" for c in CHANNELS)]
        write_csv(raw_dir / "balance" / "loadings.csv", header, [(a, str(b), c, *rest) for a, b, c, *rest in rows])
        given = replace(truth, form="fit", c1=None, c2=None, loadings="loadings.csv")
    else:
        given = truth
    write_toml(raw_dir / "balance" / "calibration.toml", calibration_document(given), inline=("misalignment_deg",))
    runs_dir = raw_dir / "balance" / "runs"
    fs = settings.sample_rate_hz
    rho = settings.p_atm_pa / (287.05 * settings.t_air_k)
    q_nominal = 0.5 * rho * settings.speed_mps**2
    clock = 0.0
    index = 0
    attitudes = [(a, s) for a in settings.alpha_deg for s in settings.sigma_deg]
    plan = []

    def record(kind, n_seconds, alpha=math.nan, sigma=math.nan, wind_off=None):
        nonlocal clock, index
        index += 1
        run_id = f"{index:04d}"
        plan.append((run_id, kind, clock, int(round(n_seconds * fs)), alpha, sigma, wind_off))
        clock += n_seconds
        return run_id

    record("no_load", settings.no_load_s)
    clock += settings.settle_s
    for alpha, sigma in attitudes:
        off = record("wind_off", settings.wind_off_s, alpha, sigma)
        clock += settings.settle_s
        record("wind_on", settings.wind_on_s, alpha, sigma, wind_off=off)
        clock += settings.settle_s
    record("no_load", settings.no_load_s)

    wind_on = []
    iterator = plan if progress is None else progress(plan, desc="virtual tunnel: balance", unit="run")
    for k, (run_id, kind, start, n, alpha, sigma, wind_off) in enumerate(iterator):
        rng = np.random.default_rng([settings.seed, 1, k])
        counts, q_pa = synthesize_record(rig, kind, alpha, sigma, start, n, rng, fs=fs, q_nominal_pa=q_nominal, rho_kg_m3=rho)
        stamp = SESSION_START + timedelta(seconds=start)
        attrs = _attrs(run_id, kind, stamp, settings, rig, alpha, sigma, wind_off, rng)
        write_balance_log(runs_dir / f"{run_id}.h5", counts, q_pa, attrs)
        if kind == "wind_on":
            wind_on.append({"run_id": run_id, "alpha_deg": alpha, "sigma_deg": sigma})
    return wind_on


def write_psp_campaign(raw_dir, settings: PspDemoSettings = PspDemoSettings(), *, progress=None):
    """Write ``psp/`` of the demo: paint calibration, markers, conditions and their frames.

    The truth (C_P in the wind-off frame, true poses) goes to
    ``virtual_tunnel_truth/psp/<id>.npz`` beside it, which the pipeline never reads.
    """
    raw_dir = Path(raw_dir)
    rng = np.random.default_rng([settings.seed, 2])
    write_csv(raw_dir / "psp" / "paint_calibration.csv", ["temperature_k", "pressure_pa", "intensity"], paint_calibration_rows(rng))
    markers = marker_positions()
    write_csv(
        raw_dir / "psp" / "markers.csv",
        ["id", "x_m", "y_m", "z_m"],
        [(f"M{k + 1:02d}", *m) for k, m in enumerate(markers)],
    )
    conditions = settings.conditions if progress is None else progress(settings.conditions, desc="virtual tunnel: PSP", unit="condition")
    for k, cond in enumerate(conditions):
        rendered = render_condition(cond, settings, markers, np.random.default_rng([settings.seed, 3, k]))
        folder = raw_dir / "psp" / "conditions" / cond.id
        write_toml(folder / "meta.toml", rendered["meta"])
        for kind in ("dark", "off", "on"):
            for j, frame in enumerate(rendered[kind]):
                write_tiff16(folder / f"{kind}_{j:03d}.tif", frame)
        write_npz(
            raw_dir / "virtual_tunnel_truth" / "psp" / f"{cond.id}.npz",
            cp_truth=rendered["cp_truth"],
            rvec_off=rendered["pose_off"][0],
            tvec_off=rendered["pose_off"][1],
            rvec_on=rendered["pose_on"][0],
            tvec_on=rendered["pose_on"][1],
        )
    return [c.id for c in settings.conditions]


#: A small, complete balance campaign that is written in a few seconds: four angles of
#: attack of the paper's Fig. 2, sigma every 30 deg, 8-s wind-on records (the tests and
#: the documentation's examples).
QUICK_BALANCE = BalanceDemoSettings(
    alpha_deg=(0.0, 30.0, 60.0, 90.0),
    sigma_deg=tuple(float(s) for s in range(0, 360, 30)),
    wind_on_s=8.0,
    wind_off_s=3.0,
    no_load_s=3.0,
    settle_s=10.0,
    seed=20261214,
)


def write_demo_campaign(
    raw_dir,
    settings: BalanceDemoSettings = BalanceDemoSettings(),
    *,
    psp: PspDemoSettings | None = PspDemoSettings(),
    balance: bool = True,
    progress=None,
):
    """Write the whole demo campaign into ``raw_dir`` (which must hold no campaign).

    ``psp=None`` leaves the PSP part out; ``balance=False`` the balance part.
    """
    raw_dir = Path(raw_dir)
    write_toml(raw_dir / "campaign.toml", campaign_document(include_psp=psp is not None))
    runs = write_balance_campaign(raw_dir, settings, progress=progress) if balance else []
    if psp is not None:
        write_psp_campaign(raw_dir, psp, progress=progress)
    marker = {
        "generator": "pipeline.virtual_tunnel",
        "note": "demo campaign written by the virtual tunnel from the stand-in ball; not lab data",
        "balance": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(settings).items()} if balance else {},
        "psp": {"conditions": [c.id for c in psp.conditions], "frames": psp.frames, "seed": psp.seed} if psp is not None else {},
    }
    write_toml(raw_dir / "virtual_tunnel.toml", marker)
    return runs
