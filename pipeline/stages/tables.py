"""The balance stage: ``raw/balance`` -> ``processed/balance/runs.nc`` and
``processed/tables/coefficients.nc`` (+ QA figures)."""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from ..balance.air import air_density, reynolds_number
from ..balance.axes import tunnel_to_wind_loads
from ..balance.products import RunRecord, runs_dataset
from ..balance.reduce import (
    FLAG_CAPACITY,
    FLAG_REJECTED,
    FLAG_SPIKES,
    FLAG_ZERO_EXTRAPOLATED,
    WindOffTare,
    clean_outputs,
    record_loads,
    wind_off_tare,
    wind_on_coefficients,
)
from ..balance.bridge import clipped_sample_count
from ..balance.zero import interpolate_zero
from ..config import BalanceCalibration, CampaignConfig, ReductionParameters
from ..errors import RawDataError
from ..io import find_balance_logs, read_balance_log, read_balance_log_header, read_balance_log_identity, read_calibration, read_campaign
from ..io.figures import save_figure
from ..io.netcdf import write_dataset_atomic
from ..provenance import cf_global_attrs, input_hashes, provenance_attrs
from ..tables import build_coefficient_table
from .report import StageReport

#: Attitude whose wind-on spectra go into runs.nc: the seam-dominated case of Fig. 5d.
SPECTRUM_ATTITUDE_DEG = (90.0, 60.0)


def _progress(iterable, **kwargs):
    return tqdm(iterable, disable=None, file=sys.stderr, leave=False, **kwargs)


@dataclass
class _Zero:
    times: np.ndarray
    outputs: np.ndarray
    run_ids: list

    def at(self, time_s):
        return interpolate_zero(time_s, self.times, self.outputs)

    def extrapolated(self, time_s) -> bool:
        return bool(time_s < self.times.min() - 1e-6 or time_s > self.times.max() + 1e-6)


def _outputs(log, parameters):
    n_clipped = clipped_sample_count(log.counts, log.adc_bits)
    if n_clipped:
        raise RawDataError(log.path, f"{n_clipped} clipped samples (A/D at its rail); run rejected")
    return clean_outputs(
        log.counts,
        adc_bits=log.adc_bits,
        adc_range_v=log.adc_range_v,
        gain=log.gain,
        excitation_v=log.excitation_v,
        parameters=parameters,
    )


def _loaded_record(log, zero: _Zero, calibration, parameters):
    outputs, spikes = _outputs(log, parameters)
    result = record_loads(outputs, zero.at(log.mid_time_s), calibration)
    if not result.converged:
        raise RawDataError(
            log.path,
            f"calibration iteration did not converge in {calibration.max_iterations} iterations "
            f"(last change {result.last_change:.3g}); run rejected",
        )
    return result, spikes


def _spectrum(loads, fs, run_id):
    wind = tunnel_to_wind_loads(loads)
    freq, psd = signal.welch(wind, fs=fs, nperseg=min(4096, wind.shape[0]), axis=0, detrend="constant")
    return {"frequency_hz": freq, "psd": psd.T, "run_id": run_id}


def _map(function, jobs, workers, desc):
    """``map`` over jobs in order, on ``workers`` processes when there is enough work."""
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(jobs) < 8:
        return [function(job) for job in _progress(jobs, desc=desc, unit="run")]
    context = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    with context.Pool(workers, initializer=_single_threaded_blas) as pool:
        return list(_progress(pool.imap(function, jobs, chunksize=4), total=len(jobs), desc=desc, unit="run"))


def _single_threaded_blas():
    # One BLAS thread per worker: the workers already fill the cores, and oversubscribed
    # BLAS threads made the parallel stage slower than the serial one (benchmarks/).
    threadpool_limits(1)


def _tare_job(job):
    header, zero, calibration, parameters = job
    try:
        log = read_balance_log(header.path, header)
        result, _ = _loaded_record(log, zero, calibration, parameters)
        return wind_off_tare(result.loads, batch_count=parameters.batch_count), None
    except RawDataError as exc:
        return None, str(exc)


