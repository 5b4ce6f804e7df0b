"""Many flights at once: a compiled Dormand-Prince 5(4) kernel over arrays of kicks.

The single-kick path (:func:`pipeline.trajectory.flight.simulate_flight`) integrates one
ball with ``solve_ivp`` and a Python right-hand side, and keeps its time history. A batch
of thousands of kicks (``trajectory --kicks``, the spin sweep, the Monte Carlo dispersion)
needs only each flight's outcome, so it runs the same equations, the same Dormand-Prince
pair and the same step control in one numba-compiled loop over the kicks: about 0.1 us a
right-hand side instead of 30 (benchmarks/bench_trajectory.py). The ground contact and the
apex are found inside their step by cubic Hermite interpolation of the position (both
ends' derivatives are stages already computed), at the accuracy of the steps.

The bilinear table makes the right-hand side only piecewise smooth: its slope jumps on
every grid line, and a spinning punt crosses 200-450 of them in a flight. A step that
straddles one carries an error the embedded estimate sees late (about one rejected step a
crossing) and makes the accuracy erratic. So each step is cut to end just past the next
grid line the angles are heading for (predicted from their rate over the last step), and
the step after it returns to the size the error control had chosen: the same accuracy at
a looser tolerance, about a quarter fewer evaluations (DEFAULT_TOLERANCE).
A fixed step is no alternative: a fixed 4 ms RK4 step missed the 1e-4 s target on fast
spins.

Each kick may carry its own table (the dispersion's perturbed tables): the nodes are a
``(n_tables, n_alpha, n_sigma + 1, 4)`` array and every kick names its table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .aerodynamics import CoefficientLookup
from .kernel import RAD, interval, rhs, table_coordinates

#: Outcome codes of a batch flight (``status`` of the ``--kicks`` product).
LANDED = 0
NOT_LANDED = 1  # still in the air at max_time_s
STARTS_ON_GROUND = 2  # Z_E >= 0 at the kick
NOT_FINITE = 3  # the state became NaN or infinite
STATUS_MEANINGS = {
    LANDED: "landed",
    NOT_LANDED: "has not landed within the time limit",
    STARTS_ON_GROUND: "starts at or below the ground (Z_E >= 0)",
    NOT_FINITE: "the integration produced a non-finite state",
}

#: Default tolerance of the batch step control (relative and absolute, as solve_ivp's).
#: On four sets of 1000-1500 varied kicks (speed 25 +- 3 m/s, elevation 30-80 deg, spin
#: 0.1-5 rev/s, any roll and pitch, cross winds) on the demo table the largest errors
#: against a 1e-12 reference were 3.5e-5 s in hang time and 0.52 mm in landing point
#: (targets 1e-4 s and 3 mm); at 2e-7 one set reached 6.5e-5 s. The kernel before the
#: grid-line cuts needed 5e-8 for 5.3e-5 s, at about 1.3x the cost.
#: tests/trajectory/test_integrator.py checks a sample.
DEFAULT_TOLERANCE = 1.5e-7
#: The first step tried; the control adapts it at once. [s]
FIRST_STEP_S = 0.01


@dataclass(frozen=True)
class KickArrays:
    """Initial values and properties of ``n`` kicks, in SI units (each an ``(n,)`` array).

    Angles in degrees as in the kick file; ``spin_rev_s`` in revolutions per second.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    speed_mps: np.ndarray
    elevation_deg: np.ndarray
    azimuth_deg: np.ndarray
    spin_rev_s: np.ndarray
    spin_elevation_deg: np.ndarray
    spin_azimuth_deg: np.ndarray
    yaw_deg: np.ndarray
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    mass_kg: np.ndarray
    inertia_longitudinal_kg_m2: np.ndarray
    inertia_transverse_kg_m2: np.ndarray
    density_kg_m3: np.ndarray
    gravity_mps2: np.ndarray
    wind_x_mps: np.ndarray
    wind_y_mps: np.ndarray
    wind_z_mps: np.ndarray

    @property
    def n(self) -> int:
        return self.x_m.shape[0]

    def take(self, index) -> KickArrays:
        """The kicks at ``index`` (an integer array or a slice)."""
        return KickArrays(**{name: getattr(self, name)[index] for name in self.__dataclass_fields__})

    @staticmethod
    def concatenate(parts) -> KickArrays:
        """The kicks of ``parts``, one after another."""
        parts = list(parts)
        return KickArrays(**{name: np.concatenate([getattr(p, name) for p in parts]) for name in KickArrays.__dataclass_fields__})


