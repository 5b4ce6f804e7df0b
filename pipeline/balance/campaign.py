"""A balance campaign reduced: the calibration resolved, logs paired, zero interpolated,
every run reduced as one job.

The stage runner (:mod:`pipeline.stages.tables`) only reads the configuration, calls
:func:`reduce_balance_campaign` and writes its products. Each wind-off and wind-on run is a
frozen job (:class:`TareJob`, :class:`WindOnJob`) reduced by a module-level function in a
worker, whose whole record average happens inside the job; results come back as frozen
outcomes in job order, so a parallel run is the serial run.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np
import xarray as xr

from ..config import BalanceCalibration, CalibrationFitParameters, CampaignConfig, ModelConfig, ReductionParameters
from ..errors import RawDataError
from ..io import find_balance_logs, read_balance_log, read_balance_log_header, read_balance_log_identity
from ..io.balance_log import BalanceLog
from ..io.loadings import Loadings, read_loadings
from ..io.run_cache import cache_key, file_identity
from ..parallel import parallel_map
from .air import air_density, reynolds_number
from .axes import tunnel_to_wind_loads
from .bridge import clipped_sample_count, counts_to_mvv
from .calibration_fit import (
    CalibrationCheck,
    CalibrationFit,
    CalibrationFitError,
    fit_forward_calibration,
    fit_summary,
    judge_calibration,
    remove_series_zeros,
)
from .products import RunRecord, runs_dataset
from .reduce import (
    FLAG_CAPACITY,
    FLAG_REJECTED,
    FLAG_SPIKES,
    FLAG_ZERO_EXTRAPOLATED,
    WindOffTare,
    clean_output_rows,
    record_loads,
    wind_off_tare,
    wind_on_coefficients,
)
from .statistics import welch_psd
from .uncertainty import N_PARAMETERS, run_sensitivity
from .zero import interpolate_zero

#: Attitude whose wind-on spectra go into runs.nc: the seam-dominated case of Fig. 5d.
SPECTRUM_ATTITUDE_DEG = (90.0, 60.0)


# --------------------------------------------------------------------------- calibration
@dataclass(frozen=True)
class ResolvedCalibration:
    """The calibration the reduction uses, and where it came from.

    ``used`` is forward or inverse (a "fit" campaign's is the fitted forward model);
    ``given`` is the campaign's own file; with a loading schedule, ``loadings``, the
    zero-corrected ``outputs`` (m, 6) [mV/V], the ``fit`` (form "fit" only) and
    ``judged`` (the used calibration on every point).
    """

    used: BalanceCalibration
    given: BalanceCalibration
    loadings: Loadings | None = None
    outputs: np.ndarray | None = None
    fit: CalibrationFit | None = None
    judged: CalibrationCheck | None = None


def loadings_path(raw_dir, calibration: BalanceCalibration) -> Path:
    """Where a campaign's loading schedule is (``balance/loadings.csv`` unless named)."""
    return Path(raw_dir) / "balance" / (calibration.loadings or "loadings.csv")


def resolve_calibration(raw_dir, given: BalanceCalibration, *, parameters: CalibrationFitParameters = CalibrationFitParameters()) -> ResolvedCalibration:
    """Fit a "fit" calibration to its schedule; judge any calibration on a schedule present.

    Raises
    ------
    RawDataError
        The schedule is missing (form "fit"), unreadable, or cannot be fitted.
    """
    path = loadings_path(raw_dir, given)
    if given.form != "fit" and not path.is_file():
        return ResolvedCalibration(used=given, given=given)
    loadings = read_loadings(path, given.channels)
    try:
        outputs = remove_series_zeros(loadings.series, loadings.loads, loadings.outputs)
        if given.form == "fit":
            fit = fit_forward_calibration(loadings.loads, outputs, ~loadings.check, given.capacity, parameters=parameters)
        else:
            fit = None
    except CalibrationFitError as exc:
        raise RawDataError(path, str(exc)) from None
    used = given if fit is None else replace(given, form="forward", c1=fit.c1, c2=fit.c2, loadings=None)
    if abs(np.linalg.det(np.asarray(used.c1 if used.form == "forward" else used.k1))) < 1e-300:
        raise RawDataError(path, "the fitted C1 is singular")
    judged = judge_calibration(used, loadings.loads, outputs, loadings.check, outlier_mvv=parameters.outlier_mvv)
    if fit is not None:
        used = replace(used, fit=fit_summary(fit, judged, parameters))
    return ResolvedCalibration(used=used, given=given, loadings=loadings, outputs=outputs, fit=fit, judged=judged)


# --------------------------------------------------------------------------- zero
@dataclass(frozen=True)
class ElectricalZero:
    """The no-load acquisitions: mid-times (k,) [s since epoch], mean outputs (k, 6) [mV/V]."""

    times: np.ndarray
    outputs: np.ndarray
    run_ids: tuple[str, ...]

    def at(self, time_s):
        """The zero interpolated linearly in time (held beyond the ends). [mV/V]"""
        return interpolate_zero(time_s, self.times, self.outputs)

    def extrapolated(self, time_s) -> bool:
        return bool(time_s < self.times.min() - 1e-6 or time_s > self.times.max() + 1e-6)


#: Noise floor of the spike test for an outputs log that does not tell its converter's
#: resolution: 1e-6 mV/V, far below any bridge's noise. [mV/V]
UNKNOWN_RESOLUTION_MVV = 1e-6


def clipped_samples(log: BalanceLog) -> int:
    """Samples at the converter's limit: counts at either rail, outputs at ``clip_mv_v``."""
    if log.signal == "counts":
        return clipped_sample_count(log.counts, log.adc_bits)
    clip = float("inf") if log.clip_mv_v is None else log.clip_mv_v
    return int(np.count_nonzero(np.abs(np.asarray(log.outputs_mvv)) >= clip * (1.0 - 1e-12)))


def same_attitude(a: BalanceLog, b: BalanceLog, *, tolerance_deg: float = 1e-3) -> bool:
    """Whether two acquisitions are at one attitude (sigma compared on the circle)."""
    return abs(a.alpha_deg - b.alpha_deg) <= tolerance_deg and abs((a.sigma_deg - b.sigma_deg + 180) % 360 - 180) <= tolerance_deg


def log_output_rows(log: BalanceLog, parameters: ReductionParameters):
    """A log's bridge outputs [mV/V], one bridge a row (6, n), with spikes replaced, and
    the spike count.

    A counts log is converted first; an outputs log (``outputs_mv_v``) is used as it is.
    Either way the spike test runs in mV/V with one converter step as its noise floor, so
    the two give the same numbers for the same signal.

    Raises
    ------
    RawDataError
        A sample at the A/D rail (counts at +-2**15, outputs at ``clip_mv_v``): rejected.
    """
    n_clipped = clipped_samples(log)
    if n_clipped:
        raise RawDataError(log.path, f"{n_clipped} clipped samples (A/D at its rail); run rejected")
    if log.adc_bits and np.all(np.isfinite(log.gain)) and np.isfinite(log.adc_range_v) and np.isfinite(log.excitation_v):
        resolution = counts_to_mvv(np.ones(6), adc_bits=log.adc_bits, adc_range_v=log.adc_range_v, gain=log.gain, excitation_v=log.excitation_v)
    else:
        resolution = UNKNOWN_RESOLUTION_MVV
    if log.signal == "counts":
        counts = np.asarray(log.counts)
        rows = np.empty((counts.shape[1], counts.shape[0]))
        np.multiply(counts.T, resolution[:, None], out=rows)  # counts_to_mvv: one converter step per count
    else:
        rows = np.array(np.asarray(log.outputs_mvv, dtype=float).T, order="C")
    spikes = clean_output_rows(rows, resolution_mvv=resolution, parameters=parameters)
    return rows, spikes


def _loaded_record(log: BalanceLog, zero: ElectricalZero, calibration: BalanceCalibration, parameters: ReductionParameters, *, keep_samples=False):
    rows, spikes = log_output_rows(log, parameters)
    result = record_loads(rows, zero.at(log.mid_time_s), calibration, batch_count=parameters.batch_count, keep_samples=keep_samples)
    if not result.converged:
        raise RawDataError(
            log.path,
            f"calibration iteration did not converge in {calibration.max_iterations} iterations (last change {result.last_change:.3g}); run rejected",
        )
    return result, spikes


# --------------------------------------------------------------------------- jobs
@dataclass(frozen=True)
class ZeroOutcome:
    mean_mvv: np.ndarray | None
    failure: str | None = None


def reduce_zero(header: BalanceLog, parameters: ReductionParameters = ReductionParameters()) -> ZeroOutcome:
    """The mean output of one no-load acquisition: the electrical zero at its time."""
    try:
        log = read_balance_log(header.path, header)
        rows, _ = log_output_rows(log, parameters)
    except RawDataError as exc:
        return ZeroOutcome(None, str(exc))
    return ZeroOutcome(rows.mean(axis=1))


@dataclass(frozen=True)
class TareJob:
    """One wind-off acquisition to average (the model's weight at its attitude)."""

    header: BalanceLog
    zero: ElectricalZero
    calibration: BalanceCalibration
    parameters: ReductionParameters


@dataclass(frozen=True)
class TareOutcome:
    tare: WindOffTare | None
    failure: str | None = None


def reduce_tare(job: TareJob) -> TareOutcome:
    """Average one wind-off record's loads (a worker's task)."""
    try:
        log = read_balance_log(job.header.path, job.header)
        result, _ = _loaded_record(log, job.zero, job.calibration, job.parameters)
    except (RawDataError, ValueError) as exc:
        return TareOutcome(None, str(exc) if isinstance(exc, RawDataError) else f"{job.header.path}: {exc}; run rejected")
    return TareOutcome(wind_off_tare(result))


@dataclass(frozen=True)
class WindOnJob:
    """One wind-on run with everything its reduction needs.

    ``tare`` is the wind-off average, or None when ``tare_problem`` says why there is none
    (missing, unreadable, rejected).
    """

    header: BalanceLog
    wind_off: BalanceLog | None
    tare: WindOffTare | None
    tare_problem: str | None
    zero: ElectricalZero
    calibration: BalanceCalibration
    parameters: ReductionParameters
    model: ModelConfig
    want_spectrum: bool
    with_calibration_sensitivity: bool = False


@dataclass(frozen=True)
class RunOutcome:
    """A wind-on run reduced (or rejected): its record, its failure line, its spectrum."""

    record: RunRecord
    failure: str | None = None
    spectrum: dict | None = None
    calibration_sensitivity: np.ndarray | None = None  # (4, 162), a fitted calibration only


def _spectrum(loads, fs, run_id):
    wind = tunnel_to_wind_loads(loads)
    freq, psd = welch_psd(wind, fs, nperseg=min(4096, wind.shape[0]))
    return {"frequency_hz": freq, "psd": psd.T, "run_id": run_id}


def reduce_wind_on(job: WindOnJob) -> RunOutcome:
    """Reduce one wind-on run to its aerodynamic loads and coefficients (a worker's task)."""
    header = job.header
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
        if job.tare is None:
            raise RawDataError(header.path, f"{job.tare_problem}; run rejected")
        off = job.wind_off
        if off is None or not same_attitude(off, header):
            raise RawDataError(header.path, f"its wind-off run {header.wind_off_run} is at another attitude; run rejected")
        log = read_balance_log(header.path, header)
        result, spikes = _loaded_record(log, job.zero, job.calibration, job.parameters, keep_samples=job.want_spectrum)
        on = wind_on_coefficients(
            result,
            log.q_pa,
            job.tare,
            reference_area_m2=job.model.reference_area_m2,
            reference_length_m=job.model.reference_length_m,
        )
    except (RawDataError, ValueError) as exc:
        message = str(exc) if isinstance(exc, RawDataError) else f"{header.path}: {exc}; run rejected"
        record.flags |= FLAG_REJECTED
        record.reason = message.split(": ", 1)[-1]
        return RunOutcome(record, message)
    rho = float(air_density(header.p_atm_pa, header.t_air_k))
    record.q_pa = on.q_pa
    record.density_kg_m3 = rho
    record.speed_mps = float(np.sqrt(2 * on.q_pa / rho))
    record.reynolds_number = float(reynolds_number(on.q_pa, header.p_atm_pa, header.t_air_k, job.model.diameter_m))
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
    if job.zero.extrapolated(log.mid_time_s):
        record.flags |= FLAG_ZERO_EXTRAPOLATED
    spectrum = _spectrum(result.samples - job.tare.mean, log.sample_rate_hz, header.run_id) if job.want_spectrum else None
    sensitivity = None
    if job.with_calibration_sensitivity and job.tare.regressors is not None:
        sensitivity = run_sensitivity(
            result.regressors,
            job.tare.regressors,
            job.calibration,
            q_pa=on.q_pa,
            reference_area_m2=job.model.reference_area_m2,
            reference_length_m=job.model.reference_length_m,
        )
    return RunOutcome(record, None, spectrum, sensitivity)


# --------------------------------------------------------------------------- the campaign
@dataclass(frozen=True)
class CampaignReduction:
    """Every wind-on run of a campaign, the zero, and what went wrong.

    ``runs`` is the runs.nc Dataset; ``log_paths`` the logs whose header was read;
    ``planned_attitudes_deg`` the wind-off attitudes (so an attitude whose wind-on is
    unreadable keeps its grid point); ``failures`` one line per bad input;
    ``calibration_sensitivity`` (run, 4, 162) each run's coefficient sensitivity to the
    calibration parameters, in the order of ``runs`` (NaN for a rejected run), when asked.
    """

    runs: xr.Dataset
    log_paths: tuple[Path, ...]
    planned_attitudes_deg: tuple[tuple[float, float], ...]
    failures: tuple[str, ...]
    calibration_sensitivity: np.ndarray | None = None


def _progress(desc):
    from tqdm import tqdm

    return lambda iterable, total=None: tqdm(iterable, total=total, disable=None, file=sys.stderr, leave=False, desc=desc, unit="run")


def _calibration_key(calibration: BalanceCalibration) -> bytes:
    parts = [calibration.form, calibration.max_iterations, calibration.tolerance, calibration.misalignment_deg]
    arrays = [calibration.capacity, calibration.model_centre_m] + [a for a in (calibration.c1, calibration.c2, calibration.k1, calibration.k2) if a is not None]
    return repr(parts).encode() + b"".join(np.ascontiguousarray(a, dtype=float).tobytes() for a in arrays)


def _cached_map(function, jobs, keys, cache, *, workers, desc, scheduler=None):
    """``parallel_map`` of the jobs the cache does not already hold (all of them without one)."""
    if cache is None:
        return parallel_map(function, jobs, workers=workers, scheduler=scheduler, chunksize=4, progress=_progress(desc))
    results = [cache.get(key) for key in keys]
    todo = [k for k, r in enumerate(results) if r is None]
    for k, outcome in zip(todo, parallel_map(function, [jobs[k] for k in todo], workers=workers, scheduler=scheduler, chunksize=4, progress=_progress(desc))):
        results[k] = outcome
        cache.put(keys[k], outcome)
    return results


def _header_or_refusal(path):
    """A log's validated header, or the one-line refusal (a job of the header pass)."""
    try:
        return read_balance_log_header(path)
    except RawDataError as exc:
        return exc


def reduce_balance_campaign(
    raw_dir,
    campaign: CampaignConfig,
    calibration: BalanceCalibration,
    parameters: ReductionParameters,
    *,
    workers=None,
    scheduler=None,
    logs=None,
    cache=None,
    calibration_sensitivity: bool = False,
) -> CampaignReduction:
    """Reduce every balance log of a campaign with a forward or inverse ``calibration``.

    Parameters
    ----------
    logs : sequence of Path, optional, keyword-only
        The logs to use (default: every ``balance/runs/*.h5``); ``watch`` passes the
        complete ones.
    cache : pipeline.io.run_cache.RunCache, optional, keyword-only
        Per-run outcomes already computed, keyed by everything a run's reduction depends
        on (the log file, its wind-off average, its interpolated zero, the calibration,
        the parameters): with one, a run is reduced once however often the campaign is.
    calibration_sensitivity : bool, keyword-only
        Also each run's coefficient sensitivity to the calibration's 162 parameters
        (:mod:`pipeline.balance.uncertainty`), for a fitted calibration's common error.

    Raises
    ------
    RawDataError
        No logs, no usable no-load acquisition, or no wind-on run that could be read.
    """
    failures: list[str] = []
    paths = sorted(logs) if logs is not None else find_balance_logs(raw_dir)
    runs_folder = Path(raw_dir) / "balance" / "runs"
    if not paths:
        raise RawDataError(runs_folder, "no balance logs (*.h5)")
    headers: dict[str, BalanceLog] = {}
    refused = []  # (identity, reason) of the logs refused at the header check
    # The header pass is a file open per log: on the parallel map too (its own jobs).
    for path, header in zip(paths, parallel_map(_header_or_refusal, paths, workers=workers, scheduler=scheduler, chunksize=16)):
        if isinstance(header, RawDataError):
            failures.append(str(header))
            refused.append((read_balance_log_identity(path), header.reason))
            continue
        if header.run_id in headers:
            failures.append(f"{path}: run_id {header.run_id!r} already used by {headers[header.run_id].path.name}; ignored")
            continue
        headers[header.run_id] = header

    # A refused log stays visible: a wind-off (by its kind, or because a wind-on names it)
    # explains its wind-on's rejection; any other, unless a no-load, is a rejected run.
    named_wind_offs = {h.wind_off_run for h in headers.values() if h.kind == "wind_on"}
    problems: dict[str, str] = {}
    records: list[RunRecord] = []
    for who, reason in refused:
        if who.kind == "wind_off" or (who.kind == "unknown" and who.run_id in named_wind_offs and who.run_id not in headers):
            problems[who.run_id] = f"its wind-off run {who.run_id} ({who.path.name}) could not be read"
        elif who.kind != "no_load":
            records.append(
                RunRecord(
                    run_id=who.run_id,
                    wind_off_run="",
                    alpha_deg=who.alpha_deg,
                    sigma_deg=who.sigma_deg,
                    start_s=who.start_s,
                    flags=FLAG_REJECTED,
                    reason=reason,
                )
            )
    unreadable = len(records)

    zero_ids, zero_times, zero_outputs = [], [], []
    no_loads = sorted((h for h in headers.values() if h.kind == "no_load"), key=lambda h: h.start_s)
    zero_keys = [cache_key("zero", file_identity(h.path), parameters) for h in no_loads]
    for header, outcome in zip(no_loads, _cached_map(partial(reduce_zero, parameters=parameters), no_loads, zero_keys, cache, workers=1, desc="no-load zeros")):
        if outcome.failure:
            failures.append(outcome.failure)
            continue
        zero_ids.append(header.run_id)
        zero_times.append(header.mid_time_s)
        zero_outputs.append(outcome.mean_mvv)
    if not zero_ids:
        raise RawDataError(runs_folder, "no usable no_load acquisition: the electrical zero is unknown")
    zero = ElectricalZero(np.array(zero_times), np.array(zero_outputs), tuple(zero_ids))

    wind_on = sorted((h for h in headers.values() if h.kind == "wind_on"), key=lambda h: h.start_s)
    needed = sorted({str(h.wind_off_run) for h in wind_on} & {k for k, h in headers.items() if h.kind == "wind_off"})
    tare_jobs = [TareJob(headers[run_id], zero, calibration, parameters) for run_id in needed]
    calibration_key = _calibration_key(calibration)
    tare_keys = [cache_key("tare", file_identity(j.header.path), zero.at(j.header.mid_time_s).tobytes(), calibration_key, parameters) for j in tare_jobs]
    tares: dict[str, WindOffTare] = {}
    for run_id, outcome in zip(needed, _cached_map(reduce_tare, tare_jobs, tare_keys, cache, workers=workers, scheduler=scheduler, desc="wind-off tares")):
        if outcome.failure:
            failures.append(outcome.failure)
            problems[run_id] = f"its wind-off run {run_id} was rejected"
        else:
            tares[run_id] = outcome.tare

    target = min(wind_on, key=lambda h: np.hypot(h.alpha_deg - SPECTRUM_ATTITUDE_DEG[0], h.sigma_deg - SPECTRUM_ATTITUDE_DEG[1]), default=None)
    jobs = [
        WindOnJob(
            header=h,
            wind_off=headers.get(str(h.wind_off_run)),
            tare=tares.get(str(h.wind_off_run)),
            tare_problem=problems.get(str(h.wind_off_run), f"its wind-off run {h.wind_off_run!r} is missing"),
            zero=zero,
            calibration=calibration,
            parameters=parameters,
            model=campaign.model,
            want_spectrum=h is target,
            with_calibration_sensitivity=calibration_sensitivity,
        )
        for h in wind_on
    ]
    wind_on_keys = [
        cache_key(
            "wind_on",
            file_identity(j.header.path),
            None if j.wind_off is None else (file_identity(j.wind_off.path), j.wind_off.alpha_deg, j.wind_off.sigma_deg),
            b"" if j.tare is None else j.tare.mean.tobytes() + j.tare.standard_error.tobytes(),
            j.tare_problem,
            zero.at(j.header.mid_time_s).tobytes(),
            zero.extrapolated(j.header.mid_time_s),
            calibration_key,
            parameters,
            j.model,
            j.want_spectrum,
            j.with_calibration_sensitivity,
        )
        for j in jobs
    ]
    spectrum = None
    sensitivities = {}
    for outcome in _cached_map(reduce_wind_on, jobs, wind_on_keys, cache, workers=workers, scheduler=scheduler, desc="wind-on runs"):
        records.append(outcome.record)
        if outcome.failure:
            failures.append(outcome.failure)
        if outcome.spectrum is not None:
            spectrum = outcome.spectrum
        if outcome.calibration_sensitivity is not None:
            sensitivities[outcome.record.run_id] = outcome.calibration_sensitivity
    if len(records) == unreadable:
        raise RawDataError(runs_folder, "no wind_on acquisition could be read")
    records.sort(key=lambda r: (np.isnan(r.start_s), r.start_s, r.run_id))
    runs = runs_dataset(records, zero.times, zero.outputs, zero.run_ids, spectrum)
    planned = tuple((h.alpha_deg, h.sigma_deg) for h in headers.values() if h.kind == "wind_off")
    sensitivity = None
    if calibration_sensitivity:
        sensitivity = np.full((len(records), 4, N_PARAMETERS), np.nan)
        for k, r in enumerate(records):
            if r.run_id in sensitivities:
                sensitivity[k] = sensitivities[r.run_id]
    return CampaignReduction(runs, tuple(h.path for h in headers.values()), planned, tuple(failures), sensitivity)
