"""OpenSim exports: marker trajectories (``.trc``) and joint angles (``.mot``).

TRC (Track Row Column, Motion Analysis Corp., as read by OpenSim), tab-separated::

    PathFileType  4  (X/Y/Z)  <file name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame
        OrigNumFrames                                 (one line in the file)
    <values of the line above>
    Frame#  Time  <marker 1>  ""  ""  <marker 2>  ""  ""  ...
    ""  ""  X1  Y1  Z1  X2  Y2  Z2  ...
    <blank line>
    1  0.000000  x  y  z  x  y  z ...

Frames are numbered from ``OrigDataStartFrame`` (1 by default, OpenSim's
convention); missing coordinates are written as ``NaN``.

MOT (OpenSim Storage, version 1), tab-separated::

    <name>
    version=1
    nRows=<rows>
    nColumns=<columns including time>
    inDegrees=yes
    endheader
    time  <coordinate 1>  <coordinate 2> ...
    0.000000  ...

fauna_nb's world is Y up, X forward, as OpenSim's ground frame, so positions
are written as they are (converted to the requested units).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .json_format import _atomic_write_text, read_utf8

__all__ = [
    "OpenSimFormatError",
    "mot_columns_from_dataframe",
    "read_mot",
    "read_trc",
    "write_mot",
    "write_trc",
]

_UNIT_SCALE = {"m": 1.0, "mm": 1000.0, "cm": 100.0}


def _check_path(path, suffix: str) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    p = Path(path)
    if p.suffix.lower() != suffix:
        raise ValueError(f"expected a {suffix} file name, got {p.name!r}")
    return p


def _fmt(v: float) -> str:
    return "NaN" if not np.isfinite(v) else f"{v:.6f}"


def _check_fps(fps) -> float:
    if not (isinstance(fps, (int, float, np.number)) and np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    return float(fps)


def write_trc(
    path,
    data,
    markers: Sequence[str] | None = None,
    *,
    fps: float | None = None,
    units: str = "mm",
    first_frame: int = 1,
    camera_rate: float | None = None,
) -> Path:
    """Write marker positions as an OpenSim ``.trc`` file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination ending in ``.trc``.
    data : DataFrame or array_like, shape (n_frames, n_markers, 3)
        A motion table (its ``(<name>, "position", x|y|z)`` columns, metres)
        or positions in metres.
    markers : sequence of str, optional
        Marker names: a subset of the table's position names (default all),
        or the names of the array's second axis (required).
    fps : float, optional
        Frame rate (``DataRate``); default the table's ``attrs["fps"]``.
    units : {"mm", "m", "cm"}
        Units written (values converted from metres).
    first_frame : int
        Number of the first frame (``OrigDataStartFrame``); OpenSim counts from 1.
    camera_rate : float, optional
        ``CameraRate``; default ``fps``.

    Returns
    -------
    pathlib.Path
    """
    p = _check_path(path, ".trc")
    if units not in _UNIT_SCALE:
        raise ValueError(f"units must be one of {sorted(_UNIT_SCALE)}, got {units!r}")
    if not isinstance(first_frame, (int, np.integer)) or first_frame < 0:
        raise ValueError(f"first_frame must be a non-negative int, got {first_frame!r}")
    if isinstance(data, pd.DataFrame):
        fps = _check_fps(data.attrs.get("fps") if fps is None else fps)
        have = list(dict.fromkeys(c[0] for c in data.columns
                                  if isinstance(c, tuple) and len(c) == 3 and c[1] == "position"))
        names = have if markers is None else list(markers)
        missing = [m for m in names if m not in have]
        if missing:
            raise KeyError(f"no position columns for markers {missing}; table has {have[:10]}")
        if not names:
            raise ValueError("the table has no position columns to write")
        xyz = np.stack([data[[(m, "position", c) for c in "xyz"]].to_numpy(dtype=float)
                        for m in names], axis=1)
    else:
        fps = _check_fps(fps)
        xyz = np.asarray(data, dtype=float)
        if xyz.ndim != 3 or xyz.shape[2] != 3:
            raise ValueError(f"positions must have shape (n_frames, n_markers, 3), got {xyz.shape}")
        if markers is None or len(markers) != xyz.shape[1]:
            raise ValueError(f"markers must name the {xyz.shape[1]} markers of the array")
        names = [str(m) for m in markers]
    bad = [m for m in names if not m or any(ch in m for ch in "\t\n\r")]
    if bad:
        raise ValueError(f"marker names must be non-empty without tabs or newlines: {bad}")
    cam = fps if camera_rate is None else _check_fps(camera_rate)
    n_frames, n_markers = xyz.shape[:2]
    vals = xyz * _UNIT_SCALE[units]
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{p.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{fps:.6f}\t{cam:.6f}\t{n_frames}\t{n_markers}\t{units}\t{fps:.6f}\t"
        f"{int(first_frame)}\t{n_frames}",
        "\t".join(["Frame#", "Time"] + [f"{m}\t\t" for m in names]).rstrip("\t") + "\t\t",
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n_markers + 1)),
        "",
    ]
    for f in range(n_frames):
        row = [str(first_frame + f), f"{f / fps:.6f}"] + [_fmt(v) for v in vals[f].ravel()]
        lines.append("\t".join(row))
    p.parent.mkdir(parents=True, exist_ok=True)
    return _atomic_write_text(p, "\n".join(lines) + "\n")


def mot_columns_from_dataframe(df: pd.DataFrame, *, include_translation: bool = True,
                               segments: Sequence[str] | None = None) -> pd.DataFrame:
    """The joint-angle columns of a motion table, flat-named and in degrees, for a ``.mot``.

    Angle ``(seg, "angle", comp)`` becomes ``"<seg>_<comp>"`` (degrees); the
    root translation becomes ``"root_tx"``, ``"root_ty"``, ``"root_tz"`` (metres).

    Returns
    -------
    pandas.DataFrame
        Columns in table order, index as ``df``.
    """
    if not (isinstance(df.columns, pd.MultiIndex) and df.columns.nlevels == 3):
        raise ValueError("expected a motion table with (segment, quantity, component) columns")
    unit = df.attrs.get("units", {}).get("angle", "deg")
    if unit not in ("deg", "rad"):
        raise ValueError(f"attrs['units']['angle'] must be 'deg' or 'rad', got {unit!r}")
    out = {}
    if include_translation:
        for c in "xyz":
            key = ("root", "translation", c)
            if key in df.columns:
                out[f"root_t{c}"] = df[key].to_numpy(dtype=float)
    for col in df.columns:
        if col[1] != "angle" or (segments is not None and col[0] not in segments):
            continue
        v = df[col].to_numpy(dtype=float)
        out[f"{col[0]}_{col[2]}"] = np.rad2deg(v) if unit == "rad" else v
    return pd.DataFrame(out, index=df.index)


def write_mot(
    path,
    data,
    columns: Sequence[str] | None = None,
    *,
    fps: float | None = None,
    time=None,
    name: str | None = None,
    in_degrees: bool = True,
    include_translation: bool = True,
) -> Path:
    """Write joint angles as an OpenSim ``.mot`` (Storage version 1) file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination ending in ``.mot``.
    data : DataFrame or array_like, shape (n_frames, n_columns)
        A motion table (angles converted to degrees, see
        :func:`mot_columns_from_dataframe`), a frame of flat-named columns, or
        an array (angles in degrees when ``in_degrees``).
    columns : sequence of str, optional
        Names of the array's columns (required for arrays).
    fps : float, optional
        Frame rate used for the time column when ``time`` is not given;
        default ``attrs["fps"]``.
    time : array_like (n_frames,), optional
        Time of each row, s; default the table's ``time`` column or ``frame / fps``.
    name : str, optional
        First header line; default the file stem.
    in_degrees : bool
        Header ``inDegrees=yes`` (True) or ``no``.
    include_translation : bool
        For motion tables: also write the root translation.

    Returns
    -------
    pathlib.Path
    """
    p = _check_path(path, ".mot")
    if isinstance(data, pd.DataFrame):
        is_table = isinstance(data.columns, pd.MultiIndex) and data.columns.nlevels == 3
        if time is None and is_table and ("time", "", "") in data.columns:
            time = data[("time", "", "")].to_numpy(dtype=float)
        if time is None and fps is None and "fps" in data.attrs:
            fps = data.attrs["fps"]
        flat = mot_columns_from_dataframe(data, include_translation=include_translation) \
            if is_table else data
        if columns is not None:
            flat = flat[list(columns)]
        names = [str(c) for c in flat.columns]
        values = flat.to_numpy(dtype=float)
        if time is None:
            time = np.asarray(data.index, dtype=float) / _check_fps(fps)
    else:
        values = np.asarray(data, dtype=float)
        if values.ndim != 2:
            raise ValueError(f"data must have shape (n_frames, n_columns), got {values.shape}")
        if columns is None or len(columns) != values.shape[1]:
            raise ValueError(f"columns must name the {values.shape[1]} columns of the array")
        names = [str(c) for c in columns]
        if time is None:
            time = np.arange(values.shape[0]) / _check_fps(fps)
    time = np.asarray(time, dtype=float)
    if time.shape != (values.shape[0],):
        raise ValueError(f"time must have shape ({values.shape[0]},), got {time.shape}")
    bad = [c for c in names if not c or any(ch.isspace() for ch in c)]
    if bad or "time" in names:
        raise ValueError(f"column names must be non-empty, without whitespace, not 'time': {bad}")
    if not names:
        raise ValueError("no columns to write")
    title = p.stem if name is None else str(name)
    lines = [
        title,
        "version=1",
        f"nRows={values.shape[0]}",
        f"nColumns={values.shape[1] + 1}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        "endheader",
        "\t".join(["time"] + names),
    ]
    for t, row in zip(time, values, strict=True):
        lines.append("\t".join([f"{t:.6f}"] + [_fmt(v) for v in row]))
    p.parent.mkdir(parents=True, exist_ok=True)
    return _atomic_write_text(p, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------- reading
class OpenSimFormatError(ValueError):
    """A TRC or MOT file is malformed; the message names the file, line and expectation."""


def _text_lines(path, suffix: str) -> tuple[Path, list[str]]:
    p = _check_path(path, suffix)
    if not p.is_file():
        raise FileNotFoundError(f"no {suffix} file at {p}")
    text = read_utf8(p, OpenSimFormatError)
    if text and not text.endswith(("\n", "\r")):
        raise OpenSimFormatError(
            f"{p.name}: the last line does not end with a newline: the file may be cut inside "
            "its last number (add the newline if the file is complete)"
        )
    return p, text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _row(p: Path, line: str, k: int, n: int, what: str) -> np.ndarray:
    cells = line.rstrip("\n").split("\t")
    if len(cells) != n:
        raise OpenSimFormatError(
            f"{p.name} line {k}: {what}: expected {n} values, got {len(cells)}"
        )
    try:
        v = np.array([float(c) if c.strip() else np.nan for c in cells])
    except ValueError:
        raise OpenSimFormatError(f"{p.name} line {k}: {what}: non-numeric value") from None
    if np.any(np.isinf(v)):
        raise OpenSimFormatError(f"{p.name} line {k}: {what}: infinite value")
    return v


def read_trc(path) -> tuple[list[str], np.ndarray, np.ndarray, float]:
    """Read a ``.trc`` marker file (as written by :func:`write_trc`, or by OpenSim tools).

    Returns
    -------
    markers : list of str
    positions : ndarray, shape (n_frames, n_markers, 3)
        Metres (converted from the file's ``Units``); NaN where missing.
    time : ndarray, shape (n_frames,)
        Seconds, the file's Time column.
    fps : float
        ``DataRate``.

    Raises
    ------
    OpenSimFormatError
        Malformed header, unknown units, wrong number of values, non-numeric
        data, fewer or more rows than ``NumFrames``, a cut last line.
    """
    p, lines = _text_lines(path, ".trc")
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise OpenSimFormatError(f"{p.name} line 1: expected 'PathFileType' (a TRC file)")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    if len(keys) != len(vals) or "DataRate" not in keys or "NumMarkers" not in keys:
        raise OpenSimFormatError(
            f"{p.name} lines 2-3: expected the DataRate ... NumMarkers ... header and its values"
        )
    head = dict(zip(keys, vals, strict=True))
    try:
        fps = float(head["DataRate"])
        n_markers = int(head["NumMarkers"])
        n_frames = int(head.get("NumFrames", -1))
    except ValueError:
        raise OpenSimFormatError(f"{p.name} line 3: DataRate, NumFrames and NumMarkers must be "
                                 "numbers") from None
    if not (np.isfinite(fps) and fps > 0) or n_markers < 1:
        raise OpenSimFormatError(f"{p.name} line 3: DataRate must be > 0 and NumMarkers >= 1")
    units = head.get("Units", "m").strip()
    if units not in _UNIT_SCALE:
        raise OpenSimFormatError(f"{p.name} line 3: unknown Units {units!r} (m, cm or mm)")
    names_row = lines[3].split("\t")
    markers = [c.strip() for c in names_row[2:] if c.strip()]
    if names_row[:2] != ["Frame#", "Time"] or len(markers) != n_markers:
        raise OpenSimFormatError(
            f"{p.name} line 4: expected 'Frame#', 'Time' and {n_markers} marker names"
        )
    data = [(k + 1, ln) for k, ln in enumerate(lines[5:], start=5) if ln.strip()]
    if n_frames >= 0 and len(data) != n_frames:
        raise OpenSimFormatError(
            f"{p.name}: NumFrames says {n_frames} but {len(data)} data rows follow"
        )
    width = 2 + 3 * n_markers
    rows = [_row(p, ln, k, width, "data row") for k, ln in data]
    arr = np.array(rows).reshape(len(rows), width) if rows else np.zeros((0, width))
    xyz = arr[:, 2:].reshape(len(rows), n_markers, 3) / _UNIT_SCALE[units]
    return markers, xyz, arr[:, 1].copy(), fps


def read_mot(path) -> tuple[list[str], np.ndarray, np.ndarray, dict]:
    """Read an OpenSim Storage ``.mot`` file (version 1).

    Returns
    -------
    columns : list of str
        Column names after ``time``.
    time : ndarray, shape (n_rows,)
    values : ndarray, shape (n_rows, n_columns)
        As stored (degrees when the header says ``inDegrees=yes``).
    header : dict
        The ``key=value`` header lines (``nRows``, ``inDegrees`` ...) and
        ``"name"`` (the first line).

    Raises
    ------
    OpenSimFormatError
        No ``endheader``, counts that disagree with ``nRows``/``nColumns``,
        wrong number of values, non-numeric data, a cut last line.
    """
    p, lines = _text_lines(path, ".mot")
    try:
        end = next(k for k, ln in enumerate(lines) if ln.strip() == "endheader")
    except StopIteration:
        raise OpenSimFormatError(f"{p.name}: no 'endheader' line (not an OpenSim .mot)") from None
    header: dict = {"name": lines[0].strip() if end > 0 else ""}
    for ln in lines[1:end]:
        if "=" in ln:
            k, _, v = ln.partition("=")
            header[k.strip()] = v.strip()
    if end + 1 >= len(lines):
        raise OpenSimFormatError(f"{p.name} line {end + 2}: expected the column names")
    names = lines[end + 1].split("\t")
    if not names or names[0].strip() != "time":
        raise OpenSimFormatError(f"{p.name} line {end + 2}: the first column must be 'time'")
    data = [(k + 1, ln) for k, ln in enumerate(lines[end + 2 :], start=end + 2) if ln.strip()]
    rows = [_row(p, ln, k, len(names), "data row") for k, ln in data]
    for key, got in (("nRows", len(rows)), ("nColumns", len(names))):
        if key in header:
            try:
                want = int(header[key])
            except ValueError:
                raise OpenSimFormatError(f"{p.name}: {key}={header[key]!r} is not an integer")\
                    from None
            if want != got:
                raise OpenSimFormatError(f"{p.name}: {key}={want} but the file has {got}")
    arr = np.array(rows).reshape(len(rows), len(names)) if rows else np.zeros((0, len(names)))
    return [c.strip() for c in names[1:]], arr[:, 0].copy(), arr[:, 1:].copy(), header
