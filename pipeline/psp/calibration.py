"""Paint calibration: Stern-Volmer with temperature-dependent coefficients."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PaintCalibration:
    """``I_ref / I = A(T) + B(T) P / P_ref`` with A, B polynomials in ``T - T_ref``.

    ``a_coefficients`` and ``b_coefficients`` are highest power first (``numpy.polyval``);
    ``residual_rms`` is the RMS of ``I_ref / I`` over the chamber rows (dimensionless).
    """

    a_coefficients: np.ndarray
    b_coefficients: np.ndarray
    p_ref_pa: float
    t_ref_k: float
    i_ref: float
    residuals: np.ndarray
    residual_rms: float

    def a(self, t_k):
        return np.polyval(self.a_coefficients, np.asarray(t_k) - self.t_ref_k)

    def b(self, t_k):
        return np.polyval(self.b_coefficients, np.asarray(t_k) - self.t_ref_k)


class CalibrationFitError(ValueError):
    """The chamber data do not determine A(T) and B(T)."""


def fit_paint_calibration(temperature_k, pressure_pa, intensity, *, p_ref_pa, t_ref_k, degree=2) -> PaintCalibration:
    """Fit A(T), B(T) to calibration-chamber data.

    At each chamber temperature ``1/I`` is linear in ``P`` (``1/I = (A + B P/P_ref)/I_ref``);
    the line at ``T_ref`` (interpolated in T when no row lies there) gives ``I_ref``, and
    the scaled intercepts and slopes of all temperatures are fitted by polynomials.

    Raises
    ------
    CalibrationFitError
        Fewer than two pressures at a temperature, too few temperatures for ``degree``, or
        a non-physical fit.
    """
    t = np.asarray(temperature_k, dtype=float)
    p = np.asarray(pressure_pa, dtype=float)
    i = np.asarray(intensity, dtype=float)
    temps = np.unique(np.round(t, 3))
    intercepts, slopes, used = [], [], []
    for tk in temps:
        sel = np.isclose(t, tk, atol=1e-3)
        if np.unique(p[sel]).size < 2:
            continue
        slope, intercept = np.polyfit(p[sel] / p_ref_pa, 1.0 / i[sel], 1)
        intercepts.append(intercept)
        slopes.append(slope)
        used.append(tk)
    temperatures = np.array(used)
    if temperatures.size < 2:
        raise CalibrationFitError("fewer than two temperatures with two or more pressures each")
    degree = min(degree, temperatures.size - 1)
    fa = np.polyfit(temperatures - t_ref_k, intercepts, degree)
    fb = np.polyfit(temperatures - t_ref_k, slopes, degree)
    inv_i_ref = np.polyval(fa, 0.0) + np.polyval(fb, 0.0)
    if not inv_i_ref > 0:
        raise CalibrationFitError("the fit gives a non-positive reference intensity")
    i_ref = 1.0 / inv_i_ref
    a_coef, b_coef = fa * i_ref, fb * i_ref
    model = np.polyval(a_coef, t - t_ref_k) + np.polyval(b_coef, t - t_ref_k) * p / p_ref_pa
    residuals = i_ref / i - model
    if not np.all(np.polyval(b_coef, temperatures - t_ref_k) > 0):
        raise CalibrationFitError("B(T) is not positive: the paint shows no pressure sensitivity")
    return PaintCalibration(a_coef, b_coef, float(p_ref_pa), float(t_ref_k), float(i_ref), residuals, float(np.sqrt(np.mean(residuals**2))))


def stern_volmer_pressure(ratio_off_on, calibration: PaintCalibration, *, p_wind_off_pa, t_wind_off_k, t_wind_on_k):
    """Wind-on pressure from the wind-off / wind-on intensity ratio.

    Dividing the calibration law at the wind-on state by that at the wind-off state
    cancels ``I_ref`` (and the light and paint thickness, pixel by pixel)::

        I_off / I_on = (A(T_on) + B(T_on) P_on / P_ref) / (A(T_off) + B(T_off) P_off / P_ref)

    Parameters
    ----------
    ratio_off_on : array_like
        ``I_off / I_on``, dark-subtracted and registered. [1]
    p_wind_off_pa : float
        Pressure on the model when the wind-off images were taken. [Pa]
    t_wind_off_k, t_wind_on_k : float
        Surface temperatures at wind-off and wind-on. [K]

    Returns
    -------
    ndarray
        Wind-on surface pressure. [Pa]
    """
    c = calibration
    off_term = c.a(t_wind_off_k) + c.b(t_wind_off_k) * p_wind_off_pa / c.p_ref_pa
    return c.p_ref_pa / c.b(t_wind_on_k) * (np.asarray(ratio_off_on, dtype=float) * off_term - c.a(t_wind_on_k))
