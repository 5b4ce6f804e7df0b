"""Synthetic balance acquisitions of the stand-in ball (the demo's raw balance data).

Each record carries what a real one does: the mean aerodynamic load of the stand-in
coefficients, turbulence, vortex shedding near St 0.2, a lightly damped mount mode, speed
wander, the model's weight, a drifting electrical zero, mains pickup, white electrical
noise, A/D quantisation and rare single-sample spikes, seen through a second-order
calibration and a misaligned balance.

The forward calibration is written out here independently of ``pipeline.balance`` (an
explicit double loop over i <= j), so a round trip proves the reduction's ordering.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from .reference_model import (
    DIAMETER_M,
    REFERENCE_AREA_M2,
    REFERENCE_LENGTH_M,
    body_axes_in_tunnel,
    reference_coefficients,
)

GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class BalanceRig:
    """The virtual balance: calibration, geometry and electronics."""

    c1: np.ndarray
    c2: np.ndarray
    capacity: np.ndarray
    misalignment_deg: tuple[float, float, float]  # roll, pitch, yaw
    model_centre_m: np.ndarray  # balance moment centre -> ball centre, tunnel axes
    gain: np.ndarray
    excitation_v: float = 5.0
    adc_bits: int = 16
    adc_range_v: float = 10.0
    zero_offset_mvv: np.ndarray = field(default_factory=lambda: np.zeros(6))
    zero_warmup_mvv: np.ndarray = field(default_factory=lambda: np.zeros(6))
    zero_rate_mvv_s: np.ndarray = field(default_factory=lambda: np.zeros(6))
    zero_warmup_tau_s: float = 2400.0
    metric_mass_kg: float = 0.60  # ball plus the adaptor inside it
    cg_offset_body_m: np.ndarray = field(default_factory=lambda: np.array([0.004, 0.0, 0.006]))
    mount_frequency_hz: float = 38.0
    mount_damping_ratio: float = 0.02
    electrical_noise_counts: float = 1.2
    mains_amplitude_counts: float = 3.0
    spike_probability: float = 3e-5

    def __hash__(self):
        return id(self)


def make_rig(rng: np.random.Generator) -> BalanceRig:
    """A plausible strut balance with cross-talk, second-order terms and a small misalignment."""
    capacity = np.array([60.0, 60.0, 60.0, 3.0, 3.0, 3.0])
    full_scale_mvv = 1.5
    diag = full_scale_mvv / capacity
    c1 = np.diag(diag * rng.uniform(0.9, 1.1, 6))
    cross = rng.normal(0.0, 0.02, (6, 6)) * full_scale_mvv / capacity[None, :]
    np.fill_diagonal(cross, 0.0)
    c1 = c1 + cross
    c2 = np.zeros((6, 21))
    col = 0
    for i in range(6):
        for j in range(i, 6):
            c2[:, col] = rng.normal(0.0, 0.004, 6) * full_scale_mvv / (capacity[i] * capacity[j])
            col += 1
    return BalanceRig(
        c1=c1,
        c2=c2,
        capacity=capacity,
        misalignment_deg=(0.15, -0.25, 0.10),
        model_centre_m=np.array([0.002, -0.001, -0.150]),
        gain=np.full(6, 1000.0),
        zero_offset_mvv=rng.normal(0.0, 0.03, 6),
        zero_warmup_mvv=rng.normal(0.0, 0.004, 6),
        zero_rate_mvv_s=rng.normal(0.0, 3e-7, 6),
    )


def rig_rotation(rig: BalanceRig) -> np.ndarray:
    """Balance-to-tunnel rotation ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = np.radians(rig.misalignment_deg)
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def forward_calibration(loads_balance, c1, c2):
    """``r = C1 F + C2 H(F)`` with H built by an explicit i <= j loop."""
    f = np.asarray(loads_balance, dtype=float)
    products = []
    for i in range(6):
        for j in range(i, 6):
            products.append(f[:, i] * f[:, j])
    return f @ c1.T + np.column_stack(products) @ c2.T


def zero_outputs(rig: BalanceRig, time_s):
    """The drifting electrical zero [mV/V] at session time ``time_s`` [s]."""
    t = np.asarray(time_s, dtype=float)[..., None]
    warm = 1.0 - np.exp(-t / rig.zero_warmup_tau_s)
    return rig.zero_offset_mvv + rig.zero_warmup_mvv * warm + rig.zero_rate_mvv_s * t


def _lowpass_noise(rng, n, fs, tau_s, std):
    """First-order low-pass Gaussian noise of standard deviation ``std``."""
    a = np.exp(-1.0 / (fs * tau_s))
    white = rng.normal(0.0, std * np.sqrt(1 - a * a), n + 200)
    out = signal.lfilter([1.0], [1.0, -a], white)
    return out[200:]


