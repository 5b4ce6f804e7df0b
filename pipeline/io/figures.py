"""Saving figures: PNG, atomically, and the figure closed afterwards."""

from __future__ import annotations

import json
from pathlib import Path

from .atomic import atomic_path


def save_figure(figure, path, *, dpi=110, provenance=None) -> Path:
    """Write ``figure`` (a :class:`matplotlib.figure.Figure`) as PNG to ``path``, atomically.

    ``provenance`` (a mapping) goes into the PNG's ``Comment`` text as JSON. The PNG
    carries no creation time, so an unchanged re-run writes the same bytes. Figures are
    built without pyplot (:mod:`pipeline.qa.figure`), so nothing needs closing.
    """
    path = Path(path)
    metadata: dict[str, str | None] = {"Software": None}
    if provenance is not None:
        metadata["Comment"] = json.dumps(dict(provenance), sort_keys=True, default=str)
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=dpi, format="png", metadata=metadata)
    return path
