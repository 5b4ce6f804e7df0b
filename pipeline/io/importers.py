"""Importing a lab's acquisition files (NI TDMS, LabVIEW LVM, delimited text) into the
campaign layout (import.md): one canonical ``balance/runs/<run_id>.h5`` per source file.

TDMS is read with npTDMS and LVM with lvm_read (both maintained readers; lvm_read is told
never to write its pickle cache beside the lab's file). Every log is built in memory,
validated by the same header check the balance stage uses, and only then written, with a
hard link that refuses to replace a run file that exists.
"""

from __future__ import annotations

import csv
import logging
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..config import BALANCE_LOG_FORMAT, RUN_ATTRIBUTES, ImportMap
from ..errors import ProductWriteError, RawDataError
from .atomic import write_bytes_atomic
from .balance_log import validate_balance_log_bytes
from .raw_writers import balance_log_bytes
from .reading import read_refusal

SUFFIXES = {"tdms": (".tdms",), "lvm": (".lvm",), "csv": (".csv", ".tsv", ".txt")}


@dataclass
class SourceFile:
    """What a source file holds: channels by name, properties, the time step if known."""

    path: Path
    channels: Mapping[str, np.ndarray | _NonNumeric]  # a column with a bad cell says where
    properties: dict = field(default_factory=dict)
    time_step_s: float | None = None


# --------------------------------------------------------------------------- readers
def read_tdms(path, bridge_channels) -> SourceFile:
    """An NI TDMS file: channels ``group/channel``; properties of the file, then of the
    bridges' group, then of the first bridge channel; ``wf_increment`` as the time step."""
    from nptdms import TdmsFile

    path = Path(path)
    from nptdms.log import log_manager

    level = log_manager.log_level
    log_manager.set_level(logging.CRITICAL)  # its warnings on a damaged file become our one line
    try:
        tdms = TdmsFile.read(path)
    except Exception as exc:  # npTDMS raises ValueError, KeyError, struct.error ... on damage
        first = str(exc).splitlines()[0][:80] if str(exc) else ""
        raise RawDataError(path, f"not a readable TDMS file ({type(exc).__name__}: {first})") from None
    finally:
        log_manager.set_level(level)
    if not tdms.groups():
        raise RawDataError(path, "not a readable TDMS file (no groups or channels in it)")
    channels = {}
    for group in tdms.groups():
        for channel in group.channels():
            channels[f"{group.name}/{channel.name}"] = channel
    properties = dict(tdms.properties)
    first = bridge_channels[0]
    if first in channels:
        group_name = first.split("/", 1)[0]
        properties = {**dict(channels[first].properties), **dict(tdms[group_name].properties), **properties}
    data = {name: np.asarray(channel[:]) for name, channel in channels.items()}
    step = None
    if first in channels and "wf_increment" in channels[first].properties:
        step = float(channels[first].properties["wf_increment"])
    return SourceFile(path, data, properties, step)


def read_lvm(path, bridge_channels) -> SourceFile:
    """A LabVIEW measurement file: the header fields as properties, ``Delta_X`` as the step.

    Segments with the same channels are joined (LabVIEW starts one per write).
    """
    import lvm_read

    path = Path(path)
    try:
        lvm = lvm_read.read(str(path), read_from_pickle=False, dump_file=False)
    except Exception as exc:  # lvm_read raises ValueError, SyntaxError, IndexError ... on damage
        raise RawDataError(path, f"not a readable LVM file ({type(exc).__name__})") from None
    segments = [lvm[k] for k in range(int(lvm.get("Segments", 0)))]
    if not segments or "data" not in segments[0]:
        raise RawDataError(path, "holds no data segment")
    names = segments[0]["Channel names"]
    blocks = []
    for k, segment in enumerate(segments):
        if segment.get("Channel names") != names:
            raise RawDataError(path, f"segment {k + 1} has other channels than the first")
        blocks.append(np.asarray(segment["data"], dtype=float).reshape(-1, len(names)))
    table = np.concatenate(blocks)
    data: dict[str, np.ndarray | _NonNumeric] = {}
    for j, name in enumerate(names):
        column = table[:, j]
        bad = np.flatnonzero(~np.isfinite(column))
        if name.strip() and bad.size:
            data[name] = _NonNumeric(int(bad[0]) + 1)
        else:
            data[name] = column
    properties = {k: v for k, v in lvm.items() if isinstance(k, str) and isinstance(v, str)}
    properties.update({k: v for k, v in segments[0].items() if isinstance(k, str) and isinstance(v, str)})
    step = None
    delta = segments[0].get("Delta_X")
    if isinstance(delta, list) and delta and isinstance(delta[0], (int, float)) and math.isfinite(delta[0]):
        step = float(delta[0])
    return SourceFile(path, data, properties, step)


