"""In-situ correction of PSP pressures with the static-pressure taps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TapCorrection:
    """``P_corrected = offset + gain * P_psp`` fitted at the taps.

    ``psp_at_taps_pa`` (k,) PSP pressure around each tap before the correction (NaN where
    no valid paint surrounds it); ``residual_before_pa`` / ``residual_after_pa`` are
    ``tap - PSP``; ``kind`` is ``"offset+gain"``, ``"offset"`` or ``"none"``.
    """

    offset_pa: float
    gain: float
    kind: str
    psp_at_taps_pa: np.ndarray
    residual_before_pa: np.ndarray
    residual_after_pa: np.ndarray

    def apply(self, pressure_pa):
        return self.offset_pa + self.gain * np.asarray(pressure_pa)


def pressure_around(pressure_pa, valid, x_px, y_px, *, inner_px=2.5, outer_px=6.0):
    """Mean valid PSP pressure in an annulus around a pixel position (the port is masked)."""
    h, w = pressure_pa.shape
    x0, x1 = int(max(0, np.floor(x_px - outer_px))), int(min(w, np.ceil(x_px + outer_px) + 1))
    y0, y1 = int(max(0, np.floor(y_px - outer_px))), int(min(h, np.ceil(y_px + outer_px) + 1))
    if x0 >= x1 or y0 >= y1:
        return np.nan
    yy, xx = np.mgrid[y0:y1, x0:x1]
    r = np.hypot(xx - x_px, yy - y_px)
    sel = (r >= inner_px) & (r <= outer_px) & valid[y0:y1, x0:x1]
    return float(pressure_pa[y0:y1, x0:x1][sel].mean()) if np.count_nonzero(sel) >= 5 else np.nan


def fit_tap_correction(pressure_pa, valid, taps_xy_px, taps_p_pa, *, q_pa, min_spread_q=0.3) -> TapCorrection:
    """Offset, and gain where the taps span enough pressure (``min_spread_q`` x q), fitted
    by least squares between tap and surrounding PSP pressures."""
    xy = np.asarray(taps_xy_px, dtype=float).reshape(-1, 2)
    p_tap = np.asarray(taps_p_pa, dtype=float)
    p_psp = np.array([pressure_around(pressure_pa, valid, x, y) for x, y in xy])
    ok = np.isfinite(p_psp)
    before = p_tap - p_psp
    if ok.sum() >= 3 and np.ptp(p_tap[ok]) >= min_spread_q * q_pa:
        gain, offset = np.polyfit(p_psp[ok], p_tap[ok], 1)
        kind = "offset+gain"
    elif ok.sum() >= 1:
        gain, offset = 1.0, float(np.mean(before[ok]))
        kind = "offset"
    else:
        gain, offset, kind = 1.0, 0.0, "none"
    after = p_tap - (offset + gain * p_psp)
    return TapCorrection(float(offset), float(gain), kind, p_psp, before, after)
