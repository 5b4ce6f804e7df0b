"""Placeholder until the trajectory stage lands (issue 3)."""


def add_trajectory_parser(sub):
    return None
