"""The balance's electrical zero, interpolated in time between no-load acquisitions."""

from __future__ import annotations

import numpy as np


def interpolate_zero(time_s, zero_times_s, zero_outputs_mvv):
    """Electrical zero at ``time_s``, linear in time between no-load acquisitions.

    Outside the span of the no-load acquisitions the nearest one is held (and the caller
    should flag the run: its zero is extrapolated).

    Parameters
    ----------
    time_s : float or (m,) array_like
        Times at which the zero is wanted. [s]
    zero_times_s : (k,) array_like
        Mid-times of the no-load acquisitions, ascending. [s]
    zero_outputs_mvv : (k, 6) array_like
        Mean bridge outputs of each no-load acquisition. [mV/V]

    Returns
    -------
    (6,) or (m, 6) ndarray [mV/V]
    """
    zt = np.asarray(zero_times_s, dtype=float)
    zo = np.asarray(zero_outputs_mvv, dtype=float)
    if zt.size == 0:
        raise ValueError("no no-load acquisition to take the zero from")
    order = np.argsort(zt, kind="stable")
    zt, zo = zt[order], zo[order]
    t = np.asarray(time_s, dtype=float)
    out = np.stack([np.interp(t, zt, zo[:, k]) for k in range(zo.shape[1])], axis=-1)
    return out