def _narrowband_noise(rng, n, fs, f0, q_factor, std, shape=()):
    """Band-passed Gaussian noise around ``f0`` with quality ``q_factor``, unit-normalised."""
    b, a = signal.iirpeak(f0, q_factor, fs=fs)
    size = (n + 2000,) + tuple(shape)
    out = signal.lfilter(b, a, rng.normal(0.0, 1.0, size), axis=0)[2000:]
    return out * (std / out.std(axis=0))


def _mount_response(loads, fs, f_n, zeta):
    """A lightly damped second-order mount with unit static gain, started at rest."""
    wn = 2 * np.pi * f_n
    b, a = signal.bilinear([wn**2], [1.0, 2 * zeta * wn, wn**2], fs=fs)
    zi = signal.lfilter_zi(b, a)
    return signal.lfilter(b, a, loads, axis=0, zi=zi[:, None] * loads[:1])[0]


def weight_loads_tunnel(rig: BalanceRig, alpha_deg, sigma_deg):
    """Weight of the metric part, as loads about the ball centre in tunnel axes (6,)."""
    rot = body_axes_in_tunnel(alpha_deg, sigma_deg)
    weight = np.array([0.0, 0.0, rig.metric_mass_kg * GRAVITY_MPS2])  # z_t is down
    arm = rot @ rig.cg_offset_body_m
    return np.concatenate([weight, np.cross(arm, weight)])


def aerodynamic_loads_tunnel(alpha_deg, sigma_deg, q_pa):
    """Mean stand-in loads about the ball centre, tunnel axes: ``(D, -Y, -L, 0, -M, 0)``."""
    c = reference_coefficients(alpha_deg, sigma_deg)
    qs = q_pa * REFERENCE_AREA_M2
    return np.array(
        [
            c["CD"] * qs,
            -c["CY"] * qs,
            -c["CL"] * qs,
            0.0,
            -c["CM"] * qs * REFERENCE_LENGTH_M,
            0.0,
        ]
    )


def to_balance_counts(rig: BalanceRig, loads_ball_tunnel, time_s, rng, fs):
    """Loads about the ball centre in tunnel axes (n, 6) -> int16 counts (n, 6)."""
    f = np.asarray(loads_ball_tunnel, dtype=float)
    c = rig.model_centre_m
    # M_ball = M_bmc - c x F, so the balance moment centre sees M_ball + c x F.
    m_bmc = f[:, 3:] + np.cross(np.broadcast_to(c, f[:, :3].shape), f[:, :3])
    rot_t = rig_rotation(rig)  # balance -> tunnel; tunnel -> balance is its transpose
    f_bal = np.concatenate([f[:, :3] @ rot_t, m_bmc @ rot_t], axis=1)
    outputs = forward_calibration(f_bal, rig.c1, rig.c2) + zero_outputs(rig, time_s)
    lsb_v = rig.adc_range_v / 2 ** (rig.adc_bits - 1)
    volts = outputs * rig.gain * rig.excitation_v / 1000.0
    counts = volts / lsb_v
    n = counts.shape[0]
    t = np.arange(n) / fs
    phase = rng.uniform(0, 2 * np.pi, 6)
    counts = counts + rig.mains_amplitude_counts * rng.uniform(0.5, 1.0, 6) * np.sin(2 * np.pi * 50.0 * t[:, None] + phase)
    counts = counts + 0.3 * rig.mains_amplitude_counts * np.sin(2 * np.pi * 150.0 * t[:, None] + 2 * phase)
    counts = counts + rng.normal(0.0, rig.electrical_noise_counts, counts.shape)
    spikes = rng.random(counts.shape) < rig.spike_probability
    counts = counts + spikes * rng.choice([-1.0, 1.0], counts.shape) * rng.uniform(600, 3000, counts.shape)
    top = 2 ** (rig.adc_bits - 1)
    return np.clip(np.rint(counts), -top, top - 1).astype(np.int16)


