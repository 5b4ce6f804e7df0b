"""Saving figures: PNG, atomically, and the figure closed afterwards."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save_figure(figure, path, *, dpi=110, provenance=None) -> Path:
    """Write ``figure`` as PNG to ``path`` (temp file, then rename) and close it.

    ``provenance`` (a mapping) goes into the PNG's ``Comment`` text as JSON. The PNG
    carries no creation time, so an unchanged re-run writes the same bytes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        metadata = {"Software": None}
        if provenance is not None:
            metadata["Comment"] = json.dumps(dict(provenance), sort_keys=True, default=str)
        figure.savefig(tmp, dpi=dpi, format="png", metadata=metadata)
        os.replace(tmp, path)
    finally:
        plt.close(figure)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
