"""Marker trajectories from C3D files (Vicon, Qualisys, Motion Analysis...).

C3D is the biomechanics standard for marker motion capture. This reader
uses `ezc3d <https://github.com/pyomeca/ezc3d>`_ (optional extra
``fauna_nb[c3d]``): a maintained C++ library with Python wheels for Linux,
macOS and Windows that reads the three processor formats (Intel, DEC, SGI),
integer and float point storage, and the parameter section; it is
considerably faster than the pure-Python ``c3d`` package on long takes, which
the tests use instead as an independent writer.

Only the 3D points and their metadata are read (analog channels, force
plates and events are left out). Invalid samples (a negative residual in
the file) become NaN.

Axes: most laboratories record with Z up. fauna_nb's world is Y up, X
forward, Z toward the camera (right-handed); ``up="z"`` (the default) maps a
Z-up file by a -90 degree rotation about X, ``(x, y, z) -> (x, z, -y)``;
``up="y"`` keeps the file's axes.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["C3DError", "read_c3d"]

_UNIT = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
#: Z-up to fauna_nb's Y-up world: new = old @ _Z_UP.T
_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


class C3DError(ValueError):
    """A C3D file that cannot be read as marker trajectories (names the file)."""


def _ezc3d():
    try:
        import ezc3d
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("reading C3D files needs ezc3d: pip install 'fauna_nb[c3d]'") from exc
    return ezc3d


def _param(c, group: str, name: str, default=None):
    try:
        return c["parameters"][group][name]["value"]
    except KeyError:
        return default


def read_c3d(
    path,
    *,
    up: str = "z",
    markers: Sequence[str] | None = None,
    units: str | None = None,
) -> pd.DataFrame:
    """Read the marker trajectories of a C3D file into a 3D table.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.c3d`` file.
    up : {"z", "y"}
        The file's vertical axis (see the module docstring).
    markers : sequence of str, optional
        Marker labels to keep, in this order; default all.
    units : {"m", "mm", "cm"}, optional
        Override the file's ``POINT:UNITS`` (some exporters leave it empty).

    Returns
    -------
    pandas.DataFrame
        Index ``frame`` (the file's frame numbers: from its header's first
        frame, counted from 1 as in the C3D header and the lab software);
        a ``("time", "", "")`` column in seconds from the first frame;
        columns ``(marker, "position", x/y/z)`` in metres in fauna_nb's
        axes, NaN where a sample is invalid, and ``(marker, "residual",
        "")`` (the file's residual, NaN where invalid). ``attrs``: ``fps``,
        ``units``, ``source_file``, ``first_frame``, ``file_units``,
        ``up``, ``labels``, ``manufacturer``.

    Raises
    ------
    C3DError
        The file is missing, not a C3D file, has no 3D points, or names
        units or markers that cannot be used.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    p = Path(path)
    if up not in ("z", "y"):
        raise ValueError(f"up must be 'z' or 'y', got {up!r}")
    if not p.is_file():
        raise C3DError(f"{p}: no such file")
    ezc3d = _ezc3d()
    try:
        c = ezc3d.c3d(str(p))
    except Exception as exc:  # ezc3d raises RuntimeError/IOError/ValueError for bad files
        raise C3DError(f"{p}: not a readable C3D file ({type(exc).__name__}: {exc})") from None
    pts = np.asarray(c["data"]["points"], dtype=float)  # (4, n_markers, n_frames)
    labels = [str(s).strip() for s in _param(c, "POINT", "LABELS", [])]
    if pts.ndim != 3 or pts.shape[1] == 0 or pts.shape[2] == 0:
        raise C3DError(f"{p}: the file holds no 3D points")
    if len(labels) < pts.shape[1]:  # exporters may leave labels out: name them by index
        labels += [f"marker{i}" for i in range(len(labels), pts.shape[1])]
    labels = labels[: pts.shape[1]]
    if len(set(labels)) != len(labels):
        seen: dict[str, int] = {}
        unique = []
        for lab in labels:
            seen[lab] = seen.get(lab, 0) + 1
            unique.append(lab if seen[lab] == 1 else f"{lab}_{seen[lab]}")
        labels = unique
    file_units = str((_param(c, "POINT", "UNITS", [""]) or [""])[0]).strip().lower()
    use = units if units is not None else file_units
    if use not in _UNIT:
        raise C3DError(
            f"{p}: POINT:UNITS is {file_units!r}; expected one of {sorted(_UNIT)} "
            "(pass units= to override)"
        )
    rate = float(np.ravel(_param(c, "POINT", "RATE", [c["header"]["points"]["frame_rate"]]))[0])
    if not (np.isfinite(rate) and rate > 0):
        raise C3DError(f"{p}: POINT:RATE must be positive, got {rate}")
    xyz = pts[:3].transpose(2, 1, 0) * _UNIT[use]  # (n_frames, n_markers, 3)
    if up == "z":
        xyz = xyz @ _Z_UP.T
    res = np.asarray(c["data"]["meta_points"]["residuals"], dtype=float)[0].T  # (F, M)
    bad = ~np.isfinite(xyz).all(axis=2) | (res < 0)
    xyz[bad] = np.nan
    res = np.where(bad, np.nan, res)
    if markers is not None:
        missing = [m for m in markers if m not in labels]
        if missing:
            raise C3DError(f"{p}: no markers {missing}; the file has {labels}")
        idx = [labels.index(m) for m in markers]
        labels = list(markers)
        xyz, res = xyz[:, idx], res[:, idx]
    first = int(c["header"]["points"]["first_frame"]) + 1  # ezc3d counts from 0, C3D from 1
    n = xyz.shape[0]
    frames = np.arange(first, first + n)
    cols = [("time", "", "")]
    blocks = [(np.arange(n) / rate)[:, None]]
    for j, lab in enumerate(labels):
        cols += [(lab, "position", k) for k in "xyz"] + [(lab, "residual", "")]
        blocks.append(np.concatenate([xyz[:, j], res[:, j, None]], axis=1))
    df = pd.DataFrame(
        np.concatenate(blocks, axis=1),
        index=pd.Index(frames, name="frame"),
        columns=pd.MultiIndex.from_tuples(cols, names=["segment", "quantity", "component"]),
    )
    manufacturer = _param(c, "MANUFACTURER", "COMPANY", [""])
    df.attrs = {
        "fps": rate,
        "units": {"time": "s", "position": "m", "residual": use},
        "source_file": p.name,
        "first_frame": first,
        "file_units": file_units,
        "up": up,
        "labels": labels,
        "manufacturer": str((manufacturer or [""])[0]).strip(),
    }
    return df
