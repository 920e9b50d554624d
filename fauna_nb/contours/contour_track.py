"""One active contour over a whole clip, stored as arrays, with validated edits and undo."""

from __future__ import annotations

import math
import re
from enum import IntEnum
from numbers import Integral

import numpy as np

from .contour import Contour, _as_angle, _as_xy, as_points

__all__ = ["ContourTrack", "FrameStatus"]

_STATE_FORMAT = "fauna_nb.ContourTrack"
_STATE_VERSION = 1
_HEX = re.compile(r"^#[0-9a-fA-F]{6}$")


class FrameStatus(IntEnum):
    """How a frame's contour came to be (stored as ``int8`` in ``ContourTrack.status``)."""

    ABSENT = 0  #: no contour in this frame (points are NaN)
    USER = 1  #: drawn or edited by the user; the tracker never overwrites it
    COPIED = 2  #: copied from another frame
    EXTRAPOLATED = 3  #: constant-velocity extrapolation from two previous frames
    INTERPOLATED = 4  #: interpolated between user frames before and after
    TRACKED = 5  #: predicted and relaxed by the tracker


def _check_name(name) -> str:
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty str; got {name!r}")
    return name


def _check_color(color) -> str:
    if not isinstance(color, str) or not _HEX.match(color):
        raise ValueError(f"color must be a hex string like '#ff8800'; got {color!r}")
    return color.lower()


def _check_status(status) -> FrameStatus:
    try:
        return FrameStatus(int(status))
    except (TypeError, ValueError):
        raise ValueError(
            f"status must be one of {[s.name for s in FrameStatus]}; got {status!r}"
        ) from None


def _check_positive_int(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ValueError(f"{what} must be a positive integer; got {value!r}")
    return int(value)


def _check_max_undo(value) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 0:
        raise ValueError(f"max_undo must be an integer >= 0; got {value!r}")
    return int(value)


def _check_state_meta(meta, fmt: str, version: int, what: str) -> None:
    """Raise ValueError unless ``meta`` is a state dict of format ``fmt`` and ``version``."""
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        raise ValueError(f"meta must be a dict with format={fmt!r}")
    if meta.get("version") != version:
        raise ValueError(f"unsupported {what} state version {meta.get('version')!r}")


def _track_list(items, cls, what: str, n_frames: int) -> list:
    """``items`` (one track or several) as a non-empty list of ``cls`` of ``n_frames`` frames."""
    out = [items] if isinstance(items, cls) else list(items)
    if not out:
        raise ValueError(f"no {what}s to track")
    for t in out:
        if not isinstance(t, cls):
            raise TypeError(f"{what}s must be {cls.__name__} objects; got {type(t).__name__}")
        if t.n_frames != n_frames:
            raise ValueError(f"{what} {t.name!r} has {t.n_frames} frames; the video has "
                             f"{n_frames}")
    return out


class _FrameTrack:
    """What every track over a clip shares: a ``status`` per frame and frame lookups.

    Subclasses (:class:`ContourTrack`, :class:`~fauna_nb.contours.keypoints.KeypointTrack`)
    hold ``status (n_frames,) int8`` and ``name``.
    """

    status: np.ndarray
    name: str

    @property
    def n_frames(self) -> int:
        """Number of frames of the clip."""
        return len(self.status)

    def _frame_index(self, frame) -> int:
        if isinstance(frame, bool) or not isinstance(frame, Integral):
            raise TypeError(f"frame must be an integer; got {type(frame).__name__}")
        frame = int(frame)
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"frame {frame} out of range [0, {self.n_frames - 1}]")
        return frame

    def has_frame(self, frame: int) -> bool:
        """True if the track exists in ``frame``."""
        return bool(self.status[self._frame_index(frame)] != FrameStatus.ABSENT)

    def user_frames(self) -> np.ndarray:
        """Frame indices whose status is ``USER``, ascending, shape ``(k,)``."""
        return np.flatnonzero(self.status == FrameStatus.USER)

    def present_frames(self) -> np.ndarray:
        """Frame indices where the track exists, ascending, shape ``(k,)``."""
        return np.flatnonzero(self.status != FrameStatus.ABSENT)


