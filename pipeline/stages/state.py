"""Skipping unchanged stages: content hashes of inputs, parameters and products.

``OUT/.pipeline-state.json`` records, per stage, a key (software version, parameters and
the SHA-256 of every input file) and the hashes of the products it wrote. A stage is
fresh when its key is unchanged and every product is still there with the same bytes;
timestamps play no part.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .. import __version__
from ..io.text import write_json_atomic
from ..provenance import file_sha256

STATE_FILE = ".pipeline-state.json"


def stage_key(stage: str, inputs, parameters) -> str:
    """One hash over the software version, the stage's parameters and its input files."""
    digest = hashlib.sha256()
    digest.update(json.dumps({"stage": stage, "version": __version__, "parameters": parameters}, sort_keys=True, default=str).encode())
    for path in sorted(Path(p) for p in inputs):
        digest.update(str(path).encode())
        digest.update(file_sha256(path).encode())
    return digest.hexdigest()


def _read(out_dir) -> dict:
    path = Path(out_dir) / STATE_FILE
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def fresh_record(out_dir, stage: str, key: str):
    """The recorded entry of ``stage`` if it is still valid for ``key``, else None."""
    entry = _read(out_dir).get(stage)
    if not entry or entry.get("key") != key:
        return None
    for name, digest in entry.get("products", {}).items():
        path = Path(out_dir) / name
        if not path.exists() or file_sha256(path) != digest:
            return None
    return entry


def record_stage(out_dir, stage: str, key: str, products, figures: dict, failures: list[str]) -> None:
    """Remember what a stage wrote (only after a complete, successful run)."""
    out_dir = Path(out_dir)
    state = _read(out_dir)
    state[stage] = {
        "key": key,
        "products": {str(Path(p).resolve().relative_to(out_dir.resolve())): file_sha256(p) for p in products},
        "figures": figures,
        "failures": failures,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(state, out_dir / STATE_FILE)
