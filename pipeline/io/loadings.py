"""Reader of ``balance/loadings.csv``: the calibration rig's loading schedule."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RawDataError
from .reading import read_refusal

LOAD_COLUMNS = ("Fx_n", "Fy_n", "Fz_n", "Mx_nm", "My_nm", "Mz_nm")


@dataclass(frozen=True)
class Loadings:
    """The rig's record, one row per load point.

    Attributes
    ----------
    path : Path
    series : (m,) ndarray of str
        Rig set-up of each point.
    point : (m,) ndarray of int
        Point number within its series.
    check : (m,) ndarray of bool
        Check loads (kept out of the fit).
    loads : (m, 6) ndarray
        Applied loads in balance axes. [N, N m]
    outputs : (m, 6) ndarray
        Mean bridge outputs of each point, as recorded (series zero not yet removed). [mV/V]
    row : (m,) ndarray of int
        Line number of each point in the file (for messages).
    """

    path: Path
    series: np.ndarray
    point: np.ndarray
    check: np.ndarray
    loads: np.ndarray
    outputs: np.ndarray
    row: np.ndarray


def _bool(text: str, path, line: int) -> bool:
    value = text.strip().lower()
    if value in ("true", "1", "yes"):
        return True
    if value in ("false", "0", "no", ""):
        return False
    raise RawDataError(path, f"row {line}: check {text!r} is not true or false")


def read_loadings(path, channels) -> Loadings:
    """Read and validate a loading schedule whose output columns are ``<channel>_mv_v``.

    Raises
    ------
    RawDataError
        Missing or unreadable file, missing column, a non-numeric or non-finite cell (named
        by row and column).
    """
    path = Path(path)
    output_columns = tuple(f"{c}_mv_v" for c in channels)
    try:
        with open(path, newline="") as handle:
            reader = csv.DictReader(handle)
            header = reader.fieldnames or []
            missing = [c for c in ("series", "point", "check", *LOAD_COLUMNS, *output_columns) if c not in header]
            if missing:
                raise RawDataError(path, f"header lacks the column(s) {', '.join(missing)}")
            rows = [(reader.line_num, r) for r in reader]
    except OSError as exc:
        raise read_refusal(path, exc, missing='file is missing (form "fit" needs the rig\'s loading schedule)') from None
    except (UnicodeDecodeError, csv.Error):
        raise RawDataError(path, "not a CSV text file") from None
    if not rows:
        raise RawDataError(path, "holds no load points")
    series, point, check, numbers, lines = [], [], [], [], []
    for line, row in rows:
        series.append(str(row["series"]).strip())
        check.append(_bool(row["check"] or "", path, line))
        values = []
        for column in ("point", *LOAD_COLUMNS, *output_columns):
            text = row[column]
            try:
                value = float(text)
            except (TypeError, ValueError):
                raise RawDataError(path, f"row {line}: column {column} = {text!r} is not a number") from None
            if not math.isfinite(value):
                raise RawDataError(path, f"row {line}: column {column} is not finite")
            values.append(value)
        point.append(int(values[0]))
        numbers.append(values[1:])
        lines.append(line)
    table = np.array(numbers, dtype=float)
    return Loadings(
        path=path,
        series=np.array(series, dtype=object),
        point=np.array(point, dtype=int),
        check=np.array(check, dtype=bool),
        loads=table[:, :6],
        outputs=table[:, 6:],
        row=np.array(lines, dtype=int),
    )
