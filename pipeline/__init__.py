"""Wind-tunnel reduction and flight simulation of a seamed rugby ball.

Stages: ``balance`` (six-component balance logs -> loads -> coefficients), ``tables``
(per-run results -> alpha-sigma table), ``psp`` (pressure-sensitive paint), ``trajectory``
(six-degree-of-freedom flight from the tables) and ``qa`` (figures). ``io`` holds every
function that opens a file; ``virtual_tunnel`` writes the demo campaign.
"""

__version__ = "0.2.0"
