"""Provenance of products: input hashes, software version, parameters."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from pathlib import Path

from . import __version__


def file_sha256(path) -> str:
    """SHA-256 of a file's bytes, as hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def input_hashes(paths: Iterable[Path], root) -> dict[str, str]:
    """``{path relative to root: sha256}`` for every input, sorted by path."""
    root = Path(root)
    out = {}
    for p in sorted(Path(p) for p in paths):
        try:
            key = str(p.relative_to(root))
        except ValueError:
            key = str(p)
        out[key] = file_sha256(p)
    return out


def combined_hash(hashes: Mapping[str, str]) -> str:
    """One SHA-256 over a mapping of names to hashes (order-independent)."""
    return hashlib.sha256(json.dumps(dict(sorted(hashes.items()))).encode()).hexdigest()


def provenance_attrs(stage: str, inputs: Mapping[str, str], parameters: Mapping) -> dict[str, str]:
    """Global attributes every product carries.

    No wall-clock time goes in, so an unchanged re-run writes the same product.
    """
    return {
        "software": "rugby-tunnel-pipeline",
        "software_version": __version__,
        "history": f"rugby-tunnel-pipeline {__version__}: {stage} stage",
        "pipeline_stage": stage,
        "input_sha256": json.dumps(dict(inputs), sort_keys=True),
        "inputs_combined_sha256": combined_hash(inputs),
        "parameters": json.dumps(dict(parameters), sort_keys=True, default=str),
    }


def provenance_document(attrs: Mapping[str, str]) -> dict:
    """:func:`provenance_attrs` for a JSON product: the JSON-valued entries decoded."""
    return {k: (json.loads(v) if k in ("input_sha256", "parameters") else v) for k, v in attrs.items()}


def cf_global_attrs(title: str, source: str, references: str) -> dict[str, str]:
    """The CF global attributes every NetCDF product carries."""
    return {
        "Conventions": "CF-1.8",
        "title": title,
        "institution": "rugby-tunnel-pipeline user",
        "source": source,
        "references": references,
    }