def _wind_on_job(job):
    """Reduce one wind-on run: ``(RunRecord, failure line or None, spectrum or None)``."""
    header, off_header, tare, zero, calibration, parameters, model, want_spectrum = job
    record = RunRecord(
        run_id=header.run_id,
        wind_off_run=header.wind_off_run or "",
        alpha_deg=header.alpha_deg,
        sigma_deg=header.sigma_deg,
        start_s=header.start_s,
        p_atm_pa=header.p_atm_pa,
        t_air_k=header.t_air_k,
    )
    try:
        if tare is None:
            raise RawDataError(header.path, f"its wind-off run {header.wind_off_run!r} is missing; run rejected")
        if isinstance(tare, str):
            raise RawDataError(header.path, f"{tare}; run rejected")
        if abs(off_header.alpha_deg - header.alpha_deg) > 1e-3 or abs((off_header.sigma_deg - header.sigma_deg + 180) % 360 - 180) > 1e-3:
            raise RawDataError(header.path, f"its wind-off run {header.wind_off_run} is at another attitude; run rejected")
        log = read_balance_log(header.path, header)
        result, spikes = _loaded_record(log, zero, calibration, parameters)
        on = wind_on_coefficients(
            result.loads,
            log.q_pa,
            tare,
            reference_area_m2=model.reference_area_m2,
            reference_length_m=model.reference_length_m,
            batch_count=parameters.batch_count,
        )
    except (RawDataError, ValueError) as exc:
        message = str(exc) if isinstance(exc, RawDataError) else f"{header.path}: {exc}; run rejected"
        record.flags |= FLAG_REJECTED
        record.reason = message.split(": ", 1)[-1]
        return record, message, None
    rho = float(air_density(header.p_atm_pa, header.t_air_k))
    record.q_pa = on.q_pa
    record.density_kg_m3 = rho
    record.speed_mps = float(np.sqrt(2 * on.q_pa / rho))
    record.reynolds_number = float(reynolds_number(on.q_pa, header.p_atm_pa, header.t_air_k, model.diameter_m))
    record.coefficients = on.coefficients
    record.coefficients_se = on.coefficients_standard_error
    record.loads = on.loads
    record.loads_se = on.loads_standard_error
    record.spikes = spikes
    record.iterations = result.iterations
    if result.capacity_exceeded:
        record.flags |= FLAG_CAPACITY
    if spikes:
        record.flags |= FLAG_SPIKES
    if zero.extrapolated(log.mid_time_s):
        record.flags |= FLAG_ZERO_EXTRAPOLATED
    spectrum = _spectrum(result.loads - tare.mean, log.sample_rate_hz, header.run_id) if want_spectrum else None
    return record, None, spectrum


def reduce_balance_campaign(raw_dir, campaign: CampaignConfig, calibration: BalanceCalibration, parameters, report, *, workers=None):
    """Reduce every balance log of a campaign; returns the runs Dataset and the inputs read."""
    paths = find_balance_logs(raw_dir)
    if not paths:
        raise RawDataError(Path(raw_dir) / "balance" / "runs", "no balance logs (*.h5)")
    headers = {}
    seen = {}
    refused = []  # (identity, reason) of the logs refused at the header check
    for path in paths:
        try:
            header = read_balance_log_header(path)
        except RawDataError as exc:
            report.fail(str(exc))
            refused.append((read_balance_log_identity(path), exc.reason))
            continue
        if header.run_id in seen:
            report.fail(f"{path}: run_id {header.run_id!r} already used by {seen[header.run_id].name}; ignored")
            continue
        seen[header.run_id] = path
        headers[header.run_id] = header

    # A refused log stays visible: a wind-off (by its kind, or because a wind-on names it)
    # explains its wind-on's rejection; any other, unless a no-load, is a rejected run.
    named_wind_offs = {h.wind_off_run for h in headers.values() if h.kind == "wind_on"}
    refused_wind_off: dict[str, str] = {}
    unreadable: list[RunRecord] = []
    for who, reason in refused:
        if who.kind == "wind_off" or (who.kind == "unknown" and who.run_id in named_wind_offs and who.run_id not in headers):
            refused_wind_off[who.run_id] = f"its wind-off run {who.run_id} ({who.path.name}) could not be read"
        elif who.kind != "no_load":
            unreadable.append(
                RunRecord(run_id=who.run_id, wind_off_run="", alpha_deg=who.alpha_deg, sigma_deg=who.sigma_deg,
                          start_s=who.start_s, flags=FLAG_REJECTED, reason=reason)
            )

    # Electrical zero from the no-load acquisitions.
    zero_ids, zero_times, zero_outputs = [], [], []
    for header in sorted((h for h in headers.values() if h.kind == "no_load"), key=lambda h: h.start_s):
        try:
            log = read_balance_log(header.path, header)
            outputs, _ = _outputs(log, parameters)
        except RawDataError as exc:
            report.fail(str(exc))
            continue
        zero_ids.append(header.run_id)
        zero_times.append(log.mid_time_s)
        zero_outputs.append(outputs.mean(axis=0))
    if not zero_ids:
        raise RawDataError(Path(raw_dir) / "balance" / "runs", "no usable no_load acquisition: the electrical zero is unknown")
    zero = _Zero(np.array(zero_times), np.array(zero_outputs), zero_ids)

    wind_on = sorted((h for h in headers.values() if h.kind == "wind_on"), key=lambda h: h.start_s)
    needed = sorted({h.wind_off_run for h in wind_on} & {k for k, h in headers.items() if h.kind == "wind_off"})
    tare_jobs = [(headers[run_id], zero, calibration, parameters) for run_id in needed]
    tares: dict[str, WindOffTare | str] = dict(refused_wind_off)
    for run_id, (tare, failure) in zip(needed, _map(_tare_job, tare_jobs, workers, "wind-off tares")):
        if failure:
            report.fail(failure)
            tare = f"its wind-off run {run_id} was rejected"
        tares[run_id] = tare

    target = min(wind_on, key=lambda h: np.hypot(h.alpha_deg - SPECTRUM_ATTITUDE_DEG[0], h.sigma_deg - SPECTRUM_ATTITUDE_DEG[1]), default=None)
    jobs = [
        (h, headers.get(h.wind_off_run), tares.get(h.wind_off_run), zero, calibration, parameters, campaign.model, h is target)
        for h in wind_on
    ]
    records: list[RunRecord] = list(unreadable)
    spectrum = None
    for record, failure, run_spectrum in _map(_wind_on_job, jobs, workers, "wind-on runs"):
        records.append(record)
        if failure:
            report.fail(failure)
        if run_spectrum is not None:
            spectrum = run_spectrum
    if len(records) == len(unreadable):
        raise RawDataError(Path(raw_dir) / "balance" / "runs", "no wind_on acquisition could be read")
    records.sort(key=lambda r: (np.isnan(r.start_s), r.start_s, r.run_id))
    ds = runs_dataset(records, zero.times, zero.outputs, zero.run_ids, spectrum)
    planned = [(h.alpha_deg, h.sigma_deg) for h in headers.values() if h.kind == "wind_off"]
    return ds, [headers[k].path for k in headers], planned


