"""A persistent store of per-run reductions (for ``watch``): ``OUT/.run-cache/<key>.pkl``.

A run's outcome is stored under a key that hashes everything its reduction depends on (the
log's bytes, its wind-off average, the zero interpolated at its time, the calibration and
the parameters), so a later reduction of the same run with the same inputs is read back
bit for bit, and one whose zero was refined by a new no-load acquisition is redone. Files
are the pipeline's own (written atomically, pickled), never a lab's.
"""

from __future__ import annotations

import pickle
from pathlib import Path

from .atomic import write_bytes_atomic

CACHE_FOLDER = ".run-cache"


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
