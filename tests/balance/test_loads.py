"""AIAA R-091 inversion: round trips against an independent forward model."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline.balance.loads import calibration_outputs, load_products, solve_balance_loads
from pipeline.virtual_tunnel.balance import forward_calibration, make_rig

RIG = make_rig(np.random.default_rng(20261214))


def test_load_products_order_is_the_raw_format_one():
    # raw-format.md: (0,0) (0,1) ... (0,5) (1,1) (1,2) ... (5,5)
    f = np.arange(1.0, 7.0)
    expected = [f[i] * f[j] for i in range(6) for j in range(i, 6)]
    np.testing.assert_array_equal(load_products(f), expected)


def test_forward_models_agree():
    loads = np.random.default_rng(1).uniform(-1, 1, (50, 6)) * RIG.capacity
    np.testing.assert_allclose(calibration_outputs(loads, RIG.c1, RIG.c2), forward_calibration(loads, RIG.c1, RIG.c2), rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, (7, 6), elements=st.floats(-1.0, 1.0)))
def test_inversion_recovers_loads_within_capacity(unit_loads):
    loads = unit_loads * RIG.capacity
    outputs = forward_calibration(loads, RIG.c1, RIG.c2)
    solution = solve_balance_loads(outputs, RIG.c1, RIG.c2, max_iterations=50, tolerance=1e-10)
    assert solution.converged.all()
    np.testing.assert_allclose(solution.loads, loads, atol=1e-8)


def test_second_order_terms_matter():
    # A linear-only inversion would be wrong by far more than the tolerance: the test
    # proves the iteration does real work.
    loads = np.array([[40.0, -30.0, 50.0, 2.0, -2.5, 1.5]])
    outputs = forward_calibration(loads, RIG.c1, RIG.c2)
    linear = outputs @ np.linalg.inv(RIG.c1).T
    assert np.max(np.abs(linear - loads)) > 1e-3
    solution = solve_balance_loads(outputs, RIG.c1, RIG.c2)
    np.testing.assert_allclose(solution.loads, loads, atol=1e-8)


def test_a_record_starts_from_its_linearised_mean():
    # Samples scattered about a mean load: the iteration starts from the mean's fixed point
    # plus the linear response to each sample's departure, which saves iterations over the
    # textbook start F = C1^-1 r and reaches the same loads.
    rng = np.random.default_rng(20261215)
    loads = np.array([40.0, -30.0, 50.0, 2.0, -2.5, 1.5]) + rng.normal(0, [2, 2, 2, 0.1, 0.1, 0.1], (4000, 6))
    outputs = calibration_outputs(loads, RIG.c1, RIG.c2)
    solution = solve_balance_loads(outputs, RIG.c1, RIG.c2, tolerance=1e-10)
    np.testing.assert_allclose(solution.loads, loads, atol=1e-8)
    b = outputs @ np.linalg.inv(RIG.c1).T
    a = np.linalg.inv(RIG.c1) @ RIG.c2
    f, textbook = b, 0
    while True:
        textbook += 1
        updated = b - load_products(f) @ a.T
        change, f = np.max(np.abs(updated - f)), updated
        if change < 1e-10:
            break
    assert solution.iterations < textbook


def test_non_convergence_is_reported():
    # Second-order terms as large as the linear ones make the fixed point iteration diverge.
    c2 = np.full((6, 21), 5.0)
    outputs = forward_calibration(np.full((1, 6), 1.0), RIG.c1, c2)
    solution = solve_balance_loads(outputs, RIG.c1, c2, max_iterations=20)
    assert not solution.converged.any()


@pytest.mark.parametrize("shape", [(6,), (3, 6), (2, 4, 6)])
def test_solver_accepts_any_leading_shape(shape):
    loads = np.random.default_rng(2).uniform(-5, 5, shape)
    outputs = calibration_outputs(loads, RIG.c1, RIG.c2)
    np.testing.assert_allclose(solve_balance_loads(outputs, RIG.c1, RIG.c2).loads, loads, atol=1e-8)
