"""Time averages of autocorrelated records and their honest standard errors."""

from __future__ import annotations

import numpy as np


def batch_means(records, *, batch_count=20, axis=0):
    """Means of ``batch_count`` equal, consecutive batches of a record (a remainder at the
    end is dropped).

    Parameters
    ----------
    records : (n,) or (n, k) array_like
        Samples along ``axis``.
    batch_count : int, keyword-only
        Number of batches (at least 2).
    axis : int, keyword-only
        The time axis.

    Returns
    -------
    (batch_count, ...) ndarray
        One row a batch, the other axes in their order.

    Raises
    ------
    ValueError
        Fewer samples than batches, or fewer than two batches.
    """
    x = np.moveaxis(np.asarray(records, dtype=float), axis, 0)
    n = x.shape[0]
    if batch_count < 2 or n < batch_count:
        raise ValueError(f"need at least {batch_count} samples for {batch_count} batches")
    size = n // batch_count
    return x[: size * batch_count].reshape((batch_count, size) + x.shape[1:]).mean(axis=1)


def standard_error_from_batches(batches):
    """Standard error of a record's mean from its batch means ``(m, ...)``.

    When each batch is much longer than the record's correlation time the batch means are
    nearly independent, so their scatter gives the error of the overall mean.
    """
    b = np.asarray(batches, dtype=float)
    return b.std(axis=0, ddof=1) / np.sqrt(b.shape[0])


def batch_means_standard_error(records, *, batch_count=20):
    """Standard error of the mean of an autocorrelated record by non-overlapping batch means.

    The record is cut into ``batch_count`` equal batches (:func:`batch_means`) whose
    scatter gives the error of the overall mean (:func:`standard_error_from_batches`).

    Parameters
    ----------
    records : (n,) or (n, k) array_like
        Samples, one record a column.
    batch_count : int
        Number of batches (at least 2).

    Returns
    -------
    float or (k,) ndarray
        Standard error of the mean, in the records' unit.
    """
    return standard_error_from_batches(batch_means(records, batch_count=batch_count))


def ratio_standard_error(numerator_mean, numerator_batches, denominator_mean, denominator_batches):
    """Ratio of means ``A / B`` and its standard error, from the records' batch means.

    The error follows from the linearised record ``z = (a - R b) / B`` (delta method) whose
    batch means are ``(a_batch - R b_batch) / B``: a slow wander of the tunnel speed that
    moves load and ``q`` together does not inflate it.

    Parameters
    ----------
    numerator_mean : float or (k,) array_like
        ``A``, the mean of record ``a``.
    numerator_batches : (m,) or (m, k) array_like
        Batch means of ``a``.
    denominator_mean : float
        ``B``, the mean of record ``b`` (same clock), e.g. ``q S``.
    denominator_batches : (m,) array_like
        Batch means of ``b``.

    Returns
    -------
    ratio, standard_error : float or (k,) ndarray
    """
    a_batches = np.asarray(numerator_batches, dtype=float)
    b_batches = np.asarray(denominator_batches, dtype=float)
    ratio = np.asarray(numerator_mean, dtype=float) / denominator_mean
    b_col = b_batches if a_batches.ndim == 1 else b_batches[:, None]
    return ratio, standard_error_from_batches((a_batches - ratio * b_col) / denominator_mean)


def ratio_mean_and_standard_error(numerator, denominator, *, batch_count=20):
    """Ratio of means ``mean(a) / mean(b)`` and its standard error (:func:`ratio_standard_error`).

    Used for coefficients, a load over the dynamic pressure of the same record.

    Parameters
    ----------
    numerator : (n,) or (n, k) array_like
        Record ``a``.
    denominator : (n,) array_like
        Record ``b`` (same clock), e.g. ``q S``.

    Returns
    -------
    ratio, standard_error : float or (k,) ndarray
    """
    a = np.asarray(numerator, dtype=float)
    b = np.asarray(denominator, dtype=float)
    return ratio_standard_error(a.mean(axis=0), batch_means(a, batch_count=batch_count), b.mean(), batch_means(b, batch_count=batch_count))


def welch_psd(x, fs, *, nperseg):
    """One-sided power spectral density by Welch's method (Hann window, half overlap).

    The same estimate as ``scipy.signal.welch(x, fs, nperseg=nperseg, axis=0,
    detrend="constant")``, here so the balance stage does not import ``scipy.signal``
    (a second of start-up) for the one spectrum it keeps.

    Parameters
    ----------
    x : (n, k) array_like
        Records, one channel a column.
    fs : float
        Sample rate. [Hz]
    nperseg : int, keyword-only
        Samples per segment (at most ``n``).

    Returns
    -------
    frequency : (nperseg // 2 + 1,) ndarray [Hz]
    psd : (nperseg // 2 + 1, k) ndarray [unit^2 / Hz]
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    nperseg = min(int(nperseg), n)
    step = nperseg - nperseg // 2
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(nperseg) / nperseg)  # periodic Hann
    starts = np.arange(0, n - nperseg + 1, step)
    segments = np.stack([x[s : s + nperseg] for s in starts])  # (m, nperseg, k)
    segments = segments - segments.mean(axis=1, keepdims=True)
    spectra = np.abs(np.fft.rfft(segments * window[None, :, None], axis=1)) ** 2
    psd = spectra.mean(axis=0) / (fs * np.sum(window**2))
    if nperseg % 2:
        psd[1:] *= 2.0
    else:
        psd[1:-1] *= 2.0
    return np.fft.rfftfreq(nperseg, 1.0 / fs), psd
