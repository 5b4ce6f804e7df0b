"""Readers of the PSP part of a campaign: condition metadata, TIFF stacks, CSV tables."""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..errors import RawDataError
from .campaign import read_toml
from .reading import read_refusal

CONDITION_FORMAT = "rugby-psp-condition/1"
_FRAME = re.compile(r"^(dark|off|on|flat)_(\d{3})\.tif$")
_STACK = re.compile(r"^(dark|off|on|flat)\.tif$")


@dataclass(frozen=True)
class StackPage:
    """One frame of a multi-page TIFF stack (``dark.tif``, ``off.tif``, ``on.tif``)."""

    path: Path
    index: int

    @property
    def name(self) -> str:
        return f"{self.path.name}[{self.index}]"


@dataclass(frozen=True)
class Tap:
    name: str
    x_px: float
    y_px: float
    p_pa: float


@dataclass(frozen=True)
class ConditionMeta:
    """``meta.toml`` of one PSP condition, validated (SI units, degrees)."""

    id: str
    folder: Path
    alpha_deg: float
    sigma_deg: float
    surface: str
    speed_mps: float
    p_static_pa: float
    q_pa: float
    p_wind_off_pa: float
    t_surface_wind_off_k: float
    t_surface_wind_on_k: float
    rvec: tuple[float, float, float] | None
    tvec_m: tuple[float, float, float] | None
    taps: tuple[Tap, ...]
    frames: dict  # kind -> list of Path (one file a frame) or of StackPage (a stack)

    @property
    def files(self) -> list[Path]:
        """Every image file of the condition (a stack once)."""
        paths = [getattr(f, "path", f) for kind in ("dark", "off", "on", "flat") for f in self.frames[kind]]
        return list(dict.fromkeys(paths))


@dataclass(frozen=True)
class StackMean:
    """Mean of an image stack in floating point, and per-pixel maximum (for saturation)."""

    mean: np.ndarray
    maximum: np.ndarray
    count: int


def _finite(doc, key, where, *, low=-math.inf, high=math.inf, required=True, default=math.nan):
    if key not in doc:
        if required:
            raise RawDataError(where, f"missing key '{key}'")
        return default
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RawDataError(where, f"'{key}' must be a finite number")
    if not low <= value <= high:
        raise RawDataError(where, f"'{key}' = {value!r} is outside [{low:g}, {high:g}]")
    return float(value)


def find_conditions(raw_dir) -> list[Path]:
    """Condition folders ``psp/conditions/<id>/``, sorted."""
    root = Path(raw_dir) / "psp" / "conditions"
    return sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []


def read_condition_meta(folder) -> ConditionMeta:
    """Read and validate ``meta.toml`` and list the condition's frames."""
    folder = Path(folder)
    where = folder / "meta.toml"
    doc = read_toml(where)
    if doc.get("format") != CONDITION_FORMAT:
        raise RawDataError(where, f"format is {doc.get('format')!r}, expected {CONDITION_FORMAT!r}")
    surface = doc.get("surface", "seamed")
    if surface not in ("seamed", "ellipsoid"):
        raise RawDataError(where, f"surface {surface!r} is not 'seamed' or 'ellipsoid'")
    pose = doc.get("camera_pose")
    rvec: tuple[float, float, float] | None = None
    tvec: tuple[float, float, float] | None = None
    if pose is not None:
        try:
            r = tuple(float(v) for v in pose["rvec"])
            t = tuple(float(v) for v in pose["tvec_m"])
        except (KeyError, TypeError, ValueError):
            raise RawDataError(where, "camera_pose needs rvec and tvec_m, three numbers each") from None
        if len(r) != 3 or len(t) != 3 or not all(map(math.isfinite, r + t)):
            raise RawDataError(where, "camera_pose needs rvec and tvec_m, three finite numbers each")
        rvec, tvec = (r[0], r[1], r[2]), (t[0], t[1], t[2])
    taps = []
    if not isinstance(doc.get("taps", []), list):
        raise RawDataError(where, "'taps' must be an array of tables ([[taps]])")
    for k, tap in enumerate(doc.get("taps", [])):
        if not isinstance(tap, dict):
            raise RawDataError(where, f"tap {k + 1} is not a table")
        taps.append(
            Tap(
                name=str(tap.get("name", f"T{k + 1}")),
                x_px=_finite(tap, "x_px", where),
                y_px=_finite(tap, "y_px", where),
                p_pa=_finite(tap, "p_pa", where, low=1e3, high=2e6),
            )
        )
    frames: dict[str, list] = {"dark": [], "off": [], "on": [], "flat": []}  # flat: optional extension
    stacks: dict[str, Path] = {}
    for path in sorted(folder.glob("*.tif")):
        match = _FRAME.match(path.name)
        if match:
            frames[match.group(1)].append(path)
        elif stack := _STACK.match(path.name):
            stacks[stack.group(1)] = path
    if stacks and any(frames.values()):
        raise RawDataError(folder, "holds both single frames (kind_NNN.tif) and stacks (kind.tif); a condition uses one layout")
    for kind, path in stacks.items():
        frames[kind] = [StackPage(path, k) for k in range(stack_length(path))]
    for kind in ("off", "on"):
        if not frames[kind]:
            raise RawDataError(folder, f"no {kind}_NNN.tif images (nor an {kind}.tif stack)")
    q = _finite(doc, "q_pa", where, low=0.0)
    if q <= 0:
        raise RawDataError(where, "'q_pa' must be positive")
    return ConditionMeta(
        id=folder.name,
        folder=folder,
        alpha_deg=_finite(doc, "alpha_deg", where, low=0.0, high=180.0),
        sigma_deg=_finite(doc, "sigma_deg", where, low=-360.0, high=720.0) % 360.0,
        surface=surface,
        speed_mps=_finite(doc, "speed_mps", where, low=0.0, required=False),
        p_static_pa=_finite(doc, "p_static_pa", where, low=1e3, high=2e6),
        q_pa=q,
        p_wind_off_pa=_finite(doc, "p_wind_off_pa", where, low=1e3, high=2e6),
        t_surface_wind_off_k=_finite(doc, "t_surface_wind_off_k", where, low=150.0, high=400.0),
        t_surface_wind_on_k=_finite(doc, "t_surface_wind_on_k", where, low=150.0, high=400.0),
        rvec=rvec,
        tvec_m=tvec,
        taps=tuple(taps),
        frames=frames,
    )


