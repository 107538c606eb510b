"""Reading a terrain CSV file: its lines, header, rows and their ranges, with
``<file>:<line>`` errors (:class:`TerrainFileError`); :class:`.sampled.CsvTerrain`
builds the terrain from the rows.  Positions and heights in leg lengths r0.
"""
from __future__ import annotations

import csv
import io
import math
import warnings

import numpy as np

from mdslip_core.terrain.base import HEIGHT_RANGE, Y_RANGE
from mdslip_core.terrain.shapes import MIN_SPACING


class TerrainFileError(ValueError):
    """A malformed terrain file; the message names the file and the line."""


def _is_float(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def read_lines(path) -> list[str]:
    """The file's lines (universal newlines, UTF-8 with optional BOM), or TerrainFileError."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise TerrainFileError(f"{path}: cannot read terrain file ({exc.strerror})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise TerrainFileError(f"{path}:{line}: not a UTF-8 text file (byte "
                               f"0x{data[exc.start]:02x})") from None
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _content(raw: str) -> str:
    return raw.split("#", 1)[0].strip()


def _fields(text: str, delimiter: str | None) -> list[str]:
    """The fields of one content line (ValueError from the csv module on bad quoting)."""
    sep = delimiter if delimiter is not None else ("," if "," in text else None)
    if '"' in text:
        return [f.strip() for f in next(csv.reader([text], delimiter=sep or " ",
                                                   skipinitialspace=True, strict=True))
                if sep is not None or f]
    return [f.strip() for f in text.split(sep)]


def header_line(lines, delimiter) -> int:
    """Line number of a header (first content line, two non-numeric fields), else 0."""
    for lineno, raw in enumerate(lines, start=1):
        text = _content(raw)
        if text:
            try:
                fields = _fields(text, delimiter)
            except csv.Error:
                return 0
            return lineno if len(fields) == 2 and not any(map(_is_float, fields)) else 0
    return 0


def rows_fast(lines, delimiter, header):
    """(n, 2) array of the data lines by ``np.loadtxt``; None if any line does not parse."""
    text = "\n".join(lines)
    if '"' in text or "\x00" in text:
        return None
    sep = delimiter if delimiter is not None else ("," if "," in text else None)
    try:
        with warnings.catch_warnings():  # "input contained no data": check_rows says so
            warnings.simplefilter("ignore", UserWarning)
            rows = np.loadtxt(io.StringIO(text), delimiter=sep, comments="#",
                              skiprows=header, ndmin=2, dtype=float)
    except ValueError:
        return None
    return rows if rows.shape[1:] == (2,) else None


def rows_slow(path, lines, delimiter, header):
    """(n, 2) array and the line number of each row; TerrainFileError at a bad line."""
    rows, linenos = [], []
    for lineno, raw in enumerate(lines, start=1):
        text = _content(raw)
        if not text or lineno == header:
            continue
        try:
            fields = _fields(text, delimiter)
        except csv.Error as exc:
            raise TerrainFileError(f"{path}:{lineno}: malformed line {raw.strip()!r} "
                                   f"({exc})") from None
        bad = [f for f in fields if not _is_float(f)]
        if bad:
            raise TerrainFileError(f"{path}:{lineno}: non-numeric value {bad[0]!r} "
                                   f"in line {raw.strip()!r}")
        if len(fields) != 2:
            raise TerrainFileError(f"{path}:{lineno}: expected 2 columns (y, z), got "
                                   f"{len(fields)} in line {raw.strip()!r}")
        rows.append([float(f) for f in fields])
        linenos.append(lineno)
    return np.array(rows, dtype=float).reshape(-1, 2), linenos


def content_line(lines, k, header) -> int:
    """Line number of data row ``k`` (0-based)."""
    for lineno, raw in enumerate(lines, start=1):
        if lineno != header and _content(raw):
            if k == 0:
                return lineno
            k -= 1
    raise IndexError(k)


def check_rows(path, rows, line_of) -> None:
    """TerrainFileError naming the first line whose values are outside the valid ranges."""
    y, z = rows[:, 0], rows[:, 1]
    with np.errstate(invalid="ignore"):
        bad = ~((np.abs(y) <= Y_RANGE[1]) & (z >= HEIGHT_RANGE[0]) & (z <= HEIGHT_RANGE[1]))
        bad[1:] |= ~(np.diff(y) >= MIN_SPACING)
    if np.any(bad):
        k = int(np.argmax(bad))
        y, z = y.tolist(), z.tolist()
        if not all(map(math.isfinite, (y[k], z[k]))):
            what = f"NaN or infinite value (y = {y[k]!r}, z = {z[k]!r})"
        elif not abs(y[k]) <= Y_RANGE[1]:
            what = f"y = {y[k]!r} outside the valid range {list(Y_RANGE)}"
        elif not HEIGHT_RANGE[0] <= z[k] <= HEIGHT_RANGE[1]:
            what = f"z = {z[k]!r} outside the valid range {list(HEIGHT_RANGE)}"
        else:
            what = (f"y must increase strictly, by >= {MIN_SPACING} per line; got {y[k]!r} "
                    f"after {y[k - 1]!r}")
        raise TerrainFileError(f"{path}:{line_of(k)}: {what}")
    if rows.shape[0] < 2:
        raise TerrainFileError(f"{path}: a terrain needs at least 2 data points, "
                               f"found {rows.shape[0]}")
