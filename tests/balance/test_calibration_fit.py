"""The calibration fit and its math-model selection, on schedules with a known truth."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.balance.calibration_fit import (
    TERM_NAMES,
    CalibrationFitError,
    fit_bridge,
    fit_forward_calibration,
    judge_calibration,
    regressors,
    remove_series_zeros,
    variance_inflation,
)
from pipeline.balance.loads import calibration_outputs, inverse_loads, loads_from_outputs
from pipeline.config import BalanceCalibration, CalibrationFitParameters
from pipeline.virtual_tunnel.balance import NEVER_COMBINED, loading_schedule, make_rig

CAPACITY = np.array([60.0, 60.0, 60.0, 3.0, 3.0, 3.0])


def _rig():
    return make_rig(np.random.default_rng([20261215, 0]))


def _schedule(noise_mvv, seed=20261215, never_combined=NEVER_COMBINED):
    rig = _rig()
    rows = loading_schedule(rig, np.random.default_rng(seed), noise_mvv=noise_mvv, never_combined=never_combined)
    series = np.array([r[0] for r in rows])
    check = np.array([r[2] == "true" for r in rows])
    loads = np.array([r[3:9] for r in rows], dtype=float)
    outputs = np.array([r[9:] for r in rows], dtype=float)
    return rig, series, check, loads, outputs


def _calibration(**matrices):
    return BalanceCalibration(
        channels=tuple(f"B{k}" for k in range(1, 7)),
        loads=("Fx", "Fy", "Fz", "Mx", "My", "Mz"),
        capacity=CAPACITY,
        max_iterations=50,
        tolerance=1e-12,
        model_centre_m=np.zeros(3),
        misalignment_deg=(0.0, 0.0, 0.0),
        **matrices,
    )


def test_noise_free_schedule_recovers_the_truth_but_the_uncombined_pair():
    # Truth: the virtual balance. With no noise every exercised term is significant, and
    # the pair the rig never combines is dropped as not determinable, never fitted.
    rig, series, check, loads, outputs = _schedule(noise_mvv=0.0)
    relative = remove_series_zeros(series, loads, outputs)
    fit = fit_forward_calibration(loads, relative, ~check, rig.capacity, parameters=CalibrationFitParameters(t_limit=0.0))
    np.testing.assert_allclose(fit.c1, rig.c1, rtol=1e-9, atol=1e-12)
    uncombined = 6 + list(TERM_NAMES[6:]).index("Fx*Mz")
    for k, bridge in enumerate(fit.bridges):
        assert not bridge.kept[uncombined]
        assert "never combines" in bridge.dropped[uncombined]
        others = [j for j in range(6, 27) if j != uncombined]
        np.testing.assert_allclose(bridge.coefficients[others], np.concatenate([rig.c1[k], rig.c2[k]])[others], rtol=1e-6, atol=1e-12)


def test_series_zeros_are_removed_per_series():
    rng = np.random.default_rng(3)
    loads = np.array([[0, 0, 0, 0, 0, 0], [10, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 5, 0, 0, 0, 0]], dtype=float)
    offsets = rng.normal(size=(2, 6))
    outputs = np.array([offsets[0], offsets[0] + 1.0, offsets[1], offsets[1] + 2.0])
    relative = remove_series_zeros(["a", "a", "b", "b"], loads, outputs)
    np.testing.assert_allclose(relative, [[0] * 6, [1] * 6, [0] * 6, [2] * 6], atol=1e-12)
    with pytest.raises(CalibrationFitError, match="series b has no zero-load point"):
        remove_series_zeros(["a", "a", "b", "b"], loads[[0, 1, 1, 3]], outputs)


def test_variance_inflation_of_a_near_combination():
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=(2, 200))
    vif = variance_inflation(np.column_stack([x, y, x + 1e-3 * y]))
    assert vif[0] > 1e5 and vif[2] > 1e5
    assert variance_inflation(np.column_stack([x, y]))[0] < 1.2  # independent: about 1


def test_a_one_sided_schedule_cannot_separate_f_from_f_squared():
    # Loads applied in one direction only (0 to +capacity): F and F^2 are nearly a
    # combination of each other (VIF above 10), so F^2 is dropped as not determinable.
    levels = np.linspace(0.0, 1.0, 11) * CAPACITY[0]
    loads = np.zeros((11 * 6, 6))
    for i in range(6):
        loads[11 * i : 11 * (i + 1), i] = levels * CAPACITY[i] / CAPACITY[0]
    y = regressors(loads) @ np.concatenate([np.full(6, 0.025), np.full(21, 1e-6)])
    bridge = fit_bridge(regressors(loads), y, CAPACITY, CalibrationFitParameters())
    squares = [6 + list(TERM_NAMES[6:]).index(f"{n}*{n}") for n in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    assert all(not bridge.kept[j] and "VIF" in bridge.dropped[j] for j in squares), bridge.dropped


def test_an_absent_term_is_dropped_as_not_significant():
    # The truth has no Fx*Fx term on bridge 0; with noise, the fit must not keep one.
    rig, series, check, loads, outputs = _schedule(noise_mvv=0.4e-3)
    c2 = rig.c2.copy()
    c2[0, 0] = 0.0
    clean = calibration_outputs(loads, rig.c1, c2) + np.random.default_rng(9).normal(0.0, 0.4e-3, outputs.shape)
    fit = fit_forward_calibration(loads, clean, ~check, rig.capacity)
    assert not fit.bridges[0].kept[6]
    assert "not significant" in fit.bridges[0].dropped[6]


def test_too_few_points_or_an_unloaded_component_are_refused():
    loads = np.zeros((4, 6))
    loads[1:, 0] = [10.0, 20.0, 30.0]
    with pytest.raises(CalibrationFitError, match="never loads Fy"):
        fit_forward_calibration(loads, loads * 0.02, np.ones(4, bool), CAPACITY)


def test_inverse_form_is_evaluated_without_iteration():
    rng = np.random.default_rng(11)
    k1 = np.eye(6) * 40.0 + rng.normal(0, 0.5, (6, 6))
    k2 = rng.normal(0, 1e-2, (6, 21))
    r = rng.normal(0, 0.5, (50, 6))
    expected = r @ k1.T + np.array([[ri[i] * ri[j] for i, j in zip(*np.triu_indices(6))] for ri in r]) @ k2.T
    np.testing.assert_allclose(inverse_loads(r, k1, k2), expected, rtol=1e-12)
    solution = loads_from_outputs(r, _calibration(form="inverse", k1=k1, k2=k2))
    assert solution.iterations == 1 and solution.converged.all()


def test_judging_the_true_calibration_on_a_clean_schedule_gives_zero_residuals():
    rig, series, check, loads, outputs = _schedule(noise_mvv=0.0)
    relative = remove_series_zeros(series, loads, outputs)
    judged = judge_calibration(_calibration(form="forward", c1=rig.c1, c2=rig.c2), loads, relative, check)
    assert np.abs(judged.residual_pct).max() < 1e-6
    assert not judged.outlier.any()
