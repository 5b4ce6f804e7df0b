"""The one atomic writer: every product (and every file the pipeline creates) goes through it.

A product is written to a temporary file beside its final path and renamed over it only
when complete, so a reader never sees half a file and a failed or killed write leaves the
old product (or none). The temporary file gets the mode an ordinary ``open`` would give
under the user's umask (``mkstemp`` alone would give 0600), is removed on any failure, and
carries the writer's process id in its name so that a later run can remove what a killed
run left behind (:func:`remove_stale_temporaries`) without touching the temporary files of
a run that is still going.

An operating-system refusal (read-only folder, ``--out`` naming a file, a full disk) becomes
one :class:`~pipeline.errors.ProductWriteError` naming the path and the reason.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import ProductWriteError

#: ``.<final name>.<pid>-<8 hex>.tmp``
_TEMPORARY = re.compile(r"^\..+\.(\d+)-[0-9a-f]{8}\.tmp$")
#: Below this many free bytes a failed write is put down to a full disk, whatever the
#: library said (netCDF/HDF5 report ENOSPC as "HDF error").
_NEARLY_FULL_BYTES = 4 << 20
_umask_lock = threading.Lock()


def current_umask() -> int:
    """The process's umask (read without changing it for longer than two calls)."""
    with _umask_lock:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _free_bytes(folder: Path) -> int | None:
    try:
        stats = os.statvfs(folder)
    except OSError:
        return None
    return stats.f_bavail * stats.f_frsize


def write_refusal(path, exc: BaseException) -> ProductWriteError:
    """The one-line error for a write the system refused.

    Parameters
    ----------
    path : path-like
        The product (or folder) that could not be written.
    exc : BaseException
        What the library raised.
    """
    path = Path(path)
    code = getattr(exc, "errno", None)
    if code == errno.EROFS:
        return ProductWriteError(path, "the file system is read-only")
    if code in (errno.EACCES, errno.EPERM):
        return ProductWriteError(path, "permission denied")
    if code in (errno.ENOTDIR, errno.EEXIST) or isinstance(exc, (NotADirectoryError, FileExistsError)):
        return ProductWriteError(path, "a path component is a file, not a folder")
    folder = path if path.is_dir() else path.parent
    free = _free_bytes(folder) if folder.exists() else None
    if code in (errno.ENOSPC, errno.EDQUOT) or (free is not None and free < _NEARLY_FULL_BYTES):
        return ProductWriteError(path, "no space left on the device")
    reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
    return ProductWriteError(path, f"cannot be written ({reason})")


def ensure_folder(folder) -> Path:
    """Create ``folder`` (and parents), or raise :class:`ProductWriteError` saying why not."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ProductWriteError(folder, "is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_refusal(folder, exc) from None
    if not folder.is_dir():
        raise ProductWriteError(folder, "is a file, not a folder")
    return folder


@contextmanager
def atomic_path(path, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path to write; on success it becomes ``path``.

    Parameters
    ----------
    path : path-like
        The final file.
    overwrite : bool, keyword-only
        With False an existing ``path`` is never replaced (``import`` adds run files and
        never touches one that exists): the rename is a hard link that fails if the name
        is taken, and that failure is a :class:`ProductWriteError`.

    Raises
    ------
    ProductWriteError
        The system refused the write (read-only, not a folder, disk full, permission).
    """
    path = Path(path)
    ensure_folder(path.parent)
    tmp = path.parent / f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
    mode = 0o666 & ~current_umask()
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
        os.close(fd)
        os.chmod(tmp, mode)  # O_CREAT applies the umask already; chmod undoes any ACL default
    except OSError as exc:
        raise write_refusal(path, exc) from None
    try:
        yield tmp
        if overwrite:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)
            os.unlink(tmp)
    except FileExistsError:
        _remove_quietly(tmp)
        raise ProductWriteError(path, "exists already; not overwritten") from None
    except OSError as exc:
        _remove_quietly(tmp)
        raise write_refusal(path, exc) from None
    except BaseException as exc:
        _remove_quietly(tmp)
        # A library that wraps the system's refusal in its own error (netCDF's "HDF error")
        # still gets the plain reason when the disk is the cause.
        free = _free_bytes(path.parent)
        if isinstance(exc, (RuntimeError, ValueError)) and free is not None and free < _NEARLY_FULL_BYTES:
            raise ProductWriteError(path, "no space left on the device") from None
        raise


def write_bytes_atomic(data: bytes, path, *, overwrite: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path, overwrite=overwrite) as tmp:
        with open(tmp, "wb") as handle:
            handle.write(data)
    return Path(path)


def _remove_quietly(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale_temporaries(folder) -> list[Path]:
    """Remove the temporary files that runs no longer alive left under ``folder``.

    Returns the paths removed.
    """
    folder = Path(folder)
    removed: list[Path] = []
    if not folder.is_dir():
        return removed
    for path in folder.rglob(".*.tmp"):
        match = _TEMPORARY.match(path.name)
        if match and path.is_file() and not _alive(int(match.group(1))):
            _remove_quietly(path)
            removed.append(path)
    return removed


def is_temporary(path) -> bool:
    """Whether ``path`` names a temporary file of :func:`atomic_path`."""
    return bool(_TEMPORARY.match(Path(path).name))
