"""Paint calibration fit and the two-temperature Stern-Volmer inversion."""

import numpy as np
import pytest

from pipeline.psp.calibration import CalibrationFitError, fit_paint_calibration, stern_volmer_pressure
from pipeline.virtual_tunnel.psp import intensity_ratio_to_ref, paint_a, paint_b, paint_calibration_rows

P_REF, T_REF = 101325.0, 293.15


def _fit(noise=0.0):
    rows = np.array(paint_calibration_rows(np.random.default_rng(20261214), noise=noise))
    return fit_paint_calibration(rows[:, 0], rows[:, 1], rows[:, 2], p_ref_pa=P_REF, t_ref_k=T_REF)


def test_fit_recovers_the_stand_in_paint():
    # reference-model.md: A = 0.20 + 0.0030 (T - T_ref), B = 0.80 + 0.0020 (T - T_ref).
    cal = _fit(noise=0.0)
    for t in (285.0, 293.15, 301.0):
        assert cal.a(t) == pytest.approx(float(paint_a(t)), abs=1e-9)
        assert cal.b(t) == pytest.approx(float(paint_b(t)), abs=1e-9)
    assert cal.i_ref == pytest.approx(40000.0, rel=1e-9)
    noisy = _fit(noise=0.0005)
    assert noisy.residual_rms == pytest.approx(0.0005, rel=0.4)
    assert abs(noisy.a(T_REF) - 0.2) < 2e-3


def test_inversion_with_a_temperature_rise():
    cal = _fit()
    p_off, t_off, t_on = 101320.0, 293.4, 294.1
    p_true = np.linspace(97000.0, 103000.0, 13)
    ratio = intensity_ratio_to_ref(p_off, t_off) / intensity_ratio_to_ref(p_true, t_on)
    p = stern_volmer_pressure(ratio, cal, p_wind_off_pa=p_off, t_wind_off_k=t_off, t_wind_on_k=t_on)
    np.testing.assert_allclose(p, p_true, atol=1e-6)
    # Regression with a reason: ignoring the 0.7 K rise (a single-temperature Stern-Volmer)
    # is worth about 0.4 C_P per kelvin at q = 1.5 kPa (reference-model.md).
    wrong = stern_volmer_pressure(ratio, cal, p_wind_off_pa=p_off, t_wind_off_k=t_off, t_wind_on_k=t_off)
    assert np.mean(np.abs(wrong - p_true)) / 1500.0 > 0.2


def test_unfittable_tables_are_refused():
    with pytest.raises(CalibrationFitError):
        fit_paint_calibration([293.15, 293.15, 293.15], [9e4, 1e5, 1.1e5], [1.0, 0.9, 0.8], p_ref_pa=P_REF, t_ref_k=T_REF)
    with pytest.raises(CalibrationFitError):
        fit_paint_calibration([280.0, 290.0], [9e4, 9e4], [1.0, 0.9], p_ref_pa=P_REF, t_ref_k=T_REF)


def test_flat_field_gain_normalises_the_lit_pixels():
    from pipeline.psp.reduce import flat_field_gain

    rng = np.random.default_rng(20261214)
    response = 1.0 + rng.normal(0.0, 0.02, (64, 64))
    flat = 30000.0 * response
    flat[:8] = 5.0  # an unlit band stays at gain 1
    gain = flat_field_gain(flat)
    np.testing.assert_allclose(gain[8:] * np.median(response[8:]), response[8:], rtol=1e-12)
    assert np.all(gain[:8] == 1.0)
