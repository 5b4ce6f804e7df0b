"""A persistent store of per-run reductions (for ``watch``): ``OUT/.run-cache/<key>.pkl``.

A run's outcome is stored under a key that hashes everything its reduction depends on (the
log's bytes, its wind-off average, the zero interpolated at its time, the calibration and
the parameters), so a later reduction of the same run with the same inputs is read back
bit for bit, and one whose zero was refined by a new no-load acquisition is redone. Files
are the pipeline's own (written atomically, pickled), never a lab's.
"""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

from .atomic import write_bytes_atomic

CACHE_FOLDER = ".run-cache"


def file_identity(path) -> str:
    """A file as a cache key sees it: name, size and modification time (no read needed)."""
    path = Path(path)
    stat = path.stat()
    return f"{path.name}:{stat.st_size}:{stat.st_mtime_ns}"


def cache_key(kind: str, *parts) -> str:
    """One SHA-256 over the software version, a job kind and the job's inputs (bytes, or
    anything with a stable ``repr``)."""
    from .. import __version__

    digest = hashlib.sha256(f"{kind}:{__version__}".encode())
    for part in parts:
        digest.update(part if isinstance(part, bytes) else repr(part).encode())
    return digest.hexdigest()


class RunCache:
    """``get(key)`` / ``put(key, value)`` on files under ``OUT/.run-cache``; counts hits."""

    def __init__(self, out_dir):
        self.folder = Path(out_dir) / CACHE_FOLDER
        self.hits = 0
        self.misses = 0

    def get(self, key: str):
        path = self.folder / f"{key}.pkl"
        try:
            with open(path, "rb") as handle:
                value = pickle.load(handle)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ValueError):
            self.misses += 1
            return None
        self.hits += 1
        return value

    def put(self, key: str, value) -> None:
        write_bytes_atomic(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL), self.folder / f"{key}.pkl")
