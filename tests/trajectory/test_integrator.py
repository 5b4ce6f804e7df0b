"""The batch integrator: against the single-kick path at tight tolerance, an analytic
flight, and the same outcomes whatever the blocks or the number of workers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pipeline.config import KickConfig
from pipeline.trajectory.aerodynamics import CoefficientLookup
from pipeline.trajectory.batch import fly_kicks
from pipeline.trajectory.flight import simulate_flight
from pipeline.trajectory.integrator import LANDED, NOT_LANDED, STARTS_ON_GROUND, fly_batch, kick_arrays

ALPHA = np.arange(0.0, 91.0, 15.0)
SIGMA = np.arange(0.0, 360.0, 10.0)


def _table_arrays():
    """A table shaped like the paper's: CD, CL and CM over alpha, a CY with four cycles per
    turn of sigma (the seams), on the demo's grid."""
    a = np.radians(ALPHA)[:, None]
    s = np.radians(SIGMA)[None, :]
    cd = 0.12 + 0.45 * np.sin(a) ** 2 + 0.0 * s
    cl = 0.35 * np.sin(2 * a) + 0.0 * s
    cy = 0.03 * np.sin(a) * np.sin(4 * s)
    cm = -0.05 * np.sin(2 * a) + 0.0 * s
    return cd, cl, cy, cm


AREA, LENGTH = 0.0254, 0.29


@pytest.fixture(scope="module")
def lookups():
    cd, cl, cy, cm = _table_arrays()
    lookup = CoefficientLookup.from_arrays(ALPHA, SIGMA, cd, cl, cy, cm, reference_area_m2=AREA, reference_length_m=LENGTH)
    grid = CoefficientLookup.from_stack(ALPHA, SIGMA, np.stack([cd, cl, cy, cm], axis=-1), reference_area_m2=AREA, reference_length_m=LENGTH)
    return lookup, grid


def _varied_columns(n, seed):
    rng = np.random.default_rng(seed)
    return {
        "speed_mps": 25 + rng.normal(0, 3, n),
        "elevation_deg": rng.uniform(30, 80, n),
        "spin_rev_s": rng.uniform(0.1, 5.0, n),
        "pitch_deg": rng.uniform(0, 90, n),
        "roll_deg": rng.uniform(0, 360, n),
        "wind_y_mps": rng.normal(0, 2, n),
    }


def _kick_config(base: KickConfig, columns, k, **simulation):
    initial = {c: float(v[k]) for c, v in columns.items() if not c.startswith("wind")}
    wind = (0.0, float(columns["wind_y_mps"][k]), 0.0)
    return dataclasses.replace(
        base,
        initial=dataclasses.replace(base.initial, **initial),
        air=dataclasses.replace(base.air, wind_mps=wind),
        simulation=dataclasses.replace(base.simulation, **simulation),
    )


def test_batch_matches_a_tight_single_kick_reference(lookups):
    # Issue 10: hang time within 1e-4 s and landing point within 3 mm of an rtol 1e-11
    # reference, on fast and slow spins, pitched and rolled balls, cross winds.
    lookup, grid = lookups
    base = KickConfig()
    n = 12
    columns = _varied_columns(n, seed=3)
    outcome = fly_batch(kick_arrays(columns, n, base), grid)
    assert (outcome.status == LANDED).all()
    for k in range(n):
        ref = simulate_flight(_kick_config(base, columns, k, rtol=1e-11, atol=1e-11), lookup, dense=False)
        assert abs(outcome.hang_time_s[k] - ref.hang_time_s) < 1e-4
        assert math.hypot(outcome.landing_x_m[k] - ref.landing_state[0], outcome.landing_y_m[k] - ref.landing_state[1]) < 3e-3
        assert abs(outcome.max_height_m[k] - ref.max_height_m) < 3e-3