def kick_arrays(columns: dict, n: int, defaults) -> KickArrays:
    """``KickArrays`` from columns (``(n,)`` arrays), the rest from a :class:`KickConfig`."""
    ini, ball, air = defaults.initial, defaults.ball, defaults.air
    fallback = {
        "x_m": ini.position_m[0],
        "y_m": ini.position_m[1],
        "z_m": ini.position_m[2],
        **{
            name: getattr(ini, name)
            for name in (
                "speed_mps",
                "elevation_deg",
                "azimuth_deg",
                "spin_rev_s",
                "spin_elevation_deg",
                "spin_azimuth_deg",
                "yaw_deg",
                "pitch_deg",
                "roll_deg",
            )
        },
        "mass_kg": ball.mass_kg,
        "inertia_longitudinal_kg_m2": ball.inertia_longitudinal_kg_m2,
        "inertia_transverse_kg_m2": ball.inertia_transverse_kg_m2,
        "density_kg_m3": air.density_kg_m3,
        "gravity_mps2": air.gravity_mps2,
        "wind_x_mps": air.wind_mps[0],
        "wind_y_mps": air.wind_mps[1],
        "wind_z_mps": air.wind_mps[2],
    }
    values = {}
    for name, default in fallback.items():
        column = columns.get(name)
        values[name] = np.full(n, float(default)) if column is None else np.asarray(column, dtype=float).reshape(n)
    return KickArrays(**values)


def initial_states(kicks: KickArrays) -> np.ndarray:
    """Position, body velocity, body rates and quaternion of every kick. (13, n)

    The same construction as :func:`pipeline.trajectory.flight.initial_state`.
    """
    half = 0.5 * RAD
    cf, sf = np.cos(kicks.roll_deg * half), np.sin(kicks.roll_deg * half)
    ct, st = np.cos(kicks.pitch_deg * half), np.sin(kicks.pitch_deg * half)
    cp, sp = np.cos(kicks.yaw_deg * half), np.sin(kicks.yaw_deg * half)
    q = np.array([cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp, cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp])
    m = _dcm(q)

    def direction(elevation_deg, azimuth_deg):
        e, a = elevation_deg * RAD, azimuth_deg * RAD
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), -np.sin(e)])

    velocity = kicks.speed_mps * direction(kicks.elevation_deg, kicks.azimuth_deg)
    spin = 2 * np.pi * kicks.spin_rev_s * direction(kicks.spin_elevation_deg, kicks.spin_azimuth_deg)
    state = np.empty((13, kicks.n))
    state[0], state[1], state[2] = kicks.x_m, kicks.y_m, kicks.z_m
    state[3:6] = np.einsum("jin,jn->in", m, velocity)  # body = DCM^T field
    state[6:9] = np.einsum("jin,jn->in", m, spin)
    state[9:13] = q
    return state


def _dcm(q: np.ndarray) -> np.ndarray:
    """Eq. 3 for quaternions ``(4, n)`` (unit norm): ``m[i, j, n]``."""
    c, x, e, z = q
    return np.array(
        [
            [c * c + x * x - e * e - z * z, 2 * (x * e - c * z), 2 * (x * z + c * e)],
            [2 * (x * e + c * z), c * c - x * x + e * e - z * z, 2 * (e * z - c * x)],
            [2 * (z * x - c * e), 2 * (e * z + c * x), c * c + z * z - x * x - e * e],
        ]
    )


