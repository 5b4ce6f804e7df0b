"""Provenance of products: input hashes, software version, parameters."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from contextlib import contextmanager
from pathlib import Path

from . import __version__

#: Digests kept while :func:`hashes_remembered` is active, by file identity.
_REMEMBERED: dict | None = None


@contextmanager
def hashes_remembered():
    """Within: each file is hashed once, and again only if its identity changes (device,
    inode, size, modification time in ns).

    One stage's run hashes its inputs for its key (is it fresh?) and again for its
    products' provenance: 320 MB of sha256 for the demo's PSP images. The memory lasts
    for the one run only, so a file changed between two runs of a long-lived process
    (``watch``) is always read again.
    """
    global _REMEMBERED
    outer = _REMEMBERED
    if outer is None:
        _REMEMBERED = {}
    try:
        yield
    finally:
        _REMEMBERED = outer


def file_sha256(path) -> str:
    """SHA-256 of a file's bytes, as hex (remembered under :func:`hashes_remembered`)."""
    identity = None
    if _REMEMBERED is not None:
        stat = os.stat(path)
        identity = (os.fspath(path), stat.st_dev, stat.st_ino, stat.st_size, stat.st_mtime_ns)
        if identity in _REMEMBERED:
            return _REMEMBERED[identity]
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    if identity is not None and _REMEMBERED is not None:
        _REMEMBERED[identity] = digest.hexdigest()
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
