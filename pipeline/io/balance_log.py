"""Reader of ``balance/runs/*.h5`` (format ``rugby-balance-log/1``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np

from ..config import BALANCE_LOG_FORMAT
from ..errors import RawDataError

KINDS = ("no_load", "wind_off", "wind_on")


@dataclass(frozen=True)
class BalanceLog:
    """One acquisition of the balance, as read and validated.

    ``counts`` (n, 6) int16, or ``outputs_mvv`` (n, 6) float64 [mV/V] for a log holding
    ``outputs_mv_v`` (``signal`` says which), and ``q_pa`` (n,) are ``None`` when only the
    header was read. ``adc_bits`` is 0 and ``gain``, ``adc_range_v``, ``excitation_v`` NaN
    when an outputs log does not give them.
    ``start_s`` is the first sample's time in seconds since the Unix epoch (UTC).
    """

    path: Path
    run_id: str
    kind: str
    alpha_deg: float
    sigma_deg: float
    start_utc: str
    start_s: float
    sample_rate_hz: float
    adc_bits: int
    adc_range_v: float
    gain: np.ndarray
    excitation_v: float
    wind_off_run: str | None
    p_atm_pa: float
    t_air_k: float
    speed_nominal_mps: float
    n_samples: int
    signal: str = "counts"  # or "outputs_mv_v"
    clip_mv_v: np.ndarray | None = None  # (6,) |output| at which the A/D saturated (inf: unknown)
    counts: np.ndarray | None = None
    outputs_mvv: np.ndarray | None = None
    q_pa: np.ndarray | None = None

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz

    @property
    def mid_time_s(self) -> float:
        """Epoch time of the middle of the record [s]."""
        return self.start_s + 0.5 * (self.n_samples - 1) / self.sample_rate_hz

    def __hash__(self):
        return hash((str(self.path), self.run_id))


def _text(value) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _text(value[()])
    return str(value)


def _number(attrs, name, path, *, required=True, default=math.nan) -> float:
    if name not in attrs:
        if required:
            raise RawDataError(path, f"missing attribute '{name}'")
        return default
    value = attrs[name]
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise RawDataError(path, f"attribute '{name}' is not a number ({_text(value)!r})") from None
    if array.size != 1:
        raise RawDataError(path, f"attribute '{name}' should be one number, has {array.size}")
    return float(array.reshape(()))


def _parse_time(text: str, path) -> float:
    try:
        stamp = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise RawDataError(path, f"start_utc {text!r} is not an ISO 8601 time") from None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=UTC)
    return stamp.timestamp()


class _Unreadable:
    """An attribute h5py could not read (its value, wherever it is asked for)."""

    def __repr__(self):
        return "<unreadable>"


def _attributes(handle: h5py.File) -> dict:
    """Every attribute of a log, read once: each h5py access reads the file again (about
    50 us an attribute, the larger part of the header pass)."""
    values = {}
    for name in handle.attrs:
        try:
            values[name] = handle.attrs[name]
        except (OSError, TypeError, ValueError):
            values[name] = _Unreadable()
    return values


def _header(handle: h5py.File, path: Path) -> BalanceLog:
    attrs = _attributes(handle)
    fmt = _text(attrs.get("format", ""))
    if fmt != BALANCE_LOG_FORMAT:
        raise RawDataError(path, f"format attribute is {fmt!r}, expected {BALANCE_LOG_FORMAT!r}")
    if "run_id" not in attrs:
        raise RawDataError(path, "missing attribute 'run_id'")
    run_id = _text(attrs["run_id"]).strip()
    if not run_id:
        raise RawDataError(path, "empty run_id")
    kind = _text(attrs.get("kind", ""))
    if kind not in KINDS:
        raise RawDataError(path, f"kind {kind!r} is not one of {', '.join(KINDS)}")
    wind = kind != "no_load"
    alpha = _number(attrs, "alpha_deg", path, required=wind)
    sigma = _number(attrs, "sigma_deg", path, required=wind)
    if wind:
        if not (math.isfinite(alpha) and 0.0 <= alpha <= 90.0):
            raise RawDataError(path, f"alpha_deg {alpha!r} is outside [0, 90]")
        if not math.isfinite(sigma) or not -360.0 <= sigma <= 720.0:
            raise RawDataError(path, f"sigma_deg {sigma!r} is not a lace angle")
        sigma = sigma % 360.0
    if "start_utc" not in attrs:
        raise RawDataError(path, "missing attribute 'start_utc'")
    start_utc = _text(attrs["start_utc"])
    start_s = _parse_time(start_utc, path)
    rate = _number(attrs, "sample_rate_hz", path)
    if not (math.isfinite(rate) and rate > 0):
        raise RawDataError(path, f"sample_rate_hz {rate!r} is not a positive rate")
    has_counts, has_outputs = "counts" in handle, "outputs_mv_v" in handle
    if has_counts == has_outputs:
        raise RawDataError(
            path, "needs one of the datasets 'counts' or 'outputs_mv_v'" if not has_counts else "holds both 'counts' and 'outputs_mv_v'; a log holds one"
        )
    # Counts need the converter and amplifier to become mV/V; outputs already are mV/V,
    # and the same attributes, when given, tell the resolution and the clipping level.
    need = has_counts
    bits = _number(attrs, "adc_bits", path, required=need)
    if has_counts and bits != 16:
        raise RawDataError(path, f"adc_bits {bits!r}: int16 counts need a 16-bit converter")
    if not (math.isnan(bits) or 2 <= bits <= 32):
        raise RawDataError(path, f"adc_bits {bits!r} is not a converter resolution")
    adc_range = _number(attrs, "adc_range_v", path, required=need)
    excitation = _number(attrs, "excitation_v", path, required=need)
    if "gain" not in attrs and need:
        raise RawDataError(path, "missing attribute 'gain'")
    try:
        gain = np.broadcast_to(np.asarray(attrs.get("gain", math.nan), dtype=float).ravel(), (6,)).copy()
    except (TypeError, ValueError):
        raise RawDataError(path, "attribute 'gain' must be one number or six") from None
    for name, value in (("adc_range_v", adc_range), ("excitation_v", excitation)):
        if not (math.isnan(value) and not need) and not (math.isfinite(value) and value > 0):
            raise RawDataError(path, f"{name} {value!r} is not positive")
    if not (np.all(np.isnan(gain)) and not need) and not np.all(np.isfinite(gain) & (gain > 0)):
        raise RawDataError(path, "gain must be positive")
    clip = np.full(6, np.inf)
    if "clip_mv_v" in attrs:
        try:
            clip = np.broadcast_to(np.asarray(attrs["clip_mv_v"], dtype=float).ravel(), (6,)).copy()
        except (TypeError, ValueError):
            raise RawDataError(path, "attribute 'clip_mv_v' must be one number or six") from None
        if not np.all(clip > 0):
            raise RawDataError(path, "clip_mv_v must be positive")
    p_atm = _number(attrs, "p_atm_pa", path, required=kind != "no_load")
    t_air = _number(attrs, "t_air_k", path, required=kind != "no_load")
    if kind != "no_load":
        if not (50e3 <= p_atm <= 120e3):
            raise RawDataError(path, f"p_atm_pa {p_atm!r} is not a barometric pressure")
        if not (200.0 <= t_air <= 350.0):
            raise RawDataError(path, f"t_air_k {t_air!r} is not an air temperature")
    wind_off_run = None
    if kind == "wind_on":
        if "wind_off_run" not in attrs:
            raise RawDataError(path, "wind_on run without a 'wind_off_run' attribute")
        wind_off_run = _text(attrs["wind_off_run"]).strip()
    signal_name = "counts" if has_counts else "outputs_mv_v"
    datasets = []
    for name in (signal_name, "q_pa"):
        found = handle.get(name)
        if not isinstance(found, h5py.Dataset):
            raise RawDataError(path, f"missing dataset '{name}'")
        datasets.append(found)
    counts_ds, q_ds = datasets
    if has_counts and counts_ds.dtype != np.int16:
        raise RawDataError(path, f"counts dtype is {counts_ds.dtype}, expected int16")
    if has_outputs and counts_ds.dtype != np.float64:
        raise RawDataError(path, f"outputs_mv_v dtype is {counts_ds.dtype}, expected float64")
    if counts_ds.ndim != 2 or counts_ds.shape[1] != 6:
        raise RawDataError(path, f"{signal_name} has shape {counts_ds.shape}, expected (n, 6)")
    n = counts_ds.shape[0]
    if q_ds.shape != (n,):
        raise RawDataError(path, f"q_pa has shape {q_ds.shape}, expected ({n},)")
    if not np.issubdtype(q_ds.dtype, np.floating):
        raise RawDataError(path, f"q_pa dtype is {q_ds.dtype}, expected float")
    if n < 100:
        raise RawDataError(path, f"only {n} samples")
    return BalanceLog(
        path=path,
        run_id=run_id,
        kind=kind,
        alpha_deg=alpha,
        sigma_deg=sigma,
        start_utc=start_utc,
        start_s=start_s,
        sample_rate_hz=rate,
        adc_bits=int(bits) if math.isfinite(bits) else 0,
        adc_range_v=adc_range,
        gain=gain,
        excitation_v=excitation,
        wind_off_run=wind_off_run,
        p_atm_pa=p_atm,
        t_air_k=t_air,
        speed_nominal_mps=_number(attrs, "speed_nominal_mps", path, required=False),
        n_samples=n,
        signal=signal_name,
        clip_mv_v=clip,
    )


def _open(path: Path) -> h5py.File:
    try:
        return h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        reason = "not a readable HDF5 file"
        if path.stat().st_size == 0:
            reason = "empty file"
        raise RawDataError(path, f"{reason} ({type(exc).__name__})") from None


def validate_balance_log_bytes(data: bytes, path) -> BalanceLog:
    """Validate an in-memory log (before it is written) exactly as a file would be read."""
    import io

    try:
        handle = h5py.File(io.BytesIO(data), "r")
    except (OSError, ValueError) as exc:
        raise RawDataError(path, f"not a readable HDF5 image ({type(exc).__name__})") from None
    with handle:
        return _header(handle, Path(path))


def read_balance_log_header(path) -> BalanceLog:
    """Read and validate a log's attributes and dataset shapes, not its samples."""
    path = Path(path)
    with _open(path) as handle:
        return _header(handle, path)


