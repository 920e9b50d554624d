"""One frame's active contour: a small immutable polyline and pure edit functions.

Coordinates are pixels ``(x, y)``: x to the right, y down, origin at the top-left
corner of the top-left pixel (so the centre of pixel ``[row, col]`` is at
``(col + 0.5, row + 0.5)``). This is the OpenCV and canvas convention used across
fauna_nb.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

__all__ = [
    "Contour",
    "as_points",
    "delete_point",
    "insert_point",
    "move_point",
    "resample",
    "rotate",
    "self_crossings",
    "translate",
]


def as_points(points, *, name: str = "points", min_points: int = 2, allow_nan: bool = False):
    """Validate and convert control points to a float64 ``(n, 2)`` array.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Control points ``(x, y)`` in pixels.
    name : str
        Name used in error messages.
    min_points : int
        Smallest accepted ``n``.
    allow_nan : bool
        Accept NaN rows (all-NaN rows mean "absent"); infinities are never accepted.

    Returns
    -------
    numpy.ndarray, shape (n, 2), float64
        A new array (never a view of the input).

    Raises
    ------
    TypeError
        If ``points`` is not numeric.
    ValueError
        On a wrong shape, too few points, or non-finite values.
    """
    try:
        arr = np.array(points, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{name} must be numeric array_like of shape (n, 2); got {type(points).__name__}"
        ) from exc
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (n, 2); got shape {arr.shape}")
    if arr.shape[0] < min_points:
        raise ValueError(
            f"{name} needs at least {min_points} points; got {arr.shape[0]}"
        )
    if allow_nan:
        if np.isinf(arr).any():
            raise ValueError(f"{name} must not contain infinities")
    elif not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise ValueError(
            f"{name} must be finite; got NaN or inf at point index(es) {bad.tolist()}"
        )
    return arr


def _as_xy(xy, name: str = "xy") -> np.ndarray:
    arr = np.asarray(xy, dtype=np.float64)
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a pair (x, y); got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite; got {arr.tolist()}")
    return arr.copy()


def _as_index(i, n: int, name: str = "i") -> int:
    if isinstance(i, bool) or not isinstance(i, Integral):
        raise TypeError(f"{name} must be an integer; got {type(i).__name__}")
    i = int(i)
    if not -n <= i < n:
        raise IndexError(f"{name}={i} out of range for {n} points")
    return i % n


def _as_angle(angle) -> float:
    if isinstance(angle, bool) or not isinstance(angle, Real) or not math.isfinite(angle):
        raise ValueError(f"angle must be a finite real number (radians); got {angle!r}")
    return float(angle)


def move_point(points, i: int, xy) -> np.ndarray:
    """Return a copy of ``points`` with point ``i`` moved to ``xy``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Control points in pixels.
    i : int
        Index of the point (negative indices count from the end).
    xy : array_like, shape (2,)
        New position in pixels.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
    """
    out = as_points(points)
    out[_as_index(i, len(out))] = _as_xy(xy)
    return out


def insert_point(points, after: int, xy=None, *, closed: bool = False) -> np.ndarray:
    """Return a copy of ``points`` with a new point inserted after index ``after``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Control points in pixels.
    after : int
        The new point gets index ``after + 1``. ``-1`` inserts before the first point.
    xy : array_like, shape (2,), optional
        Position of the new point. By default the midpoint of the edge from
        ``after`` to ``after + 1`` (for the last point of a closed contour the
        closing edge; for an open contour's ends, the end is extended by half of
        the neighbouring edge).
    closed : bool
        Whether the polyline is closed (only affects the default position).

    Returns
    -------
    numpy.ndarray, shape (n + 1, 2)
    """
    pts = as_points(points)
    n = len(pts)
    if isinstance(after, bool) or not isinstance(after, Integral):
        raise TypeError(f"after must be an integer; got {type(after).__name__}")
    after = int(after)
    if not -1 <= after < n:
        raise IndexError(f"after={after} out of range [-1, {n - 1}] for {n} points")
    if xy is None:
        xy = _edge_point(pts, after, 0.5, closed)
    else:
        xy = _as_xy(xy)
    return np.insert(pts, after + 1, xy, axis=0)


def _edge_point(pts: np.ndarray, after: int, t: float, closed: bool) -> np.ndarray:
    """Point at fraction ``t`` along the edge leaving ``after`` (see insert_point)."""
    n = len(pts)
    if after == -1:
        if closed:
            a, b = pts[-1], pts[0]
            return a + t * (b - a)
        return pts[0] - t * (pts[1] - pts[0])
    if after == n - 1:
        if closed:
            a, b = pts[-1], pts[0]
            return a + t * (b - a)
        return pts[-1] + t * (pts[-1] - pts[-2])
    return pts[after] + t * (pts[after + 1] - pts[after])


def delete_point(points, i: int, *, min_points: int = 2) -> np.ndarray:
    """Return a copy of ``points`` without point ``i``.

    Raises
    ------
    ValueError
        If fewer than ``min_points`` points would remain.
    """
    pts = as_points(points)
    i = _as_index(i, len(pts))
    if len(pts) - 1 < min_points:
        raise ValueError(
            f"cannot delete: a contour needs at least {min_points} points; it has {len(pts)}"
        )
    return np.delete(pts, i, axis=0)


def translate(points, dxy) -> np.ndarray:
    """Return ``points + dxy`` (rigid translation by ``dxy`` pixels)."""
    return as_points(points) + _as_xy(dxy, "dxy")


def rotate(points, angle: float, center=None) -> np.ndarray:
    """Rigidly rotate ``points`` by ``angle`` radians about ``center``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
    angle : float
        Radians. Positive angles turn +x toward +y, i.e. clockwise on screen
        (image y points down).
    center : array_like, shape (2,), optional
        Centre of rotation in pixels; default the mean of the points.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
    """
    pts = as_points(points)
    angle = _as_angle(angle)
    c = pts.mean(axis=0) if center is None else _as_xy(center, "center")
    cs, sn = math.cos(angle), math.sin(angle)
    rot = np.array([[cs, -sn], [sn, cs]])
    return (pts - c) @ rot.T + c


def resample(points, n: int | None = None, *, spacing: float | None = None,
             closed: bool = False) -> np.ndarray:
    """Resample a polyline to evenly spaced points along its arc length.

    Give exactly one of ``n`` or ``spacing``.

    Parameters
    ----------
    points : array_like, shape (m, 2)
    n : int, optional
        Number of output points (>= 2). An open polyline keeps both end points;
        a closed one keeps the first point and spaces ``n`` points around the loop.
    spacing : float, optional
        Target distance between neighbours in pixels; the number of points is
        chosen so the actual spacing is as close as possible.
    closed : bool
        Whether the polyline is closed.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
    """
    pts = as_points(points)
    if (n is None) == (spacing is None):
        raise ValueError("give exactly one of n or spacing")
    loop = np.vstack([pts, pts[:1]]) if closed else pts
    seg = np.linalg.norm(np.diff(loop, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    if total <= 0:
        raise ValueError("cannot resample a contour of zero length")
    if spacing is not None:
        if not (isinstance(spacing, Real) and math.isfinite(spacing) and spacing > 0):
            raise ValueError(f"spacing must be a positive number of pixels; got {spacing!r}")
        k = max(1, round(total / spacing))
        n = k if closed else k + 1
        n = max(n, 2)
    if isinstance(n, bool) or not isinstance(n, Integral) or n < 2:
        raise ValueError(f"n must be an integer >= 2; got {n!r}")
    n = int(n)
    targets = np.arange(n) * (total / n) if closed else np.linspace(0.0, total, n)
    # drop zero-length segments so interpolation is well defined
    keep = np.concatenate([[True], seg > 0])
    s_k, loop_k = s[keep], loop[keep]
    x = np.interp(targets, s_k, loop_k[:, 0])
    y = np.interp(targets, s_k, loop_k[:, 1])
    return np.column_stack([x, y])


@dataclass(frozen=True, eq=False)
class Contour:
    """One frame's active contour: an open or closed polyline of control points.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Control points ``(x, y)`` in pixels, n >= 2, finite. Stored as a
        read-only float64 copy.
    closed : bool
        True if the last point connects back to the first.

    Notes
    -----
    Edits return new objects; a Contour is never changed in place.
    """

    points: np.ndarray
    closed: bool = False

    def __post_init__(self):
        pts = as_points(self.points)
        if not isinstance(self.closed, (bool, np.bool_)):
            raise TypeError(f"closed must be a bool; got {type(self.closed).__name__}")
        if self.closed and len(pts) < 3:
            raise ValueError(f"a closed contour needs at least 3 points; got {len(pts)}")
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "closed", bool(self.closed))

    def __len__(self) -> int:
        return len(self.points)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Contour):
            return NotImplemented
        return self.closed == other.closed and np.array_equal(self.points, other.points)

    __hash__ = None  # mutable-looking array payload: not hashable

    def __repr__(self) -> str:
        return f"Contour(n_points={len(self)}, closed={self.closed})"

    @property
    def edges(self) -> np.ndarray:
        """Edge vectors, shape ``(n_edges, 2)``; n_edges is n (closed) or n - 1 (open)."""
        p = self.points
        nxt = np.roll(p, -1, axis=0) if self.closed else p[1:]
        return nxt - (p if self.closed else p[:-1])

    @property
    def length(self) -> float:
        """Total length in pixels (including the closing edge when closed)."""
        return float(np.linalg.norm(self.edges, axis=1).sum())

    def move_point(self, i: int, xy) -> Contour:
        """New contour with point ``i`` at ``xy`` (see :func:`move_point`)."""
        return Contour(move_point(self.points, i, xy), self.closed)

    def insert_point(self, after: int, xy=None) -> Contour:
        """New contour with a point inserted after ``after`` (see :func:`insert_point`)."""
        return Contour(insert_point(self.points, after, xy, closed=self.closed), self.closed)

    def delete_point(self, i: int) -> Contour:
        """New contour without point ``i`` (see :func:`delete_point`)."""
        return Contour(delete_point(self.points, i, min_points=3 if self.closed else 2),
                       self.closed)

    def translate(self, dxy) -> Contour:
        """New contour moved by ``dxy`` pixels."""
        return Contour(translate(self.points, dxy), self.closed)

    def rotate(self, angle: float, center=None) -> Contour:
        """New contour rotated by ``angle`` radians about ``center`` (see :func:`rotate`)."""
        return Contour(rotate(self.points, angle, center), self.closed)

    def resample(self, n: int | None = None, *, spacing: float | None = None) -> Contour:
        """New contour with evenly spaced points (see :func:`resample`)."""
        return Contour(resample(self.points, n, spacing=spacing, closed=self.closed),
                       self.closed)


def self_crossings(points, *, closed: bool = False) -> np.ndarray:
    """Pairs of edges of a polyline that cross each other.

    Neighbouring edges (which share a point) are not counted; touching
    end points are not crossings.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Control points in pixels.
    closed : bool
        Whether the last point connects back to the first.

    Returns
    -------
    numpy.ndarray, shape (k, 2), int
        ``(i, j)`` with ``i < j``: edge ``i`` runs from point ``i`` to point
        ``i + 1`` (mod n when closed). Empty when the polyline is simple.
    """
    p = as_points(points)
    q = np.roll(p, -1, axis=0) if closed else p[1:]
    a = p if closed else p[:-1]
    m = len(a)
    if m < 3:
        return np.zeros((0, 2), dtype=int)
    i, j = np.triu_indices(m, k=2)
    if closed:
        keep = ~((i == 0) & (j == m - 1))
        i, j = i[keep], j[keep]
    d1, d2 = q[i] - a[i], q[j] - a[j]

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    s1 = cross(d1, a[j] - a[i])
    s2 = cross(d1, q[j] - a[i])
    s3 = cross(d2, a[i] - a[j])
    s4 = cross(d2, q[i] - a[j])
    hit = (s1 * s2 < 0) & (s3 * s4 < 0)
    return np.column_stack([i[hit], j[hit]])