@dataclass(frozen=True)
class _NonNumeric:
    """A column holding a cell that is not a number (its 1-based data row)."""

    row: int


_COMMENT = re.compile(r"^#\s*([^:]+?)\s*:\s*(.*?)\s*$")


def read_delimited(path, bridge_channels) -> SourceFile:
    """Comma- or tab-delimited text: ``# NAME: value`` comment lines, one header row of
    column names, numeric rows; a ``time_s`` column gives the time step."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise RawDataError(path, "not a text file") from None
    except OSError as exc:
        raise read_refusal(path, exc) from None
    lines = text.splitlines()
    properties, k = {}, 0
    while k < len(lines) and (lines[k].startswith("#") or not lines[k].strip()):
        match = _COMMENT.match(lines[k])
        if match:
            properties[match.group(1)] = match.group(2)
        k += 1
    if k >= len(lines):
        raise RawDataError(path, "no header row of column names")
    delimiter = "\t" if lines[k].count("\t") > lines[k].count(",") else ","
    rows = list(csv.reader(lines[k:], delimiter=delimiter))
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if any(c.strip() for c in r)]
    data = {}
    for j, name in enumerate(header):
        values = np.empty(len(body))
        bad = None
        for i, row in enumerate(body):
            try:
                values[i] = float(row[j])
            except (IndexError, ValueError):
                bad = i + 1
                break
        data[name] = _NonNumeric(bad) if bad is not None else values
    step = None
    time = data.get("time_s")
    if isinstance(time, np.ndarray) and time.size > 1:
        step = float(np.median(np.diff(time)))
    return SourceFile(path, data, properties, step)


READERS = {"tdms": read_tdms, "lvm": read_lvm, "csv": read_delimited}


# --------------------------------------------------------------------------- mapping
_MISSING = object()


def _property(source: SourceFile, name: str):
    if name not in source.properties:
        return _MISSING
    value = source.properties[name]
    if isinstance(value, np.datetime64):
        value = value.astype("datetime64[ms]").astype(datetime).replace(tzinfo=UTC).isoformat().replace("+00:00", "Z")
    elif isinstance(value, datetime):
        value = (value if value.tzinfo else value.replace(tzinfo=UTC)).isoformat().replace("+00:00", "Z")
    elif isinstance(value, np.generic):
        value = value.item()
    return value


def _resolve(spec, source: SourceFile, key: str):
    if isinstance(spec, str) and spec.startswith("property:"):
        return _property(source, spec[len("property:") :])
    if isinstance(spec, str) and spec.startswith("filename:"):
        match = re.search(spec[len("filename:") :], source.path.name)
        return match.group(1) if match and match.groups() else (_MISSING if not match else match.group(0))
    if spec == "channel":
        return 1.0 / source.time_step_s if source.time_step_s and source.time_step_s > 0 else _MISSING
    return spec


def _channel(source: SourceFile, name: str) -> np.ndarray:
    if name not in source.channels:
        known = ", ".join(list(source.channels)[:12])
        raise RawDataError(source.path, f"channel {name!r} is not in the file (it has: {known})")
    values = source.channels[name]
    if isinstance(values, _NonNumeric):
        raise RawDataError(source.path, f"channel {name!r}: data row {values.row} is not a number")
    values = np.asarray(values)
    if values.ndim != 1 or not np.issubdtype(values.dtype, np.number):
        raise RawDataError(source.path, f"channel {name!r} is not a numeric channel")
    return values


def canonical_log(source: SourceFile, mapping: ImportMap):
    """``(run_id, bytes)`` of the canonical log of one source file, validated.

    Raises
    ------
    RawDataError
        A channel missing, of another length or non-numeric; a required attribute the
        file lacks; anything the balance stage's header check refuses.
    """
    bridges = [_channel(source, name) for name in mapping.channels]
    n = bridges[0].size
    for name, values in zip(mapping.channels, bridges):
        if values.size != n:
            raise RawDataError(source.path, f"channel {name!r} has {values.size} samples, {mapping.channels[0]!r} has {n}")
    if mapping.q_channel is not None:
        q = _channel(source, mapping.q_channel).astype(float)
        if q.size != n:
            raise RawDataError(source.path, f"channel {mapping.q_channel!r} has {q.size} samples, the bridges {n}")
    else:
        q = np.full(n, mapping.q_constant_pa)
    signal = np.column_stack(bridges)
    attrs: dict = {"format": BALANCE_LOG_FORMAT}
    for key, numeric in RUN_ATTRIBUTES.items():
        if key not in mapping.run:
            continue
        value = _resolve(mapping.run[key], source, key)
        if value is _MISSING:
            continue  # optional attributes stay absent; the header check refuses a required one
        if numeric:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise RawDataError(source.path, f"{key} = {value!r} (from {mapping.run[key]!r}) is not a number") from None
        else:
            value = str(value)
        attrs[key] = value
    for key, spec in mapping.run.items():
        if key in ("run_id", "kind", "start_utc", "sample_rate_hz") and key not in attrs:
            raise RawDataError(source.path, f"{key}: the map reads it from {spec!r}, which the file lacks")
    if mapping.unit == "counts":
        if not np.all(np.isfinite(signal)) or np.any(signal != np.round(signal)) or np.abs(signal).max(initial=0) > 32768:
            raise RawDataError(source.path, 'unit "counts" but the bridge channels are not 16-bit integers')
        signal_name, samples = "counts", signal.astype(np.int16)
    else:
        signal_name = "outputs_mv_v"
        scale = 1.0 if mapping.unit != "V" else 1000.0 / (np.asarray(mapping.gain, dtype=float) * float(mapping.excitation_v or np.nan))
        samples = (signal * scale).astype(float)
        if not np.all(np.isfinite(samples)):
            raise RawDataError(source.path, "a bridge channel holds non-finite samples")
        if mapping.clip_v is not None:
            attrs["clip_mv_v"] = 1000.0 * mapping.clip_v / (np.asarray(mapping.gain, dtype=float) * float(mapping.excitation_v or np.nan))
    for key, value in (("gain", mapping.gain), ("excitation_v", mapping.excitation_v), ("adc_bits", mapping.adc_bits), ("adc_range_v", mapping.adc_range_v)):
        if value is not None:
            attrs[key] = value
    run_id = attrs.get("run_id", "")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", run_id) or run_id.startswith("."):
        raise RawDataError(source.path, f"run_id {run_id!r} cannot name a file (letters, digits, _ . - only)")
    data = balance_log_bytes(samples, q, attrs, signal_name=signal_name)
    validate_balance_log_bytes(data, source.path)  # the balance stage's own header check
    return run_id, data


def source_files(paths, source: str) -> list[Path]:
    """The files named, with folders expanded to their files of the source's suffixes."""
    found = []
    for path in map(Path, paths):
        if path.is_dir():
            found.extend(sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in SUFFIXES[source]))
        else:
            found.append(path)
    return found