def run_tables(raw_dir, out_dir, *, parameters: ReductionParameters = ReductionParameters(), plots: bool = True, workers=None) -> StageReport:
    """Run the balance stage on a campaign folder; see :mod:`pipeline.cli` for the command."""
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    report = StageReport("tables")
    campaign = read_campaign(raw_dir)
    calibration = read_calibration(raw_dir)
    runs, log_paths, planned = reduce_balance_campaign(raw_dir, campaign, calibration, parameters, report, workers=workers)
    inputs = [raw_dir / "campaign.toml", raw_dir / "balance" / "calibration.toml", *log_paths]
    hashes = input_hashes(inputs, raw_dir)
    params = parameters.as_dict()
    model = campaign.model
    runs.attrs.update(
        {
            **cf_global_attrs(
                f"Balance runs of campaign '{campaign.name}': aerodynamic loads and coefficients",
                "six-component strut balance, AIAA R-091 calibration",
                "conventions.md, raw-format.md, interfaces.md of the rugby-tunnel pipeline",
            ),
            "comment": "loads are wind-on minus wind-off at the same attitude, on the ball, tunnel axes, moments about the ball centre",
            "reference_area_m2": model.reference_area_m2,
            "reference_length_m": model.reference_length_m,
            "diameter_m": model.diameter_m,
            **provenance_attrs("tables", hashes, params),
        }
    )
    report.products.append(write_dataset_atomic(runs, out_dir / "balance" / "runs.nc"))
    table = build_coefficient_table(
        runs,
        reference_area_m2=model.reference_area_m2,
        reference_length_m=model.reference_length_m,
        diameter_m=model.diameter_m,
        decimals=parameters.attitude_decimals,
        planned_attitudes_deg=planned,
    )
    table.attrs.update(
        {
            **cf_global_attrs(
                f"Aerodynamic coefficients of the rugby ball against alpha and sigma, campaign '{campaign.name}'",
                "wind-tunnel balance measurements reduced by rugby-tunnel-pipeline",
                "conventions.md of the rugby-tunnel pipeline; the paper's Eqs. 10-13",
            ),
            "comment": "grid points with no valid run are NaN (never filled)",
            **provenance_attrs("tables", hashes, params),
        }
    )
    report.products.append(write_dataset_atomic(table, out_dir / "tables" / "coefficients.nc"))
    valid = int(np.count_nonzero((runs["flags"].values & FLAG_REJECTED) == 0))
    report.figures.update(
        {
            "wind_on_runs": int(runs.sizes["run"]),
            "runs_reduced": valid,
            "runs_rejected": int(runs.sizes["run"]) - valid,
            "table_shape": tuple(int(v) for v in table["CD"].shape),
            "table_nan_points": int(np.isnan(table["CD"].values).sum()),
        }
    )
    if plots:
        from ..qa.balance import balance_figures

        prov = provenance_attrs("tables", hashes, params)
        for name, figure in balance_figures(runs, table).items():
            report.products.append(save_figure(figure, out_dir / "qa" / f"{name}.png", provenance=prov))
    return report
