"""Wind-tunnel reduction and flight simulation of a seamed rugby ball.

Stages: ``balance`` (six-component balance logs -> loads -> coefficients), ``tables``
(per-run results -> alpha-sigma table), ``psp`` (pressure-sensitive paint), ``trajectory``
(six-degree-of-freedom flight from the tables) and ``qa`` (figures). ``io`` holds every
function that opens a file; ``virtual_tunnel`` writes the demo campaign.

The library face (:mod:`pipeline.api`) is importable from here::

    import pipeline
    table = pipeline.open_table("processed/tables/coefficients.nc")
    flight = pipeline.fly(table, spin_rev_s=1.0)
"""

__version__ = "0.3.0"

from .errors import ConfigError, PipelineError, ProductError, ProductWriteError, RawDataError, ReductionError  # noqa: E402

# The API is imported on first use (PEP 562), so ``python -m pipeline`` does not pay for
# xarray before it knows which command it runs.
_API = {"open_table", "fly", "fly_many", "disperse", "reduce_balance", "reduce_psp", "Flight", "Dispersion"}
_CONFIG = {"KickConfig", "ReductionParameters", "PspParameters"}


def __getattr__(name):
    if name in _API:
        from . import api

        return getattr(api, name)
    if name in _CONFIG:
        from . import config

        return getattr(config, name)
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _API | _CONFIG)


__all__ = [
    "__version__",
    "open_table",
    "fly",
    "fly_many",
    "disperse",
    "reduce_balance",
    "reduce_psp",
    "Flight",
    "Dispersion",
    "KickConfig",
    "ReductionParameters",
    "PspParameters",
    "PipelineError",
    "ConfigError",
    "RawDataError",
    "ProductError",
    "ProductWriteError",
    "ReductionError",
]
