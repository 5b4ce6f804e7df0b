"""Standard errors of autocorrelated means, against analytic AR(1) truth."""

import numpy as np
import pytest
from scipy import signal

from pipeline.balance.statistics import batch_means_standard_error, ratio_mean_and_standard_error


def _ar1(rng, n, phi, size):
    white = rng.normal(0.0, 1.0, (n, size))
    return signal.lfilter([1.0], [1.0, -phi], white, axis=0)


def test_batch_means_match_the_ar1_variance_of_the_mean():
    # For AR(1) with coefficient phi and unit innovations, var(mean) ~ 1 / (n (1 - phi)^2).
    rng = np.random.default_rng(20261214)
    n, phi = 16000, 0.98
    x = _ar1(rng, n, phi, 400)
    se = batch_means_standard_error(x, batch_count=20)
    true_se = 1.0 / (np.sqrt(n) * (1.0 - phi))
    assert np.median(se) == pytest.approx(true_se, rel=0.15)
    # ... and the scatter of the realised means agrees with the estimate.
    assert np.std(x.mean(axis=0)) == pytest.approx(true_se, rel=0.15)
    naive = x.std(axis=0).mean() / np.sqrt(n)
    assert naive < 0.3 * true_se  # the naive error would be dishonest by a factor > 3


def test_ratio_error_ignores_common_wander():
    # Load and q wander together: the ratio is exact, so its error is tiny.
    t = np.arange(16000) / 1000.0
    q = 135.0 * (1 + 0.005 * np.sin(2 * np.pi * t / 7.0))
    ratio, se = ratio_mean_and_standard_error(0.3 * q, q)
    assert ratio == pytest.approx(0.3, rel=1e-12)
    assert se < 1e-12


def test_batch_means_needs_enough_samples():
    with pytest.raises(ValueError):
        batch_means_standard_error(np.ones(5), batch_count=20)


def test_welch_psd_is_scipys_estimate():
    # The balance stage's own Welch estimate (it avoids importing scipy.signal): the same
    # numbers as scipy's for even and odd segment lengths.
    from scipy import signal

    from pipeline.balance.statistics import welch_psd

    rng = np.random.default_rng(4)
    x = rng.normal(size=(5000, 3)) + np.sin(2 * np.pi * 37.0 * np.arange(5000) / 1000.0)[:, None]
    for nperseg in (1024, 1001):
        f_ref, p_ref = signal.welch(x, fs=1000.0, nperseg=nperseg, axis=0, detrend="constant")
        f, p = welch_psd(x, 1000.0, nperseg=nperseg)
        np.testing.assert_allclose(f, f_ref, rtol=1e-12)
        np.testing.assert_allclose(p, p_ref, rtol=1e-10, atol=1e-14)
