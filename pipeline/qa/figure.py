"""Figures built on matplotlib's object API: no pyplot state, no backend chosen at import."""

from __future__ import annotations

from matplotlib import colormaps
from matplotlib.figure import Figure


def subplots(nrows=1, ncols=1, *, figsize, **kwargs):
    """``(Figure, axes)`` like ``pyplot.subplots``, without registering the figure with pyplot."""
    figure = Figure(figsize=figsize)
    return figure, figure.subplots(nrows, ncols, **kwargs)


def new_figure(*, figsize) -> Figure:
    """An empty figure (for 3-D axes or custom layouts)."""
    return Figure(figsize=figsize)


def colormap(name: str):
    """A registered colormap by name."""
    return colormaps[name]
