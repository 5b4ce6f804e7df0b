"""One acquisition from counts to loads about the ball's centre, and a wind-on run to
coefficients. Pure functions on arrays; :mod:`pipeline.stages.tables` feeds them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import BalanceCalibration, ReductionParameters
from .axes import balance_to_tunnel, misalignment_rotation, moments_to_ball_centre, tunnel_to_wind_loads
from .bridge import replace_spikes
from .loads import loads_from_outputs
from .statistics import batch_means_standard_error, ratio_mean_and_standard_error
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
    """Loads of one acquisition after zero removal, inversion and axis transfer.

    Attributes
    ----------
    loads : (n, 6) ndarray
        ``Fx Fy Fz Mx My Mz`` on the ball in tunnel axes, moments about its centre. [N, N m]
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
    """

    loads: np.ndarray
    iterations: int
    converged: bool
    last_change: float
    capacity_exceeded: bool
    regressors: np.ndarray


def clean_outputs(outputs_mvv, *, resolution_mvv, parameters: ReductionParameters):
    """Bridge outputs [mV/V] with single-sample spikes replaced; returns ``(outputs, n_spikes)``.

    ``resolution_mvv`` (scalar or (6,)) is one step of the converter in mV/V: the smallest
    noise level the spike test assumes, so a quantised, nearly constant record is not
    flagged at every step.
    """
    cleaned, mask = replace_spikes(outputs_mvv, threshold=parameters.spike_threshold, window=parameters.spike_window, floor=resolution_mvv)
    return cleaned, int(np.count_nonzero(mask))


def record_loads(outputs_mvv, zero_mvv, calibration: BalanceCalibration) -> RecordLoads:
    """Bridge outputs of a loaded record -> loads on the ball about its centre, tunnel axes.

    Parameters
    ----------
    outputs_mvv : (n, 6) ndarray
        Bridge outputs, spikes removed. [mV/V]
    zero_mvv : (6,) ndarray
        Electrical zero at the record's time. [mV/V]
    calibration : BalanceCalibration
    """
    solution = loads_from_outputs(np.asarray(outputs_mvv) - zero_mvv, calibration)
    over = np.any(np.abs(solution.loads) > calibration.capacity)
    rotation = misalignment_rotation(*np.radians(calibration.misalignment_deg))
    tunnel = moments_to_ball_centre(balance_to_tunnel(solution.loads, rotation), calibration.model_centre_m)
    return RecordLoads(
        loads=tunnel,
        iterations=solution.iterations,
        converged=bool(np.all(solution.converged)),
        last_change=solution.last_change,
        capacity_exceeded=bool(over),
        regressors=mean_regressors(solution.loads),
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


def wind_off_tare(loads, *, batch_count=20, regressors=None) -> WindOffTare:
    """Mean and batch-means standard error of a wind-off record's loads (n, 6)."""
    loads = np.asarray(loads, dtype=float)
    return WindOffTare(loads.mean(axis=0), batch_means_standard_error(loads, batch_count=batch_count), regressors)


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


def wind_on_coefficients(on_loads, q_pa, tare: WindOffTare, *, reference_area_m2, reference_length_m, batch_count=20) -> WindOnResult:
    """Wind-on minus wind-off, and coefficients with standard errors.

    Each coefficient is a ratio of means (load over ``q S`` or ``q S l`` of the same record)
    whose error comes from batch means of the linearised record, so the autocorrelation of
    turbulence, shedding and the mount mode is accounted for; the tare's own error is added
    in quadrature.

    Parameters
    ----------
    on_loads : (n, 6) ndarray
        Wind-on loads about the ball centre, tunnel axes. [N, N m]
    q_pa : (n,) ndarray
        Dynamic pressure on the same clock. [Pa]
    tare : WindOffTare
        The wind-off loads of the same attitude.
    reference_area_m2, reference_length_m : float
        ``S`` [m^2] and ``l`` [m].
    """
    aero = np.asarray(on_loads, dtype=float) - tare.mean
    q = np.asarray(q_pa, dtype=float)
    q_mean = float(q.mean())
    if not q_mean > 0:
        raise ValueError("wind-on record with no dynamic pressure")
    reference = reference_area_m2 * np.array([1, 1, 1, reference_length_m, reference_length_m, reference_length_m])
    ratio, ratio_se = ratio_mean_and_standard_error(aero / reference, q, batch_count=batch_count)
    ratio_se = np.hypot(ratio_se, tare.standard_error / reference / q_mean)
    loads_se = np.hypot(batch_means_standard_error(aero, batch_count=batch_count), tare.standard_error)
    coefficients = tunnel_to_wind_loads(ratio)
    coefficients_se = np.abs(tunnel_to_wind_loads(ratio_se))
    return WindOnResult(
        loads=aero.mean(axis=0),
        loads_standard_error=loads_se,
        coefficients=coefficients,
        coefficients_standard_error=coefficients_se,
        q_pa=q_mean,
    )
