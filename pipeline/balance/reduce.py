"""One acquisition from counts to loads about the ball's centre, and a wind-on run to
coefficients. Pure functions on arrays; :mod:`pipeline.stages.tables` feeds them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import BalanceCalibration, ReductionParameters
from .axes import balance_to_ball_centre_matrix, misalignment_rotation, tunnel_to_wind_loads
from .bridge import despike_rows
from .loads import loads_from_output_rows
from .statistics import batch_means, ratio_standard_error, standard_error_from_batches
from .uncertainty import mean_regressors

#: Flag bits of a reduced run (CF ``flag_masks``).
FLAG_CAPACITY = 1
FLAG_ZERO_EXTRAPOLATED = 2
FLAG_SPIKES = 4
FLAG_REJECTED = 8
FLAG_MEANINGS = "capacity_exceeded zero_extrapolated spikes_replaced rejected"

LOAD_NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
COEFFICIENT_NAMES = ("CD", "CL", "CY", "CM")


@dataclass(frozen=True)
class RecordLoads:
    """One acquisition's loads after zero removal, inversion and axis transfer, as the
    record averages the reduction needs (the samples themselves only when asked).

    Attributes
    ----------
    mean : (6,) ndarray
        Mean ``Fx Fy Fz Mx My Mz`` on the ball in tunnel axes, moments about its centre.
        [N, N m]
    batch_means : (m, 6) ndarray
        The same for ``m`` equal consecutive batches of the record
        (:func:`pipeline.balance.statistics.batch_means`). [N, N m]
    iterations : int
        Calibration iterations needed.
    converged : bool
        Every sample met the calibration tolerance.
    last_change : float
        Largest load change in the last iteration. [N, N m]
    capacity_exceeded : bool
        Some sample exceeded a component's rated capacity (balance axes).
    regressors : (27,) ndarray
        The record's averaged calibration regressors ``[mean F, mean H(F)]``, balance axes
        (:func:`pipeline.balance.uncertainty.mean_regressors`).
    samples : (n, 6) ndarray or None
        Every sample's loads (tunnel axes, ball centre), if asked for. [N, N m]
    """

    mean: np.ndarray
    batch_means: np.ndarray
    iterations: int
    converged: bool
    last_change: float
    capacity_exceeded: bool
    regressors: np.ndarray
    samples: np.ndarray | None = None


def clean_output_rows(output_rows, *, resolution_mvv, parameters: ReductionParameters) -> int:
    """Replace single-sample spikes in bridge outputs one bridge a row (6, n) [mV/V], in
    place; returns the number replaced.

    ``resolution_mvv`` (scalar or (6,)) is one step of the converter in mV/V: the smallest
    noise level the spike test assumes, so a quantised, nearly constant record is not
    flagged at every step.
    """
    channel, _ = despike_rows(output_rows, threshold=parameters.spike_threshold, window=parameters.spike_window, floor=resolution_mvv)
    return int(channel.size)


def record_loads(output_rows, zero_mvv, calibration: BalanceCalibration, *, batch_count: int = 20, keep_samples: bool = False) -> RecordLoads:
    """Bridge outputs of a loaded record -> loads on the ball about its centre, tunnel axes.

    The axis transfer is linear, so it is applied to the record's means and batch means,
    not to every sample (the same numbers, to rounding).

    Parameters
    ----------
    output_rows : (6, n) ndarray
        Bridge outputs, spikes removed, one bridge a row. [mV/V]
    zero_mvv : (6,) ndarray
        Electrical zero at the record's time. [mV/V]
    calibration : BalanceCalibration
    batch_count : int, keyword-only
        Batches of :attr:`RecordLoads.batch_means`.
    keep_samples : bool, keyword-only
        Also return every sample's loads (for a spectrum).

    Raises
    ------
    ValueError
        Fewer samples than batches.
    """
    rows = np.asarray(output_rows, dtype=float) - np.asarray(zero_mvv, dtype=float)[:, None]
    solution = loads_from_output_rows(rows, calibration)
    loads = solution.loads  # (6, n), balance axes
    over = np.any(np.abs(loads).max(axis=1) > calibration.capacity) if loads.shape[1] else False
    rotation = misalignment_rotation(*np.radians(calibration.misalignment_deg))
    transfer = balance_to_ball_centre_matrix(rotation, calibration.model_centre_m)
    batches = batch_means(loads, batch_count=batch_count, axis=1)  # (m, 6)
    return RecordLoads(
        mean=transfer @ loads.mean(axis=1),
        batch_means=batches @ transfer.T,
        iterations=solution.iterations,
        converged=bool(np.all(solution.converged)),
        last_change=solution.last_change,
        capacity_exceeded=bool(over),
        regressors=mean_regressors(loads.T),
        samples=(transfer @ loads).T if keep_samples else None,
    )


@dataclass(frozen=True)
class WindOffTare:
    """Mean loads of a wind-off record (the model's weight at that attitude).

    ``mean`` and ``standard_error`` are (6,) tunnel-axis loads about the ball centre;
    ``regressors`` the record's averaged calibration regressors (27,), if known.
    """

    mean: np.ndarray
    standard_error: np.ndarray
    regressors: np.ndarray | None = None


def wind_off_tare(record: RecordLoads) -> WindOffTare:
    """Mean and batch-means standard error of a wind-off record's loads."""
    return WindOffTare(record.mean, standard_error_from_batches(record.batch_means), record.regressors)


@dataclass(frozen=True)
class WindOnResult:
    """Aerodynamic loads and coefficients of one wind-on run.

    Attributes
    ----------
    loads, loads_standard_error : (6,) ndarray
        Aerodynamic ``Fx..Mz`` (tunnel axes, ball centre) and their standard errors. [N, N m]
    coefficients, coefficients_standard_error : (4,) ndarray
        ``CD CL CY CM`` and their standard errors.
    q_pa : float
        Mean dynamic pressure. [Pa]
    """

    loads: np.ndarray
    loads_standard_error: np.ndarray
    coefficients: np.ndarray
    coefficients_standard_error: np.ndarray
    q_pa: float


def wind_on_coefficients(on: RecordLoads, q_pa, tare: WindOffTare, *, reference_area_m2, reference_length_m) -> WindOnResult:
    """Wind-on minus wind-off, and coefficients with standard errors.

    Each coefficient is a ratio of means (load over ``q S`` or ``q S l`` of the same record)
    whose error comes from batch means of the linearised record
    (:func:`pipeline.balance.statistics.ratio_standard_error`), so the autocorrelation of
    turbulence, shedding and the mount mode is accounted for; the tare's own error is added
    in quadrature.

    Parameters
    ----------
    on : RecordLoads
        The wind-on record's loads about the ball centre, tunnel axes.
    q_pa : (n,) ndarray
        Dynamic pressure on the same clock. [Pa]
    tare : WindOffTare
        The wind-off loads of the same attitude.
    reference_area_m2, reference_length_m : float
        ``S`` [m^2] and ``l`` [m].
    """
    q = np.asarray(q_pa, dtype=float)
    q_mean = float(q.mean())
    if not q_mean > 0:
        raise ValueError("wind-on record with no dynamic pressure")
    q_batches = batch_means(q, batch_count=on.batch_means.shape[0])
    reference = reference_area_m2 * np.array([1, 1, 1, reference_length_m, reference_length_m, reference_length_m])
    aero_mean = on.mean - tare.mean
    aero_batches = on.batch_means - tare.mean
    ratio, ratio_se = ratio_standard_error(aero_mean / reference, aero_batches / reference, q_mean, q_batches)
    ratio_se = np.hypot(ratio_se, tare.standard_error / reference / q_mean)
    loads_se = np.hypot(standard_error_from_batches(aero_batches), tare.standard_error)
    coefficients = tunnel_to_wind_loads(ratio)
    coefficients_se = np.abs(tunnel_to_wind_loads(ratio_se))
    return WindOnResult(
        loads=aero_mean,
        loads_standard_error=loads_se,
        coefficients=coefficients,
        coefficients_standard_error=coefficients_se,
        q_pa=q_mean,
    )
