"""Equations of motion (Eqs. 1, 3-9, 14-17), the integration, and the flight products."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..config import KickConfig
from ..errors import PipelineError
from ..provenance import cf_global_attrs
from .aerodynamics import RAD, CoefficientLookup, aerodynamic_loads_body
from .kernel import QUATERNION_NORM_GAIN  # noqa: F401 - re-exported
from .kernel import rhs as kernel_rhs
from .kinematics import direction_vector, euler_to_quaternion, quaternion_to_dcm, quaternion_to_euler

#: Named slices of the state vector.
POS = slice(0, 3)  # X_E, Y_E, Z_E [m]
VEL = slice(3, 6)  # U, V, W: inertial velocity, body axes [m/s]
RATE = slice(6, 9)  # P, Q, R [rad/s]
QUAT = slice(9, 13)  # chi, xi, eta, zeta


class FlightError(PipelineError):
    """A flight that cannot be completed (never lands in the time limit, integrator failure)."""


def initial_state(kick: KickConfig) -> np.ndarray:
    """The state at the kick: position, body velocity, body rates, quaternion (13,)."""
    ini = kick.initial
    quaternion = euler_to_quaternion(ini.yaw_deg * RAD, ini.pitch_deg * RAD, ini.roll_deg * RAD)
    dcm = quaternion_to_dcm(quaternion)
    velocity_field = ini.speed_mps * direction_vector(ini.elevation_deg * RAD, ini.azimuth_deg * RAD)
    spin_field = 2 * math.pi * ini.spin_rev_s * direction_vector(ini.spin_elevation_deg * RAD, ini.spin_azimuth_deg * RAD)
    state = np.empty(13)
    state[POS] = ini.position_m
    state[VEL] = dcm.T @ velocity_field
    state[RATE] = dcm.T @ spin_field
    state[QUAT] = quaternion
    return state


def ball_and_air(kick: KickConfig) -> np.ndarray:
    """The (8,) parameters of the compiled right-hand side (``kernel.MASS ... WZ``)."""
    ball, air = kick.ball, kick.air
    return np.array(
        [ball.mass_kg, ball.inertia_longitudinal_kg_m2, ball.inertia_transverse_kg_m2, air.density_kg_m3, air.gravity_mps2, *air.wind_mps], dtype=float
    )


def make_rhs(kick: KickConfig, lookup: CoefficientLookup):
    """The right-hand side ``dy/dt = f(t, y)`` for one ball, air and table.

    It calls the compiled :func:`pipeline.trajectory.kernel.rhs`, the same function the
    batch integrator runs.
    """
    params = ball_and_air(kick)
    aero = np.empty(12)
    nodes, alpha, sigma = lookup.nodes, lookup.alpha_deg, lookup.sigma_deg
    area, length = lookup.reference_area_m2, lookup.reference_length_m

    def f(t, y):
        out = np.empty(13)
        kernel_rhs(np.ascontiguousarray(y, dtype=float), out, params, nodes, 0, alpha, sigma, area, length, aero)
        return out

    return f


@dataclass(frozen=True)
class FlightResult:
    """A simulated flight: samples of the state, the landing and the apex.

    ``time_s`` (n,), ``state`` (n, 13) sampled uniformly plus the landing instant;
    ``hang_time_s`` is when the centre returns to ``Z_E = 0``; ``apex_time_s`` and
    ``max_height_m`` where ``-Z_E`` is largest.
    """

    kick: KickConfig
    time_s: np.ndarray
    state: np.ndarray
    hang_time_s: float
    apex_time_s: float
    max_height_m: float
    landing_state: np.ndarray
    n_rhs: int


def simulate_flight(kick: KickConfig, lookup: CoefficientLookup, *, dense: bool = True) -> FlightResult:
    """Integrate one kick until the ball's centre is back at ``Z_E = 0``.

    ``simulation.method`` (default RK45, Dormand-Prince 5(4): the bilinear table makes the
    right-hand side only piecewise smooth, where it needs a third of the evaluations of
    DOP853 for the same landing time) with the kick's tolerances, a terminal ground-contact event and an apex event
    (``dZ_E/dt = 0`` going up to down); with ``dense`` the dense output is sampled at
    ``simulation.output_rate_hz``.

    Raises
    ------
    FlightError
        The ball does not land within ``simulation.max_time_s`` or the integrator fails.
    """
    from scipy.integrate import solve_ivp  # here: batches (--kicks, dispersion) never import it

    sim = kick.simulation
    rhs = make_rhs(kick, lookup)
    y0 = initial_state(kick)
    if y0[2] >= 0.0:
        raise FlightError(f"kick '{kick.name}': the ball starts at or below the ground (Z_E = {y0[2]:g} m >= 0)")

    def ground(t, y):
        return y[2]

    ground.terminal = True  # type: ignore[attr-defined]  # solve_ivp's event protocol
    ground.direction = 1.0  # type: ignore[attr-defined]

    def apex(t, y):  # dZ_E/dt: the third row of Eq. 1 (no aerodynamics needed)
        c0, c1, c2, c3 = y[QUAT] / np.linalg.norm(y[QUAT])
        u, v, w = y[VEL]
        return 2 * (c3 * c1 - c0 * c2) * u + 2 * (c2 * c3 + c0 * c1) * v + (c0 * c0 + c3 * c3 - c1 * c1 - c2 * c2) * w

    apex.direction = 1.0  # type: ignore[attr-defined]

    solution = solve_ivp(rhs, (0.0, sim.max_time_s), y0, method=sim.method, rtol=sim.rtol, atol=sim.atol, events=(ground, apex), dense_output=dense)
    if solution.status == -1:
        raise FlightError(f"kick '{kick.name}': integration failed ({solution.message})")
    if not solution.t_events[0].size:
        raise FlightError(f"kick '{kick.name}': the ball has not landed after max_time_s = {sim.max_time_s:g} s")
    hang = float(solution.t_events[0][0])
    landing = solution.y_events[0][0]
    if solution.t_events[1].size:
        heights = -solution.y_events[1][:, 2]
        k = int(np.argmax(heights))
        apex_time, max_height = float(solution.t_events[1][k]), float(heights[k])
    else:  # kicked downward: the highest point is the start
        apex_time, max_height = 0.0, float(-y0[2])
    if dense:
        times = np.arange(0.0, hang, 1.0 / sim.output_rate_hz)
        times = np.append(times, hang)
        states = solution.sol(times).T
        states[-1] = landing
    else:
        times, states = solution.t, solution.y.T
    quat = states[:, QUAT]
    states[:, QUAT] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return FlightResult(kick, times, states, hang, apex_time, max_height, landing, int(solution.nfev))


def flight_summary(result: FlightResult) -> dict:
    """The ``<name>.json`` summary of interfaces.md."""
    x0, y0 = result.kick.initial.position_m[:2]
    xl, yl = float(result.landing_state[0]), float(result.landing_state[1])
    return {
        "name": result.kick.name,
        "hang_time_s": round(result.hang_time_s, 4),
        "max_height_m": round(result.max_height_m, 4),
        "landing_position_m": [round(xl, 4), round(yl, 4)],
        "range_m": round(xl - x0, 4),
        "lateral_deviation_m": round(yl - y0, 4),
        "apex_time_s": round(result.apex_time_s, 4),
    }


def flight_history(result: FlightResult, lookup: CoefficientLookup):
    """Derived time histories: field velocity, alpha, sigma, coefficients, body loads."""
    kick = result.kick
    dcm = quaternion_to_dcm(result.state[:, QUAT])
    body_velocity = result.state[:, VEL]
    field_velocity = np.einsum("nij,nj->ni", dcm, body_velocity)
    wind_body = np.einsum("nji,j->ni", dcm, np.asarray(kick.air.wind_mps))
    relative = body_velocity - wind_body
    loads = np.array([aerodynamic_loads_body(row[0], row[1], row[2], kick.air.density_kg_m3, lookup) for row in relative])
    yaw, pitch, roll = quaternion_to_euler(result.state[:, QUAT])
    return {
        "field_velocity": field_velocity,
        "force_body": loads[:, 0:3],
        "moment_body": loads[:, 3:6],
        "alpha_deg": loads[:, 6],
        "sigma_deg": loads[:, 7],
        "coefficients": loads[:, 8:12],
        "euler_deg": np.column_stack([yaw, pitch, roll]) / RAD,
    }


def flight_dataset(result: FlightResult, lookup: CoefficientLookup) -> xr.Dataset:
    """The ``<name>.nc`` time history (CF attributes)."""
    h = flight_history(result, lookup)
    s = result.state
    ds = xr.Dataset(
        coords={
            "t": ("t", result.time_s, {"long_name": "time since the kick", "units": "s"}),
            "axis": ("axis", np.arange(3, dtype=np.int32), {"long_name": "axis index (0 x, 1 y, 2 z)"}),
            "quaternion_component": (
                "quaternion_component",
                np.arange(4, dtype=np.int32),
                {"long_name": "quaternion component index (0 chi scalar, 1 xi, 2 eta, 3 zeta)"},
            ),
        }
    )

    def add(name, dims, data, long_name, units):
        ds[name] = (dims, data, {"long_name": long_name, "units": units})

    add("position", ("t", "axis"), s[:, POS], "position of the ball centre, field axes (Z_E down)", "m")
    add("height", ("t",), -s[:, 2], "height of the ball centre above the ground", "m")
    add("velocity_body", ("t", "axis"), s[:, VEL], "velocity (U, V, W), body axes", "m s-1")
    add("velocity", ("t", "axis"), h["field_velocity"], "velocity, field axes", "m s-1")
    add("angular_velocity", ("t", "axis"), s[:, RATE], "angular velocity (P, Q, R), body axes", "rad s-1")
    ds["quaternion"] = (("t", "quaternion_component"), s[:, QUAT], {"long_name": "attitude quaternion body to field", "units": "1"})
    add("euler_angles", ("t", "axis"), h["euler_deg"], "3-2-1 Euler angles (yaw, pitch, roll)", "degree")
    add("alpha", ("t",), h["alpha_deg"], "angle of attack", "degree")
    add("sigma", ("t",), h["sigma_deg"], "lace angle", "degree")
    for k, name in enumerate(("CD", "CL", "CY", "CM")):
        add(name, ("t",), h["coefficients"][:, k], f"{name} used by the equations of motion", "1")
    add("aerodynamic_force", ("t", "axis"), h["force_body"], "aerodynamic force (X_a, Y_a, Z_a), body axes", "N")
    add("aerodynamic_moment", ("t", "axis"), h["moment_body"], "aerodynamic moment (L_a, M_a, N_a), body axes", "N m")
    summary = flight_summary(result)
    ds.attrs.update(
        {
            **cf_global_attrs(
                f"Six-degree-of-freedom flight of a rugby ball: kick '{result.kick.name}'",
                f"paper Eqs. 1, 3-9, 12-17 integrated with {result.kick.simulation.method}",
                "conventions.md, interfaces.md of the rugby-tunnel pipeline",
            ),
            "hang_time_s": summary["hang_time_s"],
            "max_height_m": summary["max_height_m"],
            "lateral_deviation_m": summary["lateral_deviation_m"],
            "range_m": summary["range_m"],
            "rhs_evaluations": result.n_rhs,
        }
    )
    return ds