@dataclass(frozen=True)
class BatchOutcome:
    """Outcomes of a batch of flights (each an ``(n,)`` array; NaN where not landed).

    Attributes
    ----------
    hang_time_s, max_height_m, apex_time_s : ndarray
    landing_x_m, landing_y_m : ndarray
        Field-axis position of the ball centre at ``Z_E = 0``. [m]
    status : ndarray of int8
        :data:`STATUS_MEANINGS`.
    """

    hang_time_s: np.ndarray
    max_height_m: np.ndarray
    apex_time_s: np.ndarray
    landing_x_m: np.ndarray
    landing_y_m: np.ndarray
    status: np.ndarray

    def take(self, index) -> BatchOutcome:
        """The outcomes at ``index`` (an integer array or a slice)."""
        return BatchOutcome(*(getattr(self, f)[index] for f in BatchOutcome.__dataclass_fields__))

    def placed(self, index, n: int) -> BatchOutcome:
        """These outcomes at rows ``index`` of ``n`` (NaN and status 1 elsewhere)."""
        fields = {}
        for name in BatchOutcome.__dataclass_fields__:
            full = np.full(n, NOT_LANDED, dtype=np.int8) if name == "status" else np.full(n, np.nan)
            full[index] = getattr(self, name)
            fields[name] = full
        return BatchOutcome(**fields)

    @staticmethod
    def concatenate(parts) -> BatchOutcome:
        parts = list(parts)
        return BatchOutcome(*(np.concatenate([getattr(p, f) for p in parts]) for f in BatchOutcome.__dataclass_fields__))


# Dormand-Prince 5(4), the pair of scipy's RK45 (the single-kick path's default).
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])


@njit(cache=True, error_model="numpy")
def _hermite(y0, y1, d0, d1, h, s):
    """Cubic Hermite value at ``s`` in [0, 1] of a step of length ``h``."""
    s2 = s * s
    s3 = s2 * s
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * d1


