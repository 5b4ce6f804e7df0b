"""Counts to mV/V, clipping, spikes, air properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.balance.air import air_density, reynolds_number, sutherland_viscosity
from pipeline.balance.bridge import _row_medians, clipped_sample_count, counts_to_mvv, replace_spikes


def test_counts_to_mvv_formula():
    # raw-format.md: 1000 * counts * range / 2**(bits-1) / (gain * excitation)
    r = counts_to_mvv(np.array([[16384] * 6]), adc_bits=16, adc_range_v=10.0, gain=1000.0, excitation_v=5.0)
    np.testing.assert_allclose(r, 1000 * 16384 * 10 / 32768 / 5000)


def test_clipping_counts_both_rails():
    counts = np.zeros((10, 6), dtype=np.int16)
    counts[3, 2] = 32767
    counts[7, 0] = -32768
    assert clipped_sample_count(counts) == 2
    counts[7, 0] = -32767
    assert clipped_sample_count(counts) == 1


def test_spikes_are_found_and_slow_content_kept():
    rng = np.random.default_rng(20261214)
    t = np.arange(16000) / 1000.0
    clean = 300 * np.sin(2 * np.pi * 38 * t)[:, None] + rng.normal(0, 1.5, (16000, 2))
    dirty = clean.copy()
    where = [(1000, 0), (5000, 1), (12000, 0)]
    for i, k in where:
        dirty[i, k] += 2000.0
    cleaned, mask = replace_spikes(dirty, threshold=8.0)
    assert set(zip(*np.nonzero(mask))) == set(where)
    assert np.max(np.abs(cleaned - clean)) < 60.0  # the running median, not the spike


def test_air_properties():
    assert sutherland_viscosity(273.15) == pytest.approx(1.716e-5)
    assert air_density(101325.0, 288.15) == pytest.approx(1.2250, rel=1e-3)
    # 15 m/s on a 0.19 m ball at sea level: Re ~ 1.9e5
    q = 0.5 * 1.225 * 15.0**2
    assert reynolds_number(q, 101325.0, 288.15, 0.19) == pytest.approx(1.225 * 15 * 0.19 / 1.789e-5, rel=2e-3)


def _reference_replace_spikes(signal, *, threshold, window, floor):
    # The spike test written out with scipy's running maximum over every sample (the form
    # the stage used before it tested the candidates only).
    from scipy.ndimage import maximum_filter1d

    xt = np.ascontiguousarray(np.asarray(signal, dtype=float).T)
    predicted = xt.copy()
    predicted[:, 2:-2] = (-xt[:, :-4] + 4.0 * xt[:, 1:-3] + 4.0 * xt[:, 3:-1] - xt[:, 4:]) / 6.0
    residual = np.abs(xt - predicted)
    centre = np.median(residual, axis=1, keepdims=True)
    mad = np.median(np.abs(residual - centre), axis=1, keepdims=True)
    scale = np.maximum(1.4826 * mad, np.reshape(floor, (-1, 1)) if np.ndim(floor) else floor)
    peak = maximum_filter1d(residual, size=window, axis=1, mode="nearest")
    mask = (residual > threshold * scale) & (residual >= peak)
    return np.where(mask, predicted, xt).T, mask.T


@settings(max_examples=60, deadline=None)
@given(
    st.integers(5, 3000),
    st.integers(1, 6),
    st.integers(1, 9),
    st.floats(3.0, 10.0),
    st.booleans(),
    st.integers(0, 2**31),
)
def test_spike_test_at_the_candidates_is_the_running_maximum_test(n, k, window, threshold, quantised, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(0, 1, (n, k)) + 30 * np.sin(np.arange(n) / 20.0)[:, None]
    m = int(rng.integers(0, n // 50 + 2))
    x[rng.integers(0, n, m), rng.integers(0, k, m)] += rng.choice([-1, 1], m) * rng.uniform(5, 50, m)
    if quantised:
        x = np.round(x)
    floor = rng.uniform(0.01, 2, k)
    cleaned, mask = replace_spikes(x, threshold=threshold, window=window, floor=floor)
    ref_cleaned, ref_mask = _reference_replace_spikes(x, threshold=threshold, window=window, floor=floor)
    np.testing.assert_array_equal(mask, ref_mask)
    np.testing.assert_allclose(cleaned, ref_cleaned, rtol=1e-14, atol=1e-12)


@given(st.integers(1, 400), st.integers(1, 4), st.integers(0, 2**31))
def test_row_medians_are_numpys(n, k, seed):
    x = np.round(np.random.default_rng(seed).normal(0, 3, (k, n)))  # ties included
    np.testing.assert_array_equal(_row_medians(x.copy()), np.median(x, axis=1))
