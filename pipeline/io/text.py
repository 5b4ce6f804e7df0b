"""Text products (JSON summaries, CSV tables, the HTML report), written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from .atomic import atomic_path


def write_text_atomic(text: str, path) -> Path:
    """Write a UTF-8 text file through :func:`~pipeline.io.atomic.atomic_path`."""
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
    return path


def write_json_atomic(document, path) -> Path:
    """Write JSON (indented, keys in the given order) atomically."""
    return write_text_atomic(json.dumps(document, indent=2, sort_keys=False) + "\n", path)
