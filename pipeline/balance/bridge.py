"""A/D counts to bridge outputs, clipping and spike rejection."""

from __future__ import annotations

import numpy as np


def counts_to_mvv(counts, *, adc_bits, adc_range_v, gain, excitation_v):
    """Convert A/D counts to bridge outputs.

    ``r = 1000 * counts * adc_range_v / 2**(adc_bits - 1) / (gain * excitation_v)``
    (raw-format.md).

    Parameters
    ----------
    counts : (n, 6) array_like
        A/D counts. [count]
    adc_bits : int
        Converter resolution; counts span +-2**(adc_bits-1). [bit]
    adc_range_v : float
        Full-scale input of the converter, +-adc_range_v. [V]
    gain : float or (6,) array_like
        Amplifier gain of each bridge. [1]
    excitation_v : float
        Bridge excitation. [V]

    Returns
    -------
    (n, 6) ndarray
        Bridge outputs. [mV/V]
    """
    scale = 1000.0 * adc_range_v / 2.0 ** (adc_bits - 1)
    return np.asarray(counts, dtype=float) * (scale / (np.asarray(gain, dtype=float) * excitation_v))


def clipped_sample_count(counts, adc_bits=16):
    """Number of samples at either rail of the converter (+2**(b-1)-1 or -2**(b-1))."""
    counts = np.asarray(counts)
    top = 2 ** (adc_bits - 1) - 1
    return int(np.count_nonzero((counts >= top) | (counts <= -top - 1)))


def replace_spikes(signal, *, threshold=8.0, window=5, floor=1.0):
    """Replace isolated single-sample spikes by a prediction from their neighbours.

    Each sample is predicted from its two neighbours on either side by the cubic that
    passes through them, ``(-x[i-2] + 4 x[i-1] + 4 x[i+1] - x[i+2]) / 6``; smooth content
    (shedding, the mount mode, mains, all far below the sample rate) is predicted almost
    exactly, so the residual is noise plus spikes. A sample is a spike when its residual
    exceeds ``threshold`` robust standard deviations (1.4826 x MAD, at least ``floor``) and
    is the largest within ``window`` samples (a spike also disturbs its neighbours'
    predictions, by 2/3 and 1/6 of its height).

    Parameters
    ----------
    signal : (n, k) array_like
        Records, one channel a column (counts or any unit).
    threshold : float
        Rejection threshold [robust standard deviations].
    window : int
        Neighbourhood in which only the largest residual may be a spike [samples].
    floor : float or (k,) array_like
        Smallest robust standard deviation used, in the signal's unit (one count keeps a
        quantised, almost constant record from flagging every step).

    Returns
    -------
    cleaned : (n, k) ndarray of float
    spike_mask : (n, k) ndarray of bool
    """
    from scipy.ndimage import maximum_filter1d  # here: the commands that never despike skip its import

    x = np.asarray(signal, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    # Channels as rows: the medians and the running maximum run along contiguous memory.
    xt = np.ascontiguousarray(x.T)
    predicted = xt.copy()
    predicted[:, 2:-2] = (-xt[:, :-4] + 4.0 * xt[:, 1:-3] + 4.0 * xt[:, 3:-1] - xt[:, 4:]) / 6.0
    residual = np.abs(xt - predicted)
    centre = np.median(residual, axis=1, keepdims=True)
    mad = np.median(np.abs(residual - centre), axis=1, keepdims=True)
    scale = np.maximum(1.4826 * mad, np.reshape(floor, (-1, 1)) if np.ndim(floor) else floor)
    peak = maximum_filter1d(residual, size=window, axis=1, mode="nearest")
    mask = (residual > threshold * scale) & (residual >= peak)
    cleaned = np.where(mask, predicted, xt)
    return cleaned.T, mask.T
