"""The virtual tunnel: a realistic raw campaign from the stand-in ball (the demo and fixtures)."""

from .campaign import QUICK_BALANCE, BalanceDemoSettings, write_balance_campaign, write_demo_campaign, write_psp_campaign
from .psp import DEMO_CONDITIONS, PspCondition, PspDemoSettings
from .reference_model import body_axes_in_tunnel, reference_coefficients

__all__ = [
    "reference_coefficients",
    "body_axes_in_tunnel",
    "BalanceDemoSettings",
    "QUICK_BALANCE",
    "write_demo_campaign",
    "write_balance_campaign",
    "write_psp_campaign",
    "PspDemoSettings",
    "PspCondition",
    "DEMO_CONDITIONS",
]
