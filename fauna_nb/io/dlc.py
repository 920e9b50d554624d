"""DeepLabCut keypoint files: read tracked 2D points and write them back.

DeepLabCut (DLC) stores keypoints as a table whose columns carry three header
levels, ``scorer`` / ``bodyparts`` / ``coords`` (``coords`` being ``x``, ``y``
and, for predictions, ``likelihood``). Multi-animal projects add an
``individuals`` level between ``scorer`` and ``bodyparts``. The same table is
saved as CSV (the levels are the first rows of the file, each starting with
the level name) or as HDF5 (a pandas ``DataFrame`` under the key
``"df_with_missing"``).

Pixels follow the DLC (and fauna_nb) convention: ``x`` to the right, ``y``
down, origin at the top-left of the image.

The rows are frames. Predictions on a video use a plain integer index;
labelled training data (``CollectedData_<scorer>``) uses image paths, either
as one string or, since DLC 2.2, as three index columns (``labeled-data``,
video name, image file). The reader keeps those labels in
:attr:`DLCTracks.frame_labels`; the writer accepts them back, so a clip
fitted in fauna_nb can be saved as DLC training labels.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["DLCFormatError", "DLCTracks", "project_to_dlc", "read_dlc", "write_dlc"]

_COORDS = ("x", "y", "likelihood")
_H5_SUFFIXES = (".h5", ".hdf5", ".hdf")
_DEFAULT_KEY = "df_with_missing"


class DLCFormatError(ValueError):
    """A DeepLabCut file is malformed, cut, not UTF-8, not HDF5, or holds pickled objects.

    The message names the file and what was expected.
    """


@dataclass(frozen=True, eq=False)
class DLCTracks:
    """Keypoints of one animal over the frames of a clip.

    Parameters
    ----------
    bodyparts : list of str
        Keypoint names, in column order.
    points : ndarray, shape (n_frames, n_bodyparts, 2)
        Pixel coordinates ``(x, y)``; NaN where a point is missing or below
        the likelihood threshold used when reading.
    likelihood : ndarray, shape (n_frames, n_bodyparts)
        Detector confidence in ``[0, 1]`` as stored in the file (not
        thresholded). Files without a likelihood column (labelled data) give
        1.0 where a point is present and NaN where it is absent.
    scorer : str
        Name of the network or labeller (DLC's top header level).
    fps : float or None
        Frame rate, if known (DLC files do not store it).
    individual : str or None
        Name of the animal in a multi-animal file; None for single-animal files.
    frame_labels : tuple or None
        Row labels when they are not simply ``0 .. n_frames-1``: image paths
        (str) or, for DLC >= 2.2 labelled data, tuples of path parts.
    """

    bodyparts: list[str]
    points: np.ndarray
    likelihood: np.ndarray
    scorer: str = "fauna_nb"
    fps: float | None = None
    individual: str | None = None
    frame_labels: tuple | None = None

    def __post_init__(self):
        names = [str(b) for b in self.bodyparts]
        if len(set(names)) != len(names):
            raise ValueError(f"bodyparts must be unique, got {names}")
        pts = np.array(self.points, dtype=float)
        if pts.ndim != 3 or pts.shape[1:] != (len(names), 2):
            raise ValueError(
                f"points must have shape (n_frames, {len(names)}, 2) for {len(names)} "
                f"bodyparts, got {pts.shape}"
            )
        lik = np.array(self.likelihood, dtype=float)
        if lik.shape != pts.shape[:2]:
            raise ValueError(f"likelihood must have shape {pts.shape[:2]}, got {lik.shape}")
        if self.fps is not None and not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps must be a positive number or None, got {self.fps!r}")
        if not isinstance(self.scorer, str) or not self.scorer:
            raise ValueError(f"scorer must be a non-empty string, got {self.scorer!r}")
        labels = self.frame_labels
        if labels is not None:
            labels = tuple(tuple(x) if isinstance(x, (list, tuple)) else x for x in labels)
            if len(labels) != pts.shape[0]:
                raise ValueError(
                    f"frame_labels must have one entry per frame ({pts.shape[0]}), "
                    f"got {len(labels)}"
                )
        object.__setattr__(self, "bodyparts", names)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "likelihood", lik)
        object.__setattr__(self, "frame_labels", labels)

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return self.points.shape[0]

    @property
    def n_bodyparts(self) -> int:
        """Number of keypoints."""
        return self.points.shape[1]

    def point(self, bodypart: str) -> np.ndarray:
        """Track of one keypoint, ``(n_frames, 2)`` pixels (a view)."""
        try:
            j = self.bodyparts.index(bodypart)
        except ValueError:
            raise KeyError(f"no bodypart {bodypart!r}; have {self.bodyparts}") from None
        return self.points[:, j]

    def thresholded(self, likelihood_threshold: float) -> DLCTracks:
        """Copy with points below ``likelihood_threshold`` set to NaN."""
        _check_threshold(likelihood_threshold)
        pts = self.points.copy()
        with np.errstate(invalid="ignore"):
            low = ~(self.likelihood >= likelihood_threshold)
        pts[low] = np.nan
        return DLCTracks(
            self.bodyparts, pts, self.likelihood.copy(), self.scorer, self.fps,
            self.individual, self.frame_labels,
        )


# ---------------------------------------------------------------------- helpers
def _check_threshold(t) -> None:
    if t is None:
        return
    if not (isinstance(t, (int, float, np.floating)) and 0.0 <= float(t) <= 1.0):
        raise ValueError(f"likelihood_threshold must be a number in [0, 1] or None, got {t!r}")


def _check_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    return Path(path)


def _kind(path: Path) -> str:
    suf = path.suffix.lower()
    if suf == ".csv":
        return "csv"
    if suf in _H5_SUFFIXES:
        return "h5"
    raise ValueError(f"DLC files end in .csv or .h5, got {path.name!r}")


def _to_float(cell: str) -> float:
    cell = cell.strip()
    if cell == "" or cell.lower() == "nan":
        return np.nan
    v = float(cell)
    if np.isinf(v):
        raise ValueError(f"infinite value {cell!r}")
    return v


def _parse_table(levels: dict[str, list], values: np.ndarray, labels: list, path: Path,
                 individual: str | None):
    """Turn header levels + a value matrix into (scorer, individual, bodyparts, xy, lik)."""
    n_cols = values.shape[1]
    for name, lv in levels.items():
        if len(lv) != n_cols:
            raise DLCFormatError(
                f"{path.name}: header row {name!r} has {len(lv)} entries, expected {n_cols}"
            )
    coords = [str(c) for c in levels["coords"]]
    bad = sorted(set(coords) - set(_COORDS))
    if bad:
        raise DLCFormatError(f"{path.name}: unknown coords {bad}; expected x, y, likelihood")
    scorers = list(dict.fromkeys(str(s) for s in levels["scorer"]))
    if len(scorers) != 1:
        raise DLCFormatError(f"{path.name}: expected one scorer, found {scorers}")
    inds = [str(i) for i in levels["individuals"]] if "individuals" in levels else None
    chosen = None
    if inds is not None:
        names = list(dict.fromkeys(inds))
        if individual is None:
            if len(names) != 1:
                raise DLCFormatError(
                    f"{path.name} is a multi-animal DLC file with individuals {names}; "
                    "pass individual=<name> to read one of them"
                )
            individual = names[0]
        if individual not in names:
            raise DLCFormatError(f"{path.name}: no individual {individual!r}; have {names}")
        chosen = individual
        keep = [i for i, v in enumerate(inds) if v == individual]
    else:
        if individual is not None:
            raise DLCFormatError(
                f"{path.name} is a single-animal DLC file; individual={individual!r} "
                "does not apply"
            )
        keep = list(range(n_cols))
    bodyparts: list[str] = []
    slots: dict[tuple[str, str], int] = {}
    for i in keep:
        bp = str(levels["bodyparts"][i])
        if bp not in bodyparts:
            bodyparts.append(bp)
        key = (bp, coords[i])
        if key in slots:
            raise DLCFormatError(f"{path.name}: column {key} appears twice")
        slots[key] = i
    n = values.shape[0]
    xy = np.full((n, len(bodyparts), 2), np.nan)
    lik = np.full((n, len(bodyparts)), np.nan)
    has_lik = any(c == "likelihood" for (_, c) in slots)
    for j, bp in enumerate(bodyparts):
        for k, c in enumerate(("x", "y")):
            if (bp, c) not in slots:
                raise DLCFormatError(f"{path.name}: bodypart {bp!r} has no {c!r} column")
            xy[:, j, k] = values[:, slots[(bp, c)]]
        if has_lik:
            if (bp, "likelihood") not in slots:
                raise DLCFormatError(f"{path.name}: bodypart {bp!r} has no likelihood column")
            lik[:, j] = values[:, slots[(bp, "likelihood")]]
        else:
            lik[:, j] = np.where(np.isfinite(xy[:, j]).all(axis=1), 1.0, np.nan)
    simple = all(
        isinstance(lab, (int, np.integer)) and int(lab) == r for r, lab in enumerate(labels)
    )
    frame_labels = None if simple else tuple(labels)
    return scorers[0], chosen, bodyparts, xy, lik, frame_labels


def _csv_text(path: Path, incomplete_last_line: str) -> str:
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DLCFormatError(
            f"{path.name}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at line {line}); "
            "expected a DeepLabCut CSV"
        ) from None
    if "\x00" in text:
        raise DLCFormatError(f"{path.name}: contains NUL bytes; expected a DeepLabCut CSV")
    if text and not text.endswith(("\n", "\r")):
        # a file cut while being written ends inside its last row: "424.788" may read as "42"
        head, _, last = text.rpartition("\n")
        if incomplete_last_line == "error":
            line = text.count("\n") + 1
            raise DLCFormatError(
                f"{path.name}: the last line ({line}) does not end with a newline, so the file "
                "may be cut inside its last number; DeepLabCut ends every row with a newline. "
                "If the file is complete, add a newline at its end, or pass "
                "incomplete_last_line='keep' (or 'drop' to skip that row)"
            )
        if incomplete_last_line == "drop" and head:
            text = head + "\n"
    return text


def _read_csv(path: Path, incomplete_last_line: str = "error"):
    text = _csv_text(path, incomplete_last_line)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise DLCFormatError(f"{path.name}: not a valid CSV ({exc})") from None
    levels: dict[str, list] = {}
    r = 0
    while r < len(rows) and rows[r] and rows[r][0].strip() in (
        "scorer", "individuals", "bodyparts", "coords"
    ):
        levels[rows[r][0].strip()] = rows[r]
        r += 1
        if "coords" in levels:
            break
    missing = [k for k in ("scorer", "bodyparts", "coords") if k not in levels]
    if missing:
        raise DLCFormatError(
            f"{path.name} is not a DLC CSV: header rows {missing} not found (expected rows "
            "starting 'scorer', ['individuals',] 'bodyparts', 'coords')"
        )
    coords_row = levels["coords"]
    n_index = next((i for i, c in enumerate(coords_row) if c.strip() in _COORDS), None)
    if n_index is None or n_index < 1:
        raise DLCFormatError(f"{path.name}: the coords row has no x/y/likelihood entries")
    width = len(coords_row)
    hdr = {k: [c.strip() for c in v[n_index:width]] for k, v in levels.items()}
    data_rows = [row for row in rows[r:] if any(c.strip() for c in row)]
    # pandas writes an extra row naming the index levels (e.g. "frame,,,") for named indexes
    if data_rows and all(c.strip() == "" for c in data_rows[0][n_index:]):
        data_rows = data_rows[1:]
    values = np.full((len(data_rows), width - n_index), np.nan)
    labels: list = []
    for i, row in enumerate(data_rows):
        if len(row) != width:
            raise DLCFormatError(
                f"{path.name}: data row {i} has {len(row)} cells, expected {width} "
                "(truncated or malformed file?)"
            )
        try:
            values[i] = [_to_float(c) for c in row[n_index:]]
        except ValueError:
            raise DLCFormatError(
                f"{path.name}: data row {i} has a non-numeric or infinite value"
            ) from None
        idx = row[:n_index]
        if n_index == 1:
            s = idx[0].strip()
            labels.append(int(s) if s.lstrip("-").isdigit() else s)
        else:
            labels.append(tuple(c.strip() for c in idx))
    return hdr, values, labels


def _read_h5(path: Path, key: str | None):
    from ._dlc_h5 import read_dlc_h5

    return read_dlc_h5(path, key)


# ---------------------------------------------------------------------- public
def read_dlc(
    path,
    *,
    likelihood_threshold: float | None = 0.6,
    individual: str | None = None,
    fps: float | None = None,
    key: str | None = None,
    incomplete_last_line: str = "error",
) -> DLCTracks:
    """Read a DeepLabCut keypoint file (CSV or HDF5).

    Parameters
    ----------
    path : str or os.PathLike
        ``.csv`` or ``.h5`` file in DLC's layout (three header levels
        scorer/bodyparts/coords, or four with ``individuals``).
    likelihood_threshold : float in [0, 1] or None
        Points whose likelihood is below this are set to NaN in
        :attr:`DLCTracks.points` (the likelihood array is kept as stored).
        None keeps every point. Files without likelihood are unaffected.
    individual : str, optional
        For multi-animal files: which animal to read. Required when the file
        has more than one individual.
    fps : float, optional
        Frame rate to attach (DLC files do not store it).
    key : str, optional
        HDF5 key; by default the file's only key (DLC uses ``"df_with_missing"``).
    incomplete_last_line : {"error", "keep", "drop"}
        CSV only: what to do when the file does not end with a newline, the
        mark of a file cut while it was written (its last number may be cut,
        "424.788" reading as "42"). ``"error"`` (default) raises
        :class:`DLCFormatError`; ``"keep"`` reads the line as it is (for a
        complete hand-made file); ``"drop"`` skips it.

    Returns
    -------
    DLCTracks

    Raises
    ------
    DLCFormatError
        (a ``ValueError``) Not a DLC layout, malformed or cut rows, not UTF-8,
        not HDF5, pickled objects in an ``.h5`` (never unpickled), several
        individuals without ``individual=``; the message names the file.
    ValueError
        An unknown file type or a bad argument.
    FileNotFoundError
        The file does not exist.
    """
    p = _check_path(path)
    _check_threshold(likelihood_threshold)
    if incomplete_last_line not in ("error", "keep", "drop"):
        raise ValueError(
            f"incomplete_last_line must be 'error', 'keep' or 'drop', got {incomplete_last_line!r}"
        )
    kind = _kind(p)
    if not p.is_file():
        raise FileNotFoundError(f"no DLC file at {p}")
    if kind == "csv":
        hdr, values, labels = _read_csv(p, incomplete_last_line)
    else:
        hdr, values, labels = _read_h5(p, key)
    scorer, ind, bodyparts, xy, lik, frame_labels = _parse_table(
        hdr, values, labels, p, individual
    )
    try:
        tracks = DLCTracks(bodyparts, xy, lik, scorer or "unknown", fps, ind, frame_labels)
    except ValueError as exc:
        if fps is not None and "fps" in str(exc):
            raise
        raise DLCFormatError(f"{p.name}: {exc}") from None
    if likelihood_threshold is not None:
        tracks = tracks.thresholded(likelihood_threshold)
    return tracks


def _tracks_dataframe(tracks: DLCTracks, include_likelihood: bool):
    import pandas as pd

    coords = _COORDS if include_likelihood else _COORDS[:2]
    cols = []
    for bp in tracks.bodyparts:
        for c in coords:
            if tracks.individual is None:
                cols.append((tracks.scorer, bp, c))
            else:
                cols.append((tracks.scorer, tracks.individual, bp, c))
    names = (["scorer", "bodyparts", "coords"] if tracks.individual is None
             else ["scorer", "individuals", "bodyparts", "coords"])
    columns = pd.MultiIndex.from_tuples(cols, names=names)
    parts = [tracks.points[:, :, 0], tracks.points[:, :, 1]]
    if include_likelihood:
        parts.append(tracks.likelihood)
    data = np.stack(parts, axis=-1).reshape(tracks.n_frames, -1)
    labels = tracks.frame_labels
    if labels is None:
        index = pd.RangeIndex(tracks.n_frames)
    elif all(isinstance(x, tuple) for x in labels):
        index = pd.MultiIndex.from_tuples(labels)
    else:
        index = pd.Index([str(x) for x in labels])
    return pd.DataFrame(data, index=index, columns=columns)


def write_dlc(
    path,
    data,
    bodyparts: Sequence[str] | None = None,
    *,
    likelihood=None,
    scorer: str | None = None,
    individual: str | None = None,
    frame_labels: Sequence | None = None,
    include_likelihood: bool = True,
    overwrite: bool = True,
) -> Path:
    """Write keypoints as a DeepLabCut CSV or HDF5 file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; ``.csv`` or ``.h5`` decides the format.
    data : DLCTracks or array_like, shape (n_frames, n_bodyparts, 2)
        Tracks, or pixel points with ``bodyparts`` naming the second axis.
    bodyparts : sequence of str, optional
        Names of the keypoints; required when ``data`` is an array.
    likelihood : array_like, shape (n_frames, n_bodyparts), optional
        Confidence per point when ``data`` is an array; default 1.0 where the
        point is finite and 0.0 where it is NaN.
    scorer : str, optional
        Top header level; default the tracks' scorer, or ``"fauna_nb"``.
    individual : str, optional
        Write a multi-animal (four-level) file with this individual's name.
    frame_labels : sequence, optional
        Row labels, e.g. image paths ``"labeled-data/clip/img012.png"`` for
        training data; default the tracks' labels or ``0 .. n_frames-1``.
    include_likelihood : bool
        False writes only ``x, y`` (the layout of DLC's labelled data,
        ``CollectedData_<scorer>``).
    overwrite : bool
        Refuse to replace an existing file when False.

    The file is written atomically (a temporary file in the same folder,
    then :func:`os.replace`); a killed save's temporary file is removed by
    the next save of the same file.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    p = _check_path(path)
    kind = _kind(p)
    if p.exists() and not overwrite:
        raise FileExistsError(f"{p} exists; pass overwrite=True to replace it")
    if isinstance(data, DLCTracks):
        if bodyparts is not None and list(bodyparts) != data.bodyparts:
            raise ValueError("bodyparts must not be given with DLCTracks (they carry their own)")
        if likelihood is not None:
            raise ValueError("likelihood must not be given with DLCTracks (they carry their own)")
        tracks = data
    else:
        pts = np.asarray(data, dtype=float)
        if bodyparts is None:
            raise ValueError("bodyparts are required when data is an array of points")
        if pts.ndim != 3 or pts.shape[2] != 2:
            raise ValueError(f"points must have shape (n_frames, n_bodyparts, 2), got {pts.shape}")
        if likelihood is None:
            likelihood = np.where(np.isfinite(pts).all(axis=2), 1.0, 0.0)
        tracks = DLCTracks(list(bodyparts), pts, likelihood)
    changes = {}
    if scorer is not None:
        changes["scorer"] = scorer
    if individual is not None:
        changes["individual"] = individual
    if frame_labels is not None:
        changes["frame_labels"] = tuple(frame_labels)
    if changes:
        fields = dict(
            bodyparts=tracks.bodyparts, points=tracks.points, likelihood=tracks.likelihood,
            scorer=tracks.scorer, fps=tracks.fps, individual=tracks.individual,
            frame_labels=tracks.frame_labels,
        )
        fields.update(changes)
        tracks = DLCTracks(**fields)
    df = _tracks_dataframe(tracks, include_likelihood)
    p.parent.mkdir(parents=True, exist_ok=True)
    if kind == "csv":
        from .json_format import _atomic_write_text

        buf = io.StringIO()
        df.to_csv(buf)
        return _atomic_write_text(p, buf.getvalue())
    from ._tempfiles import locked_temp, remove_stale_temps

    remove_stale_temps(p)
    fd, tmp = locked_temp(p.parent, p.name, lock=False)  # HDF5 locks the file while writing
    os.close(fd)
    try:
        try:
            df.to_hdf(tmp, key=_DEFAULT_KEY, mode="w")
        except ImportError as exc:
            raise ImportError("writing DLC .h5 files needs the 'tables' package") from exc
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def project_to_dlc(
    skeleton,
    motion,
    camera,
    points: str = "joints",
    *,
    names: Sequence[str] | None = None,
    scorer: str = "fauna_nb",
) -> DLCTracks:
    """Project a model's 3D points through a camera into DLC keypoints.

    Parameters
    ----------
    skeleton : fauna_nb.model.Skeleton
    motion : fauna_nb.model.Motion
    camera : fauna_nb.capture.Camera
        Anything with ``project(points (..., 3)) -> (..., 2)`` pixels.
    points : {"joints", "landmarks"}
        ``"joints"``: every segment's joint centre (bodypart = segment name);
        ``"landmarks"``: the named points in ``skeleton.metadata["landmarks"]``.
    names : sequence of str, optional
        Subset (and order) of joints or landmarks to export.
    scorer : str
        Scorer name written into the header.

    Returns
    -------
    DLCTracks
        Likelihood 1.0 everywhere (the points are model output, not
        detections); ``fps`` from the motion.
    """
    from fauna_nb.model import forward_kinematics
    from fauna_nb.model.validation import check_motion
    from fauna_nb.motion.table import compute_landmark_positions

    check_motion(skeleton, motion)
    if not hasattr(camera, "project"):
        raise TypeError(f"camera must have a project() method, got {type(camera).__name__}")
    if points == "joints":
        world = forward_kinematics(skeleton, motion)
        all_names = skeleton.names
        xyz = world[..., :3, 3]
        if names is not None:
            idx = skeleton.indices(names)
            all_names = [skeleton.names[i] for i in idx]
            xyz = xyz[:, idx]
    elif points == "landmarks":
        all_names, xyz = compute_landmark_positions(skeleton, motion, names=names)
    else:
        raise ValueError(f"points must be 'joints' or 'landmarks', got {points!r}")
    px = np.asarray(camera.project(xyz), dtype=float)
    lik = np.where(np.isfinite(px).all(axis=2), 1.0, 0.0)
    return DLCTracks(list(all_names), px, lik, scorer, motion.fps)