@dataclass
class ImportSummary:
    read: int = 0
    written: list = field(default_factory=list)
    refused: list = field(default_factory=list)  # one line each: "file: reason"


def import_files(paths, mapping: ImportMap, campaign_dir, *, progress=None) -> ImportSummary:
    """Convert every source file; a file that cannot be converted is refused, the rest go on.

    Raises
    ------
    ProductWriteError
        The campaign folder cannot be written (the import cannot run).
    """
    runs = Path(campaign_dir) / "balance" / "runs"
    summary = ImportSummary()
    reader = READERS[mapping.source]
    files = source_files(paths, mapping.source)
    for path in progress(files) if progress else files:
        summary.read += 1
        try:
            if not path.is_file():
                raise RawDataError(path, "no such file")
            run_id, data = canonical_log(reader(path, mapping.channels), mapping)
            target = runs / f"{run_id}.h5"
            if target.exists():
                raise RawDataError(path, f"run {run_id}: {target} exists already; not overwritten")
            try:
                write_bytes_atomic(data, target, overwrite=False)
            except ProductWriteError as exc:
                if "exists already" in exc.reason:
                    raise RawDataError(path, f"run {run_id}: {target} exists already; not overwritten") from None
                raise
            summary.written.append(target)
        except RawDataError as exc:
            summary.refused.append(str(exc))
    return summary
