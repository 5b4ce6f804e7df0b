"""Writers of the raw formats, used only by the virtual tunnel (the demo) and tests.

A lab campaign is never written to; these functions create new files.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .atomic import write_bytes_atomic
from .text import write_text_atomic


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def dumps_toml(document: Mapping[str, Any], *, inline: tuple[str, ...] = ()) -> str:
    """Serialise a mapping of scalars, lists and tables (one level of nesting, arrays of
    tables) to TOML. Keys named in ``inline`` are written as inline tables."""
    lines: list[str] = []
    tables, arrays = [], []
    for key, value in document.items():
        if isinstance(value, Mapping) and key not in inline:
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
            arrays.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")

    def emit_table(prefix: str, table: Mapping):
        lines.append("")
        lines.append(f"[{prefix}]")
        sub = []
        for k, v in table.items():
            if isinstance(v, Mapping) and k not in inline:
                sub.append((k, v))
            else:
                lines.append(f"{k} = {_toml_value(v)}")
        for k, v in sub:
            emit_table(f"{prefix}.{k}", v)

    for key, table in tables:
        emit_table(key, table)
    for key, items in arrays:
        for item in items:
            lines.append("")
            lines.append(f"[[{key}]]")
            for k, v in item.items():
                lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def write_toml(path, document: Mapping[str, Any], *, inline: tuple[str, ...] = ()) -> Path:
    """Write a TOML file atomically."""
    return write_text_atomic(dumps_toml(document, inline=inline), path)


def balance_log_bytes(signal, q_pa, attrs: Mapping[str, Any], *, signal_name: str = "counts") -> bytes:
    """One ``rugby-balance-log/1`` HDF5 file, in memory.

    Parameters
    ----------
    signal : (n, 6) array_like
        ``counts`` (int16) or ``outputs_mv_v`` (float64, mV/V), as ``signal_name`` says.
    q_pa : (n,) float array_like
    attrs : mapping
        Root attributes (``format``, ``run_id``, ``kind``, ...).
    """
    dtype = np.int16 if signal_name == "counts" else np.float64
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", track_order=True) as handle:
        handle.create_dataset(signal_name, data=np.asarray(signal, dtype=dtype))
        handle.create_dataset("q_pa", data=np.asarray(q_pa, dtype=np.float32))
        for key, value in attrs.items():
            handle.attrs[key] = value
    return buffer.getvalue()


def write_balance_log(path, counts, q_pa, attrs: Mapping[str, Any], *, overwrite: bool = True, signal_name: str = "counts") -> Path:
    """Write one ``rugby-balance-log/1`` HDF5 file atomically (see :func:`balance_log_bytes`)."""
    return write_bytes_atomic(balance_log_bytes(counts, q_pa, attrs, signal_name=signal_name), path, overwrite=overwrite)


def write_tiff16(path, image) -> Path:
    """Write one single-channel 16-bit TIFF through OpenCV."""
    import cv2

    image = np.asarray(image)
    if image.dtype != np.uint16 or image.ndim != 2:
        raise ValueError("a PSP frame is a 2-D uint16 array")
    ok, encoded = cv2.imencode(".tif", image, [cv2.IMWRITE_TIFF_COMPRESSION, 1])  # uncompressed, as cameras write
    if not ok:
        raise ValueError(f"OpenCV could not encode {path}")
    return write_bytes_atomic(encoded.tobytes(), path)


def write_csv(path, header: list[str], rows) -> Path:
    lines = [",".join(header)]
    for row in rows:
        lines.append(",".join(v if isinstance(v, str) else repr(float(v)) for v in row))
    return write_text_atomic("\n".join(lines) + "\n", path)


def write_npz(path, **arrays) -> Path:
    """Write arrays to a compressed ``.npz`` file atomically (the virtual tunnel's truth)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return write_bytes_atomic(buffer.getvalue(), path)