def synthesize_record(
    rig: BalanceRig,
    kind: str,
    alpha_deg: float,
    sigma_deg: float,
    start_s: float,
    n_samples: int,
    rng: np.random.Generator,
    *,
    fs: float = 1000.0,
    q_nominal_pa: float = 0.0,
    rho_kg_m3: float = 1.2,
):
    """One acquisition: int16 counts (n, 6) and the q transducer record (n,) [Pa].

    ``kind`` is ``no_load`` (unloaded balance), ``wind_off`` or ``wind_on``.
    """
    n = n_samples
    time_s = start_s + np.arange(n) / fs
    loads = np.zeros((n, 6))
    q_true = np.zeros(n)
    if kind in ("wind_off", "wind_on"):
        loads += weight_loads_tunnel(rig, alpha_deg, sigma_deg)
        # Floor vibration: tiny broadband forcing that rings the mount mode.
        loads += rng.normal(0.0, 1.0, (n, 6)) * np.array([0.01, 0.01, 0.01, 5e-4, 5e-4, 5e-4])
    if kind == "wind_on":
        t = np.arange(n) / fs
        wander = np.zeros(n)
        for _ in range(3):
            period = rng.uniform(4.0, 20.0)
            wander += rng.uniform(0.0006, 0.0015) * np.sin(2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
        q_mean = q_nominal_pa * (1.0 + rng.normal(0.0, 0.002))
        q_true = q_mean * (1.0 + wander)
        # u'/U: open-jet unsteadiness with a long integral time, the main error of a mean.
        turbulence = _lowpass_noise(rng, n, fs, 0.15, 0.004)
        mean_unit = aerodynamic_loads_tunnel(alpha_deg, sigma_deg, 1.0)
        loads += mean_unit[None, :] * (q_true * (1.0 + 2.0 * turbulence))[:, None]
        qs = q_mean * REFERENCE_AREA_M2
        speed = np.sqrt(2.0 * q_mean / rho_kg_m3)
        f_shed = 0.2 * speed / DIAMETER_M
        cross = np.sin(np.radians(alpha_deg))
        shedding = _narrowband_noise(rng, n, fs, f_shed, 6.0, 1.0, shape=(2,))
        loads[:, 1] += 0.03 * qs * (0.2 + cross) * shedding[:, 0]
        loads[:, 2] += 0.015 * qs * (0.2 + cross) * shedding[:, 1]
        loads[:, 4] += 0.004 * qs * REFERENCE_LENGTH_M * shedding[:, 1]
        buffet = np.column_stack([_lowpass_noise(rng, n, fs, 0.01, 1.0) for _ in range(6)])
        loads += buffet * qs * np.array([0.01, 0.01, 0.01, 0.001, 0.002, 0.001])
    if kind != "no_load":
        loads = _mount_response(loads, fs, rig.mount_frequency_hz, rig.mount_damping_ratio)
    counts = to_balance_counts(rig, loads, time_s, rng, fs)
    q_pa = q_true + rng.normal(0.0, 0.15, n)
    return counts, q_pa


#: The pair of load components the demo's calibration rig never applies together (Fx, Mz).
NEVER_COMBINED = (0, 5)


def loading_schedule(rig: BalanceRig, rng: np.random.Generator, *, noise_mvv: float = 0.4e-3, never_combined=NEVER_COMBINED):
    """A realistic calibration-rig record of ``rig``: rows of ``loadings.csv``.

    Single-component series up and down to +-capacity, pair combinations at +-60 % of
    capacity for every pair but ``never_combined``, and a series of check loads (two or
    three components at once, never the uncombined pair). Each series starts and ends at
    zero load and has its own zero offset (the rig is re-zeroed at every set-up); outputs
    carry ``noise_mvv`` of noise [mV/V]: 0.4 micro-V/V is 0.027 % of the 1.5 mV/V
    full-scale output, so a good fit recovers check loads within 0.1 % of capacity (2 sigma).

    Returns
    -------
    list of tuple
        ``(series, point, check, Fx..Mz, B1..B6)``.
    """
    cap = rig.capacity
    series = []
    levels = [0.0, 0.25, 0.5, 0.75, 1.0, 0.75, 0.5, 0.25, 0.0, -0.25, -0.5, -0.75, -1.0, -0.75, -0.5, -0.25, 0.0]
    for i in range(6):
        points = np.zeros((len(levels), 6))
        points[:, i] = np.array(levels) * cap[i]
        series.append((points, False))
    for i in range(6):
        for j in range(i + 1, 6):
            if (i, j) == tuple(never_combined):
                continue
            combos = [(0, 0), (0.6, 0.6), (0.6, -0.6), (-0.6, 0.6), (-0.6, -0.6), (0, 0)]
            points = np.zeros((len(combos), 6))
            for k, (a, b) in enumerate(combos):
                points[k, i], points[k, j] = a * cap[i], b * cap[j]
            series.append((points, False))
    checks = [np.zeros(6)]
    while len(checks) < 20:
        if len(checks) % 5 == 0:
            checks.append(np.zeros(6))  # a zero after every four check loads: the series is long
        chosen = rng.choice(6, size=int(rng.integers(2, 4)), replace=False)
        if set(never_combined) <= set(chosen.tolist()):
            continue
        point = np.zeros(6)
        point[chosen] = rng.uniform(-0.7, 0.7, chosen.size) * cap[chosen]
        checks.append(point)
    checks.append(np.zeros(6))
    series.append((np.array(checks), True))
    rows = []
    for number, (points, check) in enumerate(series, start=1):
        outputs = forward_calibration(points, rig.c1, rig.c2) + rng.normal(0.0, 0.02, 6) + rng.normal(0.0, noise_mvv, points.shape)
        for k in range(len(points)):
            rows.append((str(number), k, "true" if check else "false", *points[k], *outputs[k]))
    return rows
