"""Balance stage: A/D counts -> bridge outputs -> loads -> aerodynamic coefficients.

Pure functions on arrays in SI units; files are read in :mod:`pipeline.io`.
"""

from .air import air_density, reynolds_number, sutherland_viscosity
from .axes import (
    balance_to_tunnel,
    misalignment_rotation,
    moments_to_ball_centre,
    tunnel_to_wind_loads,
)
from .bridge import clipped_sample_count, counts_to_mvv, replace_spikes
from .loads import LoadSolution, load_products, solve_balance_loads
from .statistics import batch_means_standard_error, ratio_mean_and_standard_error
from .zero import interpolate_zero

__all__ = [
    "counts_to_mvv",
    "clipped_sample_count",
    "replace_spikes",
    "LoadSolution",
    "load_products",
    "solve_balance_loads",
    "interpolate_zero",
    "misalignment_rotation",
    "balance_to_tunnel",
    "moments_to_ball_centre",
    "tunnel_to_wind_loads",
    "air_density",
    "sutherland_viscosity",
    "reynolds_number",
    "batch_means_standard_error",
    "ratio_mean_and_standard_error",
]
