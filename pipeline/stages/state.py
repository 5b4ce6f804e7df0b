"""The record of what each stage last did in an output folder, and the rules it enforces.

``OUT/.pipeline-state.json`` holds, per stage, a key (software version, parameters and
the SHA-256 of every input file), the hashes of the products it wrote, its status and the
inputs that failed. Two rules follow from it:

- A stage is *fresh* (skipped by ``all``) when its key is unchanged and every product is
  still there with the same bytes; timestamps play no part.
- Nothing in ``OUT`` looks current when it is not: after a stage runs, a product it wrote
  last time but not this time (a PSP condition whose images broke, a figure no longer
  drawn) is removed, and after a stage fails, every product of its previous run is removed.
  A file is removed only while it still holds the bytes the record names, so a product
  since rewritten by another stage or kick is never touched.
"""

from __future__ import annotations

import hashlib
import json
import os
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
        try:
            digest.update(file_sha256(path).encode())
        except OSError as exc:  # unreadable: the stage itself will say so; the key must differ
            digest.update(f"unreadable {exc.errno}".encode())
    return digest.hexdigest()


def read_state(out_dir) -> dict:
    """Every stage's record (``{}`` when there is none or it is unreadable)."""
    path = Path(out_dir) / STATE_FILE
    try:
        state = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return state if isinstance(state, dict) else {}


def _hash_or_none(path: Path):
    try:
        return file_sha256(path)
    except OSError:
        return None


def fresh_record(out_dir, stage: str, key: str):
    """The recorded entry of ``stage`` if it is still valid for ``key``, else None."""
    entry = read_state(out_dir).get(stage)
    if not entry or entry.get("key") != key or entry.get("status") == "failed":
        return None
    for name, digest in entry.get("products", {}).items():
        if _hash_or_none(Path(out_dir) / name) != digest:
            return None
    return entry


def _relative(path, out_dir: Path) -> str:
    return str(Path(path).resolve().relative_to(out_dir.resolve()))


def _remove_unchanged(out_dir: Path, products: dict, keep=()) -> list[str]:
    removed = []
    for name, digest in products.items():
        if name in keep:
            continue
        path = out_dir / name
        if _hash_or_none(path) == digest:
            try:
                os.unlink(path)
                removed.append(name)
            except OSError:
                pass
    return removed


def record_stage(out_dir, stage: str, key: str, products, figures: dict, failures: list[str]) -> list[str]:
    """Record a completed run of ``stage``; remove what its previous run wrote and this one did not.

    Returns the names (relative to ``out_dir``) of the products removed as stale.
    """
    out_dir = Path(out_dir)
    state = read_state(out_dir)
    written = {_relative(p, out_dir): file_sha256(p) for p in products}
    removed = _remove_unchanged(out_dir, state.get(stage, {}).get("products", {}), keep=written)
    state[stage] = {"key": key, "status": "ran", "products": written, "figures": figures, "failures": list(failures)}
    write_json_atomic(state, out_dir / STATE_FILE)
    return removed


def record_failure(out_dir, stage: str, failures: list[str]) -> list[str]:
    """Record that ``stage`` could not run; remove every product of its previous run."""
    out_dir = Path(out_dir)
    state = read_state(out_dir)
    removed = _remove_unchanged(out_dir, state.get(stage, {}).get("products", {}))
    state[stage] = {"key": None, "status": "failed", "products": {}, "figures": {}, "failures": list(failures)}
    write_json_atomic(state, out_dir / STATE_FILE)
    return removed


def stage_products(out_dir, stage_prefix: str) -> list[Path] | None:
    """Products recorded for the stages named ``stage_prefix`` (or ``stage_prefix:...``).

    None when no such stage has a record (an output folder made some other way).
    """
    state = read_state(out_dir)
    entries = [e for name, e in state.items() if name == stage_prefix or name.startswith(stage_prefix + ":")]
    if not entries:
        return None
    return sorted({Path(out_dir) / name for e in entries for name in e.get("products", {})})
