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


def _row_medians(scratch):
    """``np.median(scratch, axis=1)`` of a (k, n) array, partitioning it in place.

    One partition at ``n // 2`` and, for even ``n``, the largest value below it: the same
    numbers as ``np.median``, several times faster than its two-point partition.
    """
    n = scratch.shape[1]
    half = n // 2
    scratch.partition(half, axis=1)
    upper = scratch[:, half]
    if n % 2:
        return upper.copy()
    return (scratch[:, :half].max(axis=1) + upper) / 2.0


def despike_rows(rows, *, threshold=8.0, window=5, floor=1.0):
    """Replace isolated single-sample spikes, in place, in records laid out one channel a row.

    Each sample is predicted from its two neighbours on either side by the cubic that
    passes through them, ``(-x[i-2] + 4 x[i-1] + 4 x[i+1] - x[i+2]) / 6``; smooth content
    (shedding, the mount mode, mains, all far below the sample rate) is predicted almost
    exactly, so the residual is noise plus spikes. A sample is a spike when its residual
    exceeds ``threshold`` robust standard deviations (1.4826 x MAD, at least ``floor``) and
    is the largest within ``window`` samples (a spike also disturbs its neighbours'
    predictions, by 2/3 and 1/6 of its height); it is replaced by its prediction. The two
    samples at either end are never flagged (they have no prediction).

    Parameters
    ----------
    rows : (k, n) ndarray of float
        Records, one channel a row (counts or any unit); changed in place.
    threshold : float, keyword-only
        Rejection threshold [robust standard deviations].
    window : int, keyword-only
        Neighbourhood in which only the largest residual may be a spike [samples]; centred
        as ``scipy.ndimage.maximum_filter1d``'s (``window // 2`` samples before).
    floor : float or (k,) array_like, keyword-only
        Smallest robust standard deviation used, in the signal's unit (one count keeps a
        quantised, almost constant record from flagging every step).

    Returns
    -------
    channel, sample : ndarray of int
        Where the spikes were (in increasing order of channel, then sample).
    """
    x = rows
    k, n = x.shape
    if n < 5:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    predicted = x[:, 1:-3] + x[:, 3:-1]
    predicted *= 4.0
    predicted -= x[:, :-4]
    predicted -= x[:, 4:]
    predicted /= 6.0  # the prediction of samples 2 .. n-3
    residual = np.zeros_like(x)
    inner = residual[:, 2:-2]
    np.subtract(x[:, 2:-2], predicted, out=inner)
    np.abs(inner, out=inner)
    centre = _row_medians(residual.copy())
    deviation = np.abs(residual - centre[:, None])
    mad = _row_medians(deviation)
    scale = np.maximum(1.4826 * mad, np.broadcast_to(np.asarray(floor, dtype=float), (k,)))
    channel, sample = np.nonzero(residual > (threshold * scale)[:, None])
    if channel.size:
        # Spikes are rare: the running maximum is taken at the candidates only ("nearest"
        # ends, as scipy's filter: the window clipped to the record).
        offsets = np.arange(window) - window // 2
        around = np.clip(sample[:, None] + offsets[None, :], 0, n - 1)
        peak = residual[channel[:, None], around].max(axis=1)
        keep = residual[channel, sample] >= peak
        channel, sample = channel[keep], sample[keep]
        x[channel, sample] = predicted[channel, sample - 2]
    return channel, sample


def replace_spikes(signal, *, threshold=8.0, window=5, floor=1.0):
    """Replace isolated single-sample spikes by a prediction from their neighbours.

    The test of :func:`despike_rows`, on records one channel a column.

    Parameters
    ----------
    signal : (n, k) array_like
        Records, one channel a column (counts or any unit).
    threshold : float
        Rejection threshold [robust standard deviations].
    window : int
        Neighbourhood in which only the largest residual may be a spike [samples].
    floor : float or (k,) array_like
        Smallest robust standard deviation used, in the signal's unit.

    Returns
    -------
    cleaned : (n, k) ndarray of float
    spike_mask : (n, k) ndarray of bool
    """
    x = np.asarray(signal, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    rows = np.array(x.T, order="C")
    channel, sample = despike_rows(rows, threshold=threshold, window=window, floor=floor)
    mask = np.zeros(rows.shape, dtype=bool)
    mask[channel, sample] = True
    return rows.T, mask.T
