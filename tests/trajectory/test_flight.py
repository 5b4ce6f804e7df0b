"""Flight validation: analytic cases, torque-free motion, the symmetry rule, convergence."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pipeline.config import KickConfig
from pipeline.trajectory.aerodynamics import CoefficientLookup, aerodynamic_loads_body
from pipeline.trajectory.flight import QUAT, RATE, flight_summary, simulate_flight
from pipeline.trajectory.kinematics import quaternion_to_dcm
from pipeline.virtual_tunnel import reference_coefficients

G = 9.80665
ALPHA = np.arange(0.0, 90.1, 5.0)
SIGMA = np.arange(0.0, 360.0, 5.0)


def _formula_lookup(**over):
    a, s = np.meshgrid(ALPHA, SIGMA, indexing="ij")
    c = reference_coefficients(a, s)
    c.update({k: np.broadcast_to(v, a.shape) for k, v in over.items()})
    return CoefficientLookup.from_arrays(ALPHA, SIGMA, c["CD"], c["CL"], c["CY"], c["CM"], reference_area_m2=0.028353, reference_length_m=0.3)


def _kick(initial=None, air=None, sim=None):
    k = KickConfig()
    return dataclasses.replace(
        k,
        initial=dataclasses.replace(k.initial, **(initial or {})),
        air=dataclasses.replace(k.air, **(air or {})),
        simulation=dataclasses.replace(k.simulation, **(sim or {})),
    )


def test_vacuum_parabola():
    # No air: Z(t) = Z0 - v sin(g) t + g t^2 / 2, X(t) = X0 + v cos(g) t.
    kick = _kick(air={"density_kg_m3": 0.0}, sim={"rtol": 1e-10, "atol": 1e-10})
    result = simulate_flight(kick, _formula_lookup())
    v, gam, z0 = 25.0, math.radians(70.0), -0.5
    vz = v * math.sin(gam)
    t_land = (vz + math.sqrt(vz**2 - 2 * G * z0)) / G
    assert result.hang_time_s == pytest.approx(t_land, abs=1e-7)
    assert result.max_height_m == pytest.approx(0.5 + vz**2 / (2 * G), abs=1e-7)
    summary = flight_summary(result)
    assert summary["range_m"] == pytest.approx(v * math.cos(gam) * t_land, abs=1e-4)
    assert summary["lateral_deviation_m"] == pytest.approx(0.0, abs=1e-9)
    t = result.time_s
    np.testing.assert_allclose(-result.state[:, 2], 0.5 + vz * t - G * t**2 / 2, atol=1e-7)


def test_constant_drag_vertical_fall():
    # Constant C_D, no lift: v(t) = vt tanh(g t / vt + atanh(v0 / vt)),
    # fallen distance s(t) = vt^2 / g * ln(cosh(g t / vt + a0) / cosh(a0)).
    cd, rho, mass, area = 0.5, 1.2, 0.42, 0.028353
    lookup = _formula_lookup(CD=cd, CL=0.0, CY=0.0, CM=0.0)
    kick = _kick(
        initial={"position_m": (0.0, 0.0, -100.0), "speed_mps": 2.0, "elevation_deg": -90.0, "pitch_deg": -30.0, "spin_rev_s": 0.0},
        air={"density_kg_m3": rho},
        sim={"rtol": 1e-10, "atol": 1e-10},
    )
    result = simulate_flight(kick, lookup)
    vt = math.sqrt(2 * mass * G / (rho * area * cd))
    a0 = math.atanh(2.0 / vt)
    fallen = lambda t: vt**2 / G * math.log(math.cosh(G * t / vt + a0) / math.cosh(a0))  # noqa: E731
    t_land = brentq(lambda t: fallen(t) - 100.0, 0.1, 60.0)
    assert result.hang_time_s == pytest.approx(t_land, abs=1e-6)
    speed = np.linalg.norm(result.state[-1, 3:6])
    assert speed == pytest.approx(vt * math.tanh(G * t_land / vt + a0), rel=1e-7)


def test_torque_free_precession_energy_and_momentum():
    # No air: P stays constant, (Q, R) turns at (I_L - I_T) P / I_T in body axes, and the
    # kinetic energy and the field-axis angular momentum are conserved.
    kick = _kick(air={"density_kg_m3": 0.0}, initial={"spin_rev_s": 3.0, "spin_elevation_deg": 40.0}, sim={"rtol": 1e-11, "atol": 1e-11})
    result = simulate_flight(kick, _formula_lookup())
    i_l, i_t = kick.ball.inertia_longitudinal_kg_m2, kick.ball.inertia_transverse_kg_m2
    p, q, r = result.state[:, RATE].T
    t = result.time_s
    np.testing.assert_allclose(p, p[0], atol=1e-9)
    rate = (i_l - i_t) * p[0] / i_t
    expected = (q[0] + 1j * r[0]) * np.exp(1j * rate * t)
    np.testing.assert_allclose(q + 1j * r, expected, atol=1e-7)
    energy = 0.5 * (i_l * p**2 + i_t * (q**2 + r**2))
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    dcm = quaternion_to_dcm(result.state[:, QUAT])
    h_field = np.einsum("nij,nj->ni", dcm, np.column_stack([i_l * p, i_t * q, i_t * r]))
    np.testing.assert_allclose(h_field, np.broadcast_to(h_field[0], h_field.shape), atol=1e-9)
    assert abs(rate) > 0.5  # the body really precesses in this case


@pytest.mark.parametrize("seed", range(5))
def test_symmetry_beyond_90_gives_the_half_turned_force(seed):
    # conventions.md: the ball is symmetric under a half turn about z_b, (U,V,W) -> (-U,-V,W).
    # The force and moment at alpha > 90 from the mapped table must equal the half-turned
    # loads computed directly from the table at the mirrored (alpha <= 90) velocity.
    lookup = _formula_lookup()
    rng = np.random.default_rng(20261214 + seed)
    for _ in range(50):
        u = -rng.uniform(0.5, 20.0)  # alpha > 90
        v, w = rng.normal(0.0, 10.0, 2)
        mapped = np.array(aerodynamic_loads_body(u, v, w, 1.2, lookup)[:6])
        direct = np.array(aerodynamic_loads_body(-u, -v, w, 1.2, lookup)[:6])
        assert aerodynamic_loads_body(u, v, w, 1.2, lookup)[6] > 90.0
        turn = np.array([-1.0, -1.0, 1.0, -1.0, -1.0, 1.0])
        np.testing.assert_allclose(mapped, turn * direct, atol=1e-12)


def test_hang_time_converges_to_a_millisecond():
    lookup = _formula_lookup()
    default = simulate_flight(KickConfig(), lookup)
    tight = simulate_flight(_kick(sim={"method": "DOP853", "rtol": 1e-11, "atol": 1e-11}), lookup)
    assert abs(default.hang_time_s - tight.hang_time_s) < 1e-3
    assert abs(default.max_height_m - tight.max_height_m) < 1e-3


def test_paper_fig10_from_the_stand_in_model():
    # reference-model.md: the stand-in coefficients give a hang time of about 4.2 s and a
    # maximum height of about 21.2 m for the Fig. 10 kick.
    result = simulate_flight(KickConfig(), _formula_lookup())
    assert result.hang_time_s == pytest.approx(4.2, abs=0.1)
    assert result.max_height_m == pytest.approx(21.2, abs=0.4)


def test_steady_wind_is_relative_motion():
    # A cross wind pushes the ball downwind; no wind and a wind-free table give symmetry.
    lookup = _formula_lookup(CY=0.0)
    calm = flight_summary(simulate_flight(KickConfig(), lookup))
    windy = flight_summary(simulate_flight(_kick(air={"wind_mps": (0.0, 5.0, 0.0)}), lookup))
    assert windy["lateral_deviation_m"] > calm["lateral_deviation_m"] + 1.0