def read_balance_log(path, header: BalanceLog | None = None) -> BalanceLog:
    """Read and validate one balance log, samples included.

    ``header``, from :func:`read_balance_log_header` of the same file, saves validating
    the attributes a second time.

    Raises
    ------
    RawDataError
        The file is unreadable, truncated, or breaks ``raw-format.md``.
    """
    path = Path(path)
    with _open(path) as handle:
        header = _header(handle, path) if header is None else header
        try:
            samples = handle[header.signal][...]
            q_pa = handle["q_pa"][...].astype(float)
        except (OSError, ValueError, KeyError) as exc:
            raise RawDataError(path, f"samples cannot be read, file truncated? ({type(exc).__name__})") from None
    if not np.all(np.isfinite(q_pa)):
        raise RawDataError(path, "q_pa holds non-finite samples")
    if header.signal == "counts":
        return replace(header, counts=samples, q_pa=q_pa)
    if not np.all(np.isfinite(samples)):
        raise RawDataError(path, "outputs_mv_v holds non-finite samples")
    return replace(header, outputs_mvv=samples, q_pa=q_pa)


@dataclass(frozen=True)
class LogIdentity:
    """What can still be told of a log that failed validation (for the rejected-runs list)."""

    path: Path
    run_id: str
    kind: str  # one of KINDS, or "unknown"
    alpha_deg: float
    sigma_deg: float
    start_s: float