class ContourTrack(_FrameTrack):
    """One active contour over a clip: ``(n_frames, n_points, 2)`` points with status.

    Parameters
    ----------
    name : str
        Name of the contour (e.g. ``"back"``), unique within a project.
    n_frames : int
        Number of frames of the clip.
    closed : bool
        Whether the polyline is closed.
    color : str
        Display colour as ``'#rrggbb'``.
    max_undo : int
        Number of edits kept for :meth:`undo`.

    Attributes
    ----------
    points : numpy.ndarray, shape (n_frames, n_points, 2), float64
        Control points in pixels; NaN in frames where the contour is absent.
    status : numpy.ndarray, shape (n_frames,), int8
        :class:`FrameStatus` code per frame.
    occluded : numpy.ndarray, shape (n_frames, n_points), bool
        True where a point is hidden: it gets no image force when relaxed.

    Notes
    -----
    Treat the arrays as read-only and change them through the methods: each
    method validates its input, records one undo step and bumps
    :attr:`revision` (which views can watch to redraw).

    All frames share one number of points. :meth:`insert_point` and
    :meth:`delete_point` therefore act on every frame: the new point is placed
    in the edited frame where asked, and in every other frame that has the
    contour at the same fraction along the same edge (the fraction is that of
    the new point projected onto the edge in the edited frame; 0.5 when no
    position is given). Only the edited frame becomes ``USER``.

    An empty track (every frame ``ABSENT``) takes its number of points from the
    first :meth:`set_frame`.
    """

    def __init__(self, name: str, n_frames: int, *, closed: bool = False,
                 color: str = "#ff8800", max_undo: int = 100):
        self.name = _check_name(name)
        n_frames = _check_positive_int(n_frames, "n_frames")
        if not isinstance(closed, (bool, np.bool_)):
            raise TypeError(f"closed must be a bool; got {type(closed).__name__}")
        max_undo = _check_max_undo(max_undo)
        self.closed = bool(closed)
        self.color = _check_color(color)
        self.points = np.full((n_frames, 0, 2), np.nan)
        self.status = np.zeros(n_frames, dtype=np.int8)
        self.occluded = np.zeros((n_frames, 0), dtype=bool)
        self.max_undo = int(max_undo)
        self._undo: list = []  # (serial, kind, label, ...) oldest first
        self._serial = 0
        self._protect: int | None = None
        self.revision = 0
        from .quality import FrameQuality

        #: per-frame tracking quality (see :mod:`fauna_nb.contours.quality`); not saved
        self.quality = FrameQuality(n_frames)

    # ------------------------------------------------------------------ creation
    @classmethod
    def from_points(cls, name: str, n_frames: int, frame: int, points, *,
                    closed: bool = False, color: str = "#ff8800", max_undo: int = 100
                    ) -> ContourTrack:
        """A new track with ``points`` drawn by the user in ``frame``.

        Parameters
        ----------
        name, n_frames, closed, color, max_undo
            As for :class:`ContourTrack`.
        frame : int
            Frame index where the contour is drawn.
        points : array_like, shape (n_points, 2)
            Control points in pixels.
        """
        tr = cls(name, n_frames, closed=closed, color=color, max_undo=max_undo)
        tr.set_frame(frame, points)
        tr._undo.clear()
        return tr

    # ---------------------------------------------------------------- properties
    @property
    def n_points(self) -> int:
        """Number of control points (0 for an empty track)."""
        return self.points.shape[1]

    def __repr__(self) -> str:
        return (f"ContourTrack({self.name!r}, n_frames={self.n_frames}, "
                f"n_points={self.n_points}, closed={self.closed}, "
                f"user_frames={self.user_frames().tolist()[:10]})")

    def _present_frame(self, frame) -> int:
        f = self._frame_index(frame)
        if self.status[f] == FrameStatus.ABSENT:
            raise ValueError(f"contour {self.name!r} is absent in frame {f}")
        return f

    def frame(self, i: int) -> Contour:
        """The contour in frame ``i`` as an immutable :class:`Contour`."""
        f = self._present_frame(i)
        return Contour(self.points[f], self.closed)

    # ---------------------------------------------------------------- undo
    def _push(self, entry: tuple) -> None:
        self._serial += 1
        self._undo.append((self._serial, *entry))
        self._trim()

    def _trim(self) -> None:
        if self._protect is not None:
            return  # an edit in progress (see undo_depth): trim after it is squashed
        while len(self._undo) > self.max_undo:
            self._undo.pop(0)

    def _push_frame(self, frame: int, label: str):
        self._push(("frame", label, frame, self.points[frame].copy(),
                    int(self.status[frame]), self.occluded[frame].copy()))

    def _push_full(self, label: str):
        self._push(("full", label, self.points.copy(), self.status.copy(),
                    self.occluded.copy()))

    def _changed(self):
        self.revision += 1

    def _apply_undo(self, entry) -> str:
        kind, label = entry[1], entry[2]
        if kind == "frame":
            _, _, _, f, pts, st, occ = entry
            self.points[f] = pts
            self.status[f] = st
            self.occluded[f] = occ
        elif kind == "full":
            _, _, _, pts, st, occ = entry
            self.points, self.status, self.occluded = pts, st, occ
        else:  # "multi": several steps merged by squash_undo, newest first
            for sub in reversed(entry[3]):
                self._apply_undo(sub)
        return label

    def undo(self) -> str | None:
        """Revert the last recorded edit.

        Returns
        -------
        str or None
            Label of the undone edit (e.g. ``"move_point"``), or None if there
            was nothing to undo.
        """
        if not self._undo:
            return None
        label = self._apply_undo(self._undo.pop())
        self._changed()
        return label

    @property
    def undo_depth(self) -> int:
        """A mark for :meth:`squash_undo`: the serial number of the newest undo step.

        Reading it starts an *edit in progress* (e.g. a mouse drag): no step is
        dropped for ``max_undo`` until :meth:`squash_undo` has merged the steps
        recorded since into one.
        """
        self._protect = self._serial if self._protect is None else min(self._protect,
                                                                         self._serial)
        return self._serial

    def squash_undo(self, mark: int) -> None:
        """Merge every undo step recorded after ``mark`` (from :attr:`undo_depth`) into one.

        One :meth:`undo` then reverts them all, e.g. a whole drag of a point.
        """
        if isinstance(mark, bool) or not isinstance(mark, Integral):
            raise TypeError(f"mark must be an integer from undo_depth; got {mark!r}")
        later = [e for e in self._undo if e[0] > mark]
        self._protect = None
        if len(later) >= 2:
            del self._undo[-len(later):]
            self._serial += 1
            self._undo.append((self._serial, "multi", later[-1][2], later))
        self._trim()

    @property
    def can_undo(self) -> bool:
        """True if :meth:`undo` would revert something."""
        return bool(self._undo)

    # ---------------------------------------------------------------- edits
    def _check_points(self, points) -> np.ndarray:
        pts = as_points(points, min_points=3 if self.closed else 2)
        return pts

    def set_frame(self, frame: int, points, status: FrameStatus = FrameStatus.USER, *,
                  occluded=None) -> None:
        """Set the whole contour in one frame.

        Parameters
        ----------
        frame : int
            Frame index.
        points : array_like, shape (n_points, 2)
            Control points in pixels; finite. ``n_points`` must match the track
            unless the track is empty.
        status : FrameStatus
            Anything but ``ABSENT`` (use :meth:`clear_frame`).
        occluded : array_like of bool, shape (n_points,), optional
            Occlusion flags; default keep the frame's flags (or all False).
        """
        f = self._frame_index(frame)
        pts = self._check_points(points)
        status = _check_status(status)
        if status == FrameStatus.ABSENT:
            raise ValueError("set_frame cannot set ABSENT; use clear_frame(frame)")
        occ = None
        if occluded is not None:
            occ = np.asarray(occluded)
            if occ.shape != (len(pts),) or occ.dtype != bool:
                raise ValueError(
                    f"occluded must be a bool array of shape ({len(pts)},); "
                    f"got {occ.dtype} {occ.shape}")
        if len(pts) != self.n_points:
            if self.present_frames().size and not (
                    self.present_frames().size == 1 and self.status[f] != FrameStatus.ABSENT):
                raise ValueError(
                    f"contour {self.name!r} has {self.n_points} points in its other frames; "
                    f"got {len(pts)} (use insert_point/delete_point to change the count)")
            self._push_full("set_frame")
            self.points = np.full((self.n_frames, len(pts), 2), np.nan)
            self.status = np.zeros(self.n_frames, dtype=np.int8)
            self.occluded = np.zeros((self.n_frames, len(pts)), dtype=bool)
        else:
            self._push_frame(f, "set_frame")
        self.points[f] = pts
        self.status[f] = status
        if occ is not None:
            self.occluded[f] = occ
        self._changed()

    def clear_frame(self, frame: int) -> None:
        """Remove the contour from ``frame`` (status ``ABSENT``, points NaN)."""
        f = self._frame_index(frame)
        self._push_frame(f, "clear_frame")
        self.points[f] = np.nan
        self.status[f] = FrameStatus.ABSENT
        self.occluded[f] = False
        self._changed()

    def set_occluded(self, frame: int, i, value: bool = True) -> None:
        """Mark point(s) ``i`` in ``frame`` as occluded (``value=True``) or visible."""
        f = self._present_frame(frame)
        idx = np.atleast_1d(np.asarray(i))
        if idx.dtype.kind not in "iu" or ((idx < -self.n_points) | (idx >= self.n_points)).any():
            raise IndexError(f"point index {i!r} out of range for {self.n_points} points")
        self._push_frame(f, "set_occluded")
        self.occluded[f, idx] = bool(value)
        self._changed()

    def move_point(self, frame: int, i: int, xy) -> None:
        """Move point ``i`` of ``frame`` to ``xy`` (pixels); the frame becomes ``USER``."""
        f = self._present_frame(frame)
        i = self._point_index(i)
        xy = _as_xy(xy)
        self._push_frame(f, "move_point")
        self.points[f, i] = xy
        self.status[f] = FrameStatus.USER
        self._changed()

    def _point_index(self, i) -> int:
        if isinstance(i, bool) or not isinstance(i, Integral):
            raise TypeError(f"point index must be an integer; got {type(i).__name__}")
        i = int(i)
        if not -self.n_points <= i < self.n_points:
            raise IndexError(f"point index {i} out of range for {self.n_points} points")
        return i % self.n_points

    def translate(self, frame: int, dxy) -> None:
        """Move the whole contour in ``frame`` by ``dxy`` pixels; the frame becomes ``USER``."""
        f = self._present_frame(frame)
        d = _as_xy(dxy, "dxy")
        self._push_frame(f, "translate")
        self.points[f] += d
        self.status[f] = FrameStatus.USER
        self._changed()

    def rotate(self, frame: int, angle: float, center=None) -> None:
        """Rotate the contour in ``frame`` by ``angle`` radians about ``center``.

        ``center`` defaults to the mean of the points; positive angles turn +x
        toward +y (clockwise on screen). The frame becomes ``USER``.
        """
        f = self._present_frame(frame)
        angle = _as_angle(angle)
        p = self.points[f]
        c = p.mean(axis=0) if center is None else _as_xy(center, "center")
        cs, sn = math.cos(angle), math.sin(angle)
        new = (p - c) @ np.array([[cs, sn], [-sn, cs]]) + c
        self._push_frame(f, "rotate")
        self.points[f] = new
        self.status[f] = FrameStatus.USER
        self._changed()

    def insert_point(self, frame: int, after_i: int, xy=None) -> None:
        """Insert a point after index ``after_i`` in every frame.

        Parameters
        ----------
        frame : int
            The frame being edited; it becomes ``USER``.
        after_i : int
            The new point gets index ``after_i + 1``; ``-1`` inserts before point 0.
        xy : array_like, shape (2,), optional
            Position in ``frame``; default the midpoint of the edge. Other frames
            get the point at the same fraction along their copy of the edge.
        """
        f = self._present_frame(frame)
        n = self.n_points
        if isinstance(after_i, bool) or not isinstance(after_i, Integral):
            raise TypeError(f"after_i must be an integer; got {type(after_i).__name__}")
        after_i = int(after_i)
        if not -1 <= after_i < n:
            raise IndexError(f"after_i={after_i} out of range [-1, {n - 1}] for {n} points")
        a_idx, b_idx, t_sign = self._edge_ends(after_i)
        p = self.points[f]
        if xy is None:
            t = 0.5
            xy_f = None
        else:
            xy_f = _as_xy(xy)
            d = p[b_idx] - p[a_idx]
            dd = float(d @ d)
            t = 0.5 if dd == 0 else float((xy_f - p[a_idx]) @ d / dd)
            if t_sign == 0:
                t = min(max(t, 0.0), 1.0)
        new_pts = self.points[:, a_idx] + t * (self.points[:, b_idx] - self.points[:, a_idx])
        if xy_f is not None:
            new_pts[f] = xy_f
        occ_new = self.occluded[:, a_idx] & self.occluded[:, b_idx]
        occ_new[f] = False
        self._push_full("insert_point")
        self.points = np.insert(self.points, after_i + 1, new_pts, axis=1)
        self.occluded = np.insert(self.occluded, after_i + 1, occ_new, axis=1)
        self.status[f] = FrameStatus.USER
        self._changed()

    def _edge_ends(self, after_i: int):
        """End indices (a, b) of the edge on which a point inserted after ``after_i`` lies.

        The new point is ``a + t (b - a)``; for an open contour's ends the edge is
        the neighbouring one extended (t outside [0, 1]); returns a flag that is
        0 for an interior edge (t is clamped to [0, 1]).
        """
        n = self.n_points
        if self.closed and after_i in (-1, n - 1):
            return n - 1, 0, 0
        if after_i == -1:  # extend backward from point 0
            return 0, 1, -1
        if after_i == n - 1:
            return n - 2, n - 1, 1
        return after_i, after_i + 1, 0

    def delete_point(self, frame: int, i: int) -> None:
        """Delete point ``i`` from every frame; ``frame`` (the edited one) becomes ``USER``."""
        f = self._present_frame(frame)
        i = self._point_index(i)
        min_n = 3 if self.closed else 2
        if self.n_points - 1 < min_n:
            raise ValueError(
                f"cannot delete: contour {self.name!r} needs at least {min_n} points; "
                f"it has {self.n_points}")
        self._push_full("delete_point")
        self.points = np.delete(self.points, i, axis=1)
        self.occluded = np.delete(self.occluded, i, axis=1)
        self.status[f] = FrameStatus.USER
        self._changed()

    def resample(self, frame: int, n: int | None = None, *, spacing: float | None = None
                 ) -> None:
        """Resample ``frame`` to evenly spaced points; the track must have no other frames.

        Changing the number of points of one frame would break the other frames'
        point correspondence, so this is offered only while the contour exists in
        a single frame (typically right after drawing it).
        """
        f = self._present_frame(frame)
        others = [g for g in self.present_frames() if g != f]
        if others:
            raise ValueError(
                f"resample needs a contour that exists only in frame {f}; "
                f"{self.name!r} also exists in {len(others)} other frame(s)")
        new = Contour(self.points[f], self.closed).resample(n, spacing=spacing).points
        self._push_full("resample")
        self.points = np.full((self.n_frames, len(new), 2), np.nan)
        self.points[f] = new
        self.occluded = np.zeros((self.n_frames, len(new)), dtype=bool)
        self.status[f] = FrameStatus.USER
        self._changed()

    # ------------------------------------------------------------ bulk (tracker)
    def _write_frames(self, frames, points, status, occluded, label: str) -> None:
        """Write several frames at once with a single undo step (used by the tracker)."""
        self._push_full(label)
        self.points[frames] = points
        self.status[frames] = status
        self.occluded[frames] = occluded
        self._changed()

    def copy(self) -> ContourTrack:
        """Independent copy (without undo history)."""
        meta, arrays = self.to_state()
        return ContourTrack.from_state(meta, arrays)

    # ------------------------------------------------------------ serialisation
    def to_state(self) -> tuple[dict, dict]:
        """State for project files.

        Returns
        -------
        meta : dict
            JSON-safe: ``format``, ``version``, ``name``, ``closed``, ``color``,
            ``n_frames``, ``n_points``, ``status_names`` (code -> name).
        arrays : dict of numpy.ndarray
            ``points`` (n_frames, n_points, 2) float64, ``status`` (n_frames,)
            int8, ``occluded`` (n_frames, n_points) bool. Copies.

        Notes
        -----
        The undo history is not saved.
        """
        meta = {
            "format": _STATE_FORMAT,
            "version": _STATE_VERSION,
            "name": self.name,
            "closed": self.closed,
            "color": self.color,
            "n_frames": self.n_frames,
            "n_points": self.n_points,
            "status_names": {str(int(s)): s.name for s in FrameStatus},
        }
        arrays = {
            "points": self.points.copy(),
            "status": self.status.copy(),
            "occluded": self.occluded.copy(),
        }
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: dict) -> ContourTrack:
        """Rebuild a track from :meth:`to_state` output (exact round trip)."""
        _check_state_meta(meta, _STATE_FORMAT, _STATE_VERSION, "ContourTrack")
        for key in ("points", "status", "occluded"):
            if key not in arrays:
                raise ValueError(f"arrays is missing {key!r}")
        nf, npt = int(meta["n_frames"]), int(meta["n_points"])
        pts = np.asarray(arrays["points"], dtype=np.float64)
        st = np.asarray(arrays["status"])
        occ = np.asarray(arrays["occluded"])
        if pts.shape != (nf, npt, 2):
            raise ValueError(f"points must have shape {(nf, npt, 2)}; got {pts.shape}")
        if st.shape != (nf,) or st.dtype.kind not in "iu":
            raise ValueError(f"status must be an integer array of shape ({nf},); got {st.shape}")
        if not np.isin(st, [int(s) for s in FrameStatus]).all():
            raise ValueError("status contains unknown codes")
        if occ.shape != (nf, npt) or occ.dtype != bool:
            raise ValueError(f"occluded must be a bool array of shape {(nf, npt)}")
        present = st != FrameStatus.ABSENT
        if npt and (np.isnan(pts[present]).any() or not np.isnan(pts[~present]).all()):
            raise ValueError("points must be finite exactly in the frames that are not ABSENT")
        tr = cls(meta["name"], nf, closed=bool(meta["closed"]), color=meta["color"])
        tr.points = pts.copy()
        tr.status = st.astype(np.int8)
        tr.occluded = occ.copy()
        return tr