def _quiet():
    # OpenCV would print libtiff's complaints on stderr; the reason goes into our one line.
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)


def stack_length(path) -> int:
    """Frames in a multi-page TIFF (0 when it cannot be read)."""
    _quiet()
    path = Path(path)
    try:
        return int(cv2.imcount(str(path), cv2.IMREAD_UNCHANGED)) if path.is_file() and path.stat().st_size else 0
    except cv2.error:
        return 0


def read_frame(frame) -> np.ndarray:
    """One single-channel 16-bit frame as uint16 (h, w): a TIFF file, or a page of a stack
    (:class:`StackPage`, decoded alone, so a stack is never held in memory whole)."""
    _quiet()
    path = Path(getattr(frame, "path", frame))
    if not path.is_file():
        raise RawDataError(path, "is missing or not a file")
    if isinstance(frame, StackPage):
        try:
            ok, pages = cv2.imreadmulti(str(path), start=frame.index, count=1, flags=cv2.IMREAD_UNCHANGED)
        except cv2.error:
            ok, pages = False, []
        image = pages[0] if ok and pages else None
        if image is None:
            raise RawDataError(path, f"page {frame.index} is not a readable TIFF image (truncated or damaged stack)")
    else:
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        size = path.stat().st_size
        raise RawDataError(path, "empty file" if size == 0 else f"not a readable TIFF image (truncated or damaged, {size} bytes)")
    if image.ndim != 2:
        raise RawDataError(path, f"has {image.shape[2] if image.ndim == 3 else '?'} channels, expected one")
    if image.dtype != np.uint16:
        raise RawDataError(path, f"dtype is {image.dtype}, expected 16-bit (uint16)")
    return image


def mean_stack(paths, *, shape=None) -> StackMean:
    """Stream frames (files or stack pages) into their float64 mean and per-pixel maximum.

    Every frame must be uint16 and of ``shape`` (or of the first frame's shape); one frame
    is in memory at a time.
    """
    total: np.ndarray | None = None
    maximum: np.ndarray | None = None
    for path in paths:
        frame = read_frame(path)
        if shape is None:
            shape = frame.shape
        if frame.shape != tuple(shape):
            where = getattr(path, "path", path)
            page = f" page {path.index}:" if isinstance(path, StackPage) else ""
            raise RawDataError(where, f"{page} size {frame.shape[1]}x{frame.shape[0]} differs from {shape[1]}x{shape[0]}".strip())
        if total is None or maximum is None:
            total = frame.astype(np.float64)
            maximum = frame.copy()
        else:
            total += frame
            np.maximum(maximum, frame, out=maximum)
    if total is None or maximum is None:
        raise RawDataError(Path("."), "empty image stack")
    return StackMean(total / len(paths), maximum, len(paths))


def _read_csv(path, columns):
    path = Path(path)
    try:
        with open(path, newline="") as handle:
            reader = csv.DictReader(handle)
            if reader.fieldnames is None or any(c not in reader.fieldnames for c in columns):
                raise RawDataError(path, f"header must name {', '.join(columns)}")
            rows = list(reader)
    except OSError as exc:
        raise read_refusal(path, exc) from None
    except (UnicodeDecodeError, csv.Error):
        raise RawDataError(path, "not a CSV text file") from None
    return rows


def read_markers(raw_dir):
    """``psp/markers.csv``: ids and body-axis centres (n, 3) [m]."""
    path = Path(raw_dir) / "psp" / "markers.csv"
    rows = _read_csv(path, ["id", "x_m", "y_m", "z_m"])
    try:
        points = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows])
    except (TypeError, ValueError):
        raise RawDataError(path, "a marker coordinate is not a number") from None
    if points.size == 0 or not np.all(np.isfinite(points)):
        raise RawDataError(path, "no markers, or a non-finite coordinate")
    return [r["id"] for r in rows], points.reshape(-1, 3)


def read_paint_calibration(raw_dir):
    """``psp/paint_calibration.csv``: temperature [K], pressure [Pa], intensity (n,) each."""
    path = Path(raw_dir) / "psp" / "paint_calibration.csv"
    rows = _read_csv(path, ["temperature_k", "pressure_pa", "intensity"])
    try:
        data = np.array([[float(r["temperature_k"]), float(r["pressure_pa"]), float(r["intensity"])] for r in rows])
    except (TypeError, ValueError):
        raise RawDataError(path, "a value is not a number") from None
    if data.size == 0 or not np.all(np.isfinite(data)) or np.any(data[:, 1:] <= 0):
        raise RawDataError(path, "no rows, or non-finite or non-positive values")
    return data[:, 0], data[:, 1], data[:, 2], path
