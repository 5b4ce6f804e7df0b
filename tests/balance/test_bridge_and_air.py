"""Counts to mV/V, clipping, spikes, air properties."""

import numpy as np
import pytest

from pipeline.balance.air import air_density, reynolds_number, sutherland_viscosity
from pipeline.balance.bridge import clipped_sample_count, counts_to_mvv, replace_spikes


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