def test_a_flight_in_vacuum_is_the_parabola(lookups):
    # Analytic: with no air and no spin the body-axis equations are polynomial in time,
    # so the centre flies the parabola to rounding (with spin, to the tolerance).
    _, grid = lookups
    n = 5
    speed = np.linspace(10.0, 30.0, n)
    elevation = np.linspace(20.0, 80.0, n)
    kicks = kick_arrays({"speed_mps": speed, "elevation_deg": elevation, "density_kg_m3": np.zeros(n), "spin_rev_s": np.zeros(n)}, n, KickConfig())
    outcome = fly_batch(kicks, grid)
    g, z0 = 9.80665, 0.5
    vz = speed * np.sin(np.radians(elevation))
    vx = speed * np.cos(np.radians(elevation))
    hang = (vz + np.sqrt(vz**2 + 2 * g * z0)) / g
    np.testing.assert_allclose(outcome.hang_time_s, hang, atol=1e-9)
    np.testing.assert_allclose(outcome.landing_x_m, 50.0 + vx * hang, atol=1e-8)
    np.testing.assert_allclose(outcome.landing_y_m, 35.0, atol=1e-9)
    np.testing.assert_allclose(outcome.max_height_m, z0 + vz**2 / (2 * g), atol=1e-9)
    np.testing.assert_allclose(outcome.apex_time_s, vz / g, atol=1e-9)


def test_outcomes_do_not_depend_on_blocks_or_workers(lookups):
    # Each kick depends on its own row only: serial, blocked and forked give the same bits.
    _, grid = lookups
    n = 40
    kicks = kick_arrays(_varied_columns(n, seed=5), n, KickConfig())
    serial = fly_batch(kicks, grid)
    pooled = fly_kicks(kicks, grid, workers=2)
    pieces = [fly_batch(kicks.take(slice(a, a + 7)), grid) for a in range(0, n, 7)]
    for name in ("hang_time_s", "landing_x_m", "landing_y_m", "max_height_m", "status"):
        np.testing.assert_array_equal(getattr(pooled, name), getattr(serial, name))
        np.testing.assert_array_equal(np.concatenate([getattr(p, name) for p in pieces]), getattr(serial, name))


def test_each_kick_flies_its_own_table(lookups):
    # The dispersion's perturbed tables: kick k with table 1 is the kick flown on table 1 alone.
    _, grid = lookups
    cd, cl, cy, cm = _table_arrays()
    other = np.stack([cd * 1.2, cl, cy * 0.0, cm], axis=-1)
    two = CoefficientLookup.from_stack(ALPHA, SIGMA, np.stack([np.stack([cd, cl, cy, cm], axis=-1), other]), reference_area_m2=AREA, reference_length_m=LENGTH)
    n = 6
    kicks = kick_arrays(_varied_columns(n, seed=7), n, KickConfig())
    mixed = fly_kicks(kicks, two, table=np.array([0, 1, 0, 1, 1, 0]), workers=1)
    alone = fly_batch(kicks, CoefficientLookup.from_stack(ALPHA, SIGMA, other, reference_area_m2=AREA, reference_length_m=LENGTH))
    first = fly_batch(kicks, grid)
    for k, t in enumerate([0, 1, 0, 1, 1, 0]):
        expected = alone if t else first
        assert mixed.hang_time_s[k] == expected.hang_time_s[k]
        assert mixed.landing_y_m[k] == expected.landing_y_m[k]
    assert not np.allclose(alone.hang_time_s, first.hang_time_s)


def test_status_of_flights_that_cannot_land(lookups):
    _, grid = lookups
    kicks = kick_arrays({"z_m": np.array([-0.5, 0.0, 0.2, -0.5])}, 4, KickConfig())
    outcome = fly_batch(kicks, grid, max_time_s=2.0)
    assert list(outcome.status) == [NOT_LANDED, STARTS_ON_GROUND, STARTS_ON_GROUND, NOT_LANDED]
    assert np.isnan(outcome.hang_time_s).all() and np.isnan(outcome.max_height_m).all()