@njit(cache=True, error_model="numpy")
def _hermite_slope(y0, y1, d0, d1, h, s):
    """``d/ds`` of :func:`_hermite`."""
    s2 = s * s
    return (6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * h * d0 + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * h * d1


@njit(cache=True, error_model="numpy")
def _hermite_curvature(y0, y1, d0, d1, h, s):
    """``d2/ds2`` of :func:`_hermite`."""
    return (12 * s - 6) * y0 + (6 * s - 4) * h * d0 + (-12 * s + 6) * y1 + (6 * s - 2) * h * d1


@njit(cache=True, error_model="numpy")
def _root_in_step(y0, y1, d0, d1, h, slope):
    """``s`` in [0, 1] where the Hermite cubic (``slope``: its derivative) is zero.

    Bisection keeps the bracket, Newton steps converge inside it.
    """
    lo, hi = 0.0, 1.0
    if slope:
        f_lo = _hermite_slope(y0, y1, d0, d1, h, 0.0)
    else:
        f_lo = y0
    s = 0.5
    for _ in range(60):
        if slope:
            f = _hermite_slope(y0, y1, d0, d1, h, s)
            fp = _hermite_curvature(y0, y1, d0, d1, h, s)
        else:
            f = _hermite(y0, y1, d0, d1, h, s)
            fp = _hermite_slope(y0, y1, d0, d1, h, s)
        if (f < 0.0) == (f_lo < 0.0):
            lo = s
        else:
            hi = s
        if hi - lo < 1e-15:
            break
        step = f / fp if fp != 0.0 else 0.0
        candidate = s - step
        s = candidate if lo < candidate < hi else 0.5 * (lo + hi)
    return s


#: A step cut at a grid line ends this many times the predicted time to it: just past it,
#: so the next step starts in the new cell (1.02-2 tried; 1.1 was the best trade of
#: evaluations against error).
LAND_PAST = 1.1
#: No step is cut shorter than this (a crossing predicted closer is stepped over). [s]
SHORTEST_CUT_S = 1e-6


@njit(cache=True, error_model="numpy")
def _time_to_grid_line(a, s, a_prev, s_prev, h_last, alpha_grid, sigma_grid):
    """Time [s] until table coordinates ``(a, s)`` [deg], moving at the rate they moved over
    the last step (from ``(a_prev, s_prev)`` in ``h_last`` s), reach a grid line (inf when
    they do not move towards one)."""
    tau = math.inf
    rate_a = (a - a_prev) / h_last
    ds = (s - s_prev + 180.0) % 360.0 - 180.0
    rate_s = ds / h_last
    i = interval(alpha_grid, a)
    if rate_a > 0.0 and a < alpha_grid[i + 1]:
        tau = min(tau, (alpha_grid[i + 1] - a) / rate_a)
    elif rate_a < 0.0 and a > alpha_grid[i]:
        tau = min(tau, (alpha_grid[i] - a) / rate_a)
    ss = s if s >= sigma_grid[0] else s + 360.0
    j = interval(sigma_grid, ss)
    if rate_s > 0.0 and ss < sigma_grid[j + 1]:
        tau = min(tau, (sigma_grid[j + 1] - ss) / rate_s)
    elif rate_s < 0.0 and ss > sigma_grid[j]:
        tau = min(tau, (sigma_grid[j] - ss) / rate_s)
    return tau


@njit(cache=True, error_model="numpy")
def _fly_kernel(y0, params, tables, nodes, alpha_grid, sigma_grid, area, length, rtol, atol, first_step, max_time, out):
    """Integrate every kick (rows of ``y0``) with Dormand-Prince 5(4) and step control.

    ``out[k]`` = hang time, max height, apex time, landing x, landing y, status.
    """
    n = y0.shape[0]
    k = np.empty((7, 13))
    y = np.empty(13)
    y_new = np.empty(13)
    stage = np.empty(13)
    aero = np.empty(12)
    for kick in range(n):
        p = params[kick]
        table = tables[kick]
        y[:] = y0[kick]
        out[kick, 0] = np.nan
        out[kick, 1] = -y[2]
        out[kick, 2] = 0.0
        out[kick, 3] = np.nan
        out[kick, 4] = np.nan
        if not y[2] < 0.0:
            out[kick, 1] = np.nan
            out[kick, 2] = np.nan
            out[kick, 5] = 2.0  # STARTS_ON_GROUND
            continue
        out[kick, 5] = 1.0  # NOT_LANDED unless it lands
        rhs(y, k[0], p, nodes, table, alpha_grid, sigma_grid, area, length, aero)
        t = 0.0
        h = first_step
        # Table coordinates at the step's start and at the previous one's (aero[6:8] holds
        # the angles of the last right-hand side evaluated at an accepted state).
        a_prev, s_prev, sign_prev, have_prev, h_last = 0.0, 0.0, 1.0, False, 1.0
        a_now, s_now, sign_now = table_coordinates(aero[6], aero[7])
        while t < max_time:
            h = min(h, max_time - t)
            h_free = h
            cut = False
            # End just past the next grid line rather than straddle it (module docstring).
            if have_prev and sign_prev == sign_now:
                reach = _time_to_grid_line(a_now, s_now, a_prev, s_prev, h_last, alpha_grid, sigma_grid) * LAND_PAST
                if SHORTEST_CUT_S < reach < h:
                    h = reach
                    cut = True
            for i in range(1, 6):
                for m in range(13):
                    acc = 0.0
                    for j in range(i):
                        acc += _A[i, j] * k[j, m]
                    stage[m] = y[m] + h * acc
                rhs(stage, k[i], p, nodes, table, alpha_grid, sigma_grid, area, length, aero)
            for m in range(13):
                acc = 0.0
                for j in range(6):
                    acc += _B[j] * k[j, m]
                y_new[m] = y[m] + h * acc
            rhs(y_new, k[6], p, nodes, table, alpha_grid, sigma_grid, area, length, aero)
            total = 0.0
            finite = True
            for m in range(13):
                acc = 0.0
                for j in range(7):
                    acc += _E[j] * k[j, m]
                scale = atol + rtol * max(abs(y[m]), abs(y_new[m]))
                e = h * acc / scale
                total += e * e
                if not math.isfinite(y_new[m]):
                    finite = False
            if not finite:
                out[kick, 5] = 3.0  # NOT_FINITE
                break
            error = math.sqrt(total / 13.0)
            if error > 1.0:  # rejected: shrink and retry
                h *= max(0.2, 0.9 * error**-0.2)
                continue
            z0, z1, d0, d1 = y[2], y_new[2], k[0, 2], k[6, 2]
            if d0 < 0.0 and d1 >= 0.0:  # the apex inside this step
                s = _root_in_step(z0, z1, d0, d1, h, True)
                height = -_hermite(z0, z1, d0, d1, h, s)
                if height > out[kick, 1]:
                    out[kick, 1] = height
                    out[kick, 2] = t + s * h
            if z1 >= 0.0:  # the ground contact inside this step
                s = _root_in_step(z0, z1, d0, d1, h, False)
                out[kick, 0] = t + s * h
                out[kick, 3] = _hermite(y[0], y_new[0], k[0, 0], k[6, 0], h, s)
                out[kick, 4] = _hermite(y[1], y_new[1], k[0, 1], k[6, 1], h, s)
                out[kick, 5] = 0.0  # LANDED
                break
            t += h
            y[:] = y_new
            k[0, :] = k[6]
            a_prev, s_prev, sign_prev, have_prev, h_last = a_now, s_now, sign_now, True, h
            a_now, s_now, sign_now = table_coordinates(aero[6], aero[7])
            h *= 10.0 if error == 0.0 else min(10.0, 0.9 * error**-0.2)
            if cut and h < h_free:  # a step cut at a grid line: back to the step the control chose
                h = h_free
        if out[kick, 5] != 0.0:
            out[kick, 1] = np.nan
            out[kick, 2] = np.nan


def ensure_compiled() -> None:
    """Compile the kernel (or load it from numba's cache) without flying anything."""
    grid = np.zeros((1, 2, 2, 4))
    axis = np.array([0.0, 90.0])
    _fly_kernel(
        np.zeros((0, 13)),
        np.zeros((0, 8)),
        np.zeros(0, dtype=np.int64),
        grid,
        axis,
        np.array([0.0, 360.0]),
        1.0,
        1.0,
        1e-7,
        1e-7,
        FIRST_STEP_S,
        1.0,
        np.zeros((0, 6)),
    )


def fly_batch(
    kicks: KickArrays,
    grid: CoefficientLookup,
    *,
    table=None,
    rtol: float = DEFAULT_TOLERANCE,
    atol: float = DEFAULT_TOLERANCE,
    max_time_s: float = 30.0,
) -> BatchOutcome:
    """Fly every kick until its ball's centre is back at ``Z_E = 0``.

    Parameters
    ----------
    kicks : KickArrays
        ``n`` kicks.
    grid : CoefficientLookup
        The coefficient tables.
    table : (n,) array of int, optional, keyword-only
        Which of ``grid``'s tables each kick uses (default: the first for all).
    rtol, atol : float, keyword-only
        Tolerances of the step control (as ``solve_ivp``'s). [1, SI units of the state]
    max_time_s : float, keyword-only
        A ball still in the air then gets ``status`` 1. [s]

    Returns
    -------
    BatchOutcome
    """
    n = kicks.n
    tables = np.zeros(n, dtype=np.int64) if table is None else np.ascontiguousarray(table, dtype=np.int64)
    params = np.ascontiguousarray(
        np.column_stack(
            [
                kicks.mass_kg,
                kicks.inertia_longitudinal_kg_m2,
                kicks.inertia_transverse_kg_m2,
                kicks.density_kg_m3,
                kicks.gravity_mps2,
                kicks.wind_x_mps,
                kicks.wind_y_mps,
                kicks.wind_z_mps,
            ]
        ),
        dtype=float,
    )
    y0 = np.ascontiguousarray(initial_states(kicks).T)
    out = np.empty((n, 6))
    _fly_kernel(
        y0,
        params,
        tables,
        np.ascontiguousarray(grid.nodes),
        grid.alpha_deg,
        grid.sigma_deg,
        grid.reference_area_m2,
        grid.reference_length_m,
        float(rtol),
        float(atol),
        FIRST_STEP_S,
        float(max_time_s),
        out,
    )
    return BatchOutcome(out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4], out[:, 5].astype(np.int8))