def read_balance_log_identity(path) -> LogIdentity:
    """Best-effort run id, kind, attitude and start time of any file; never raises.

    Whatever cannot be read takes a neutral value: the file's stem as ``run_id``,
    ``"unknown"`` kind, NaN angles and time.
    """
    path = Path(path)
    values = {"run_id": path.stem, "kind": "unknown", "alpha_deg": math.nan, "sigma_deg": math.nan, "start_s": math.nan}
    try:
        with h5py.File(path, "r") as handle:
            attrs = dict(handle.attrs)
    except (OSError, ValueError, TypeError, KeyError, RuntimeError):  # neutral values: this is only a label
        return LogIdentity(path, **values)
    if "run_id" in attrs and _text(attrs["run_id"]).strip():
        values["run_id"] = _text(attrs["run_id"]).strip()
    if _text(attrs.get("kind", "")) in KINDS:
        values["kind"] = _text(attrs["kind"])
    try:  # only an attitude the format allows, so a nonsense one never makes a grid point
        alpha, sigma = _number(attrs, "alpha_deg", path), _number(attrs, "sigma_deg", path)
        if 0.0 <= alpha <= 90.0 and math.isfinite(sigma):
            values["alpha_deg"], values["sigma_deg"] = alpha, sigma % 360.0
    except RawDataError:
        pass
    try:
        values["start_s"] = _parse_time(_text(attrs["start_utc"]), path)
    except (KeyError, RawDataError):
        pass
    return LogIdentity(path, **values)
