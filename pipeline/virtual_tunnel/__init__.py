"""The virtual tunnel: a realistic raw campaign from the stand-in ball (the demo and fixtures)."""

from .reference_model import reference_coefficients, body_axes_in_tunnel
from .campaign import BalanceDemoSettings, write_demo_campaign, write_balance_campaign, write_psp_campaign
from .psp import PspDemoSettings, PspCondition, DEMO_CONDITIONS

__all__ = [
    "reference_coefficients",
    "body_axes_in_tunnel",
    "BalanceDemoSettings",
    "write_demo_campaign",
    "write_balance_campaign",
    "write_psp_campaign",
    "PspDemoSettings",
    "PspCondition",
    "DEMO_CONDITIONS",
]
