"""Trajectory stage: six-degree-of-freedom flight of the ball from the alpha-sigma tables.

The paper's Eqs. 1, 3-9 and 12-17 in body axes with quaternions (conventions.md), with
the corrected 3-2-1 Euler-to-quaternion conversion.
"""

from .kinematics import euler_to_quaternion, quaternion_to_dcm
from .aerodynamics import CoefficientLookup, aerodynamic_loads_body
from .flight import FlightResult, simulate_flight, flight_summary, flight_dataset

__all__ = [
    "euler_to_quaternion",
    "quaternion_to_dcm",
    "CoefficientLookup",
    "aerodynamic_loads_body",
    "FlightResult",
    "simulate_flight",
    "flight_summary",
    "flight_dataset",
]
