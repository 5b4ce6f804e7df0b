"""One writer per output folder at a time.

Two runs writing one ``OUT`` at once would interleave products of different inputs and
race on the stage record. A run takes an exclusive ``flock`` on ``OUT/.pipeline.lock``;
a second run is refused at once with a one-line error naming the holder, rather than
waiting an unknown time. The kernel drops the lock when its process ends, however it ends,
so a killed run never leaves the folder locked.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputBusyError
from .atomic import ensure_folder, write_refusal

LOCK_FILE = ".pipeline.lock"


@contextmanager
def output_lock(out_dir) -> Iterator[Path]:
    """Hold the output folder for this process; yields the folder.

    Raises
    ------
    OutputBusyError
        Another live run holds the folder.
    ProductWriteError
        The folder cannot be created or written.
    """
    out_dir = ensure_folder(out_dir)
    path = out_dir / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise write_refusal(out_dir, exc) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise OutputBusyError(out_dir, f"another pipeline run (pid {holder}) is writing here; try again when it has finished") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield out_dir
    finally:
        os.close(fd)
