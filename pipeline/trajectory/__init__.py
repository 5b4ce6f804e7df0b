"""Trajectory stage: six-degree-of-freedom flight of the ball from the alpha-sigma tables.

The paper's Eqs. 1, 3-9 and 12-17 in body axes with quaternions (conventions.md), with
the corrected 3-2-1 Euler-to-quaternion conversion. One compiled right-hand side
(:mod:`.kernel`) serves the single kick (``solve_ivp``) and the batches (:mod:`.integrator`).
"""

from .aerodynamics import CoefficientLookup, aerodynamic_loads_body
from .batch import fly_kicks
from .flight import FlightResult, flight_dataset, flight_summary, simulate_flight
from .integrator import BatchOutcome, KickArrays, fly_batch, kick_arrays
from .kinematics import euler_to_quaternion, quaternion_to_dcm

__all__ = [
    "euler_to_quaternion",
    "quaternion_to_dcm",
    "CoefficientLookup",
    "aerodynamic_loads_body",
    "FlightResult",
    "simulate_flight",
    "flight_summary",
    "flight_dataset",
    "BatchOutcome",
    "KickArrays",
    "fly_batch",
    "kick_arrays",
    "fly_kicks",
]
