"""Propagate a contour to other frames: copy, extrapolate, interpolate, optical flow.

The first three are the paper's (section 4.2); the optical-flow predictor
(pyramidal Lucas-Kanade) is ours, for fast motion. Track-level functions write
into the :class:`~fauna_nb.contours.ContourTrack` (one undo step, frame status
set to ``COPIED``, ``EXTRAPOLATED`` or ``INTERPOLATED``) unless ``write=False``,
and return the new points. ``USER`` frames are never overwritten by them.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from types import MappingProxyType

import cv2
import numpy as np
from scipy.interpolate import make_interp_spline

from ._kernels import _carry_points, _grey_max, _lk_points
from .contour import as_points
from .contour_track import ContourTrack, FrameStatus

__all__ = [
    "FAST_FLOW",
    "TRACKER_FLOW",
    "copy_frame",
    "extrapolate",
    "extrapolate_points",
    "interpolate",
    "predict_optical_flow",
    "predict_optical_flow_many",
    "to_grey_uint8",
]


#: The optical-flow settings :class:`~fauna_nb.contours.Tracker` uses unless told
#: otherwise (its ``flow`` option overrides single entries): a 15 px window, three
#: pyramid levels, at most 10 Lucas-Kanade iterations per level stopping once a
#: step is below 0.03 px, and every 5th point flowed (the others carried along by
#: the similarity of the flowed points around them). On the test scenes it is more
#: accurate than flowing every point with a 21 px window (see ``docs/contours.md``)
#: at about a seventh of the cost.
TRACKER_FLOW = MappingProxyType({"win_size": 15, "max_level": 3, "max_iter": 10, "eps": 0.03,
                                 "stride": 5})

#: A cheaper optical-flow setting (``track(..., flow=FAST_FLOW)``): an 11 px window
#: and every 8th point flowed. It passes the same accuracy tests as the default; for
#: smooth, well-textured motion.
FAST_FLOW = MappingProxyType({"win_size": 11, "max_iter": 10, "eps": 0.03, "stride": 8})

def _check_track(track):
    if not isinstance(track, ContourTrack):
        raise TypeError(f"track must be a ContourTrack; got {type(track).__name__}")
    return track


def _writable_target(track: ContourTrack, target) -> int:
    f = track._frame_index(target)
    if track.status[f] == FrameStatus.USER:
        raise ValueError(f"frame {f} of {track.name!r} is a USER frame; it is not overwritten "
                         f"(clear_frame it first to replace it)")
    return f


def _write(track, f, pts, occ, status, label):
    track._write_frames([f], pts[None], status, occ[None], label)


def copy_frame(track: ContourTrack, source: int, target: int, *, write: bool = True
               ) -> np.ndarray:
    """Copy the contour of frame ``source`` to frame ``target``.

    Returns
    -------
    numpy.ndarray, shape (n_points, 2)
        The copied points; written with status ``COPIED`` (occlusion flags
        copied too) when ``write``.
    """
    _check_track(track)
    s = track._present_frame(source)
    t = _writable_target(track, target)
    pts = track.points[s].copy()
    if write:
        _write(track, t, pts, track.occluded[s].copy(), FrameStatus.COPIED, "copy_frame")
    return pts


def extrapolate_points(older, newer) -> np.ndarray:
    """Constant-velocity step: ``newer + (newer - older)``, shapes ``(n, 2)``."""
    a = as_points(older, name="older")
    b = as_points(newer, name="newer")
    if a.shape != b.shape:
        raise ValueError(f"older and newer must have the same shape; got {a.shape}, {b.shape}")
    return 2.0 * b - a


def extrapolate(track: ContourTrack, target: int, *, direction: str = "forward",
                write: bool = True) -> np.ndarray:
    """Extrapolate frame ``target`` from the two frames before it at constant velocity.

    Parameters
    ----------
    track : ContourTrack
    target : int
    direction : {"forward", "backward"}
        ``"forward"`` uses frames ``target - 2`` and ``target - 1``;
        ``"backward"`` uses ``target + 2`` and ``target + 1``.
    write : bool
        Write the result with status ``EXTRAPOLATED``.

    Returns
    -------
    numpy.ndarray, shape (n_points, 2)
    """
    _check_track(track)
    if direction not in ("forward", "backward"):
        raise ValueError(f"direction must be 'forward' or 'backward'; got {direction!r}")
    t = _writable_target(track, target)
    d = 1 if direction == "forward" else -1
    f1, f2 = t - d, t - 2 * d
    for f in (f1, f2):
        if not 0 <= f < track.n_frames or not track.has_frame(f):
            raise ValueError(f"extrapolating frame {t} {direction} needs the contour in frames "
                             f"{f2} and {f1}; frame {f} has none")
    pts = extrapolate_points(track.points[f2], track.points[f1])
    if write:
        _write(track, t, pts, track.occluded[f1].copy(), FrameStatus.EXTRAPOLATED,
               "extrapolate")
    return pts


def interpolate(track: ContourTrack, target, *, kind: str = "linear", write: bool = True
                ) -> np.ndarray:
    """Interpolate frame(s) ``target`` between the user-set frames before and after.

    Parameters
    ----------
    track : ContourTrack
    target : int or sequence of int
        Frame(s) to fill; each needs a ``USER`` frame before and after it.
    kind : {"linear", "spline"}
        ``"linear"``: between the nearest user frames before and after.
        ``"spline"``: an interpolating cubic spline through *all* user frames
        (quadratic with three, linear with two), per point coordinate.
    write : bool
        Write the result with status ``INTERPOLATED`` (one undo step).

    Returns
    -------
    numpy.ndarray, shape (n_points, 2) or (n_targets, n_points, 2)
    """
    _check_track(track)
    if kind not in ("linear", "spline"):
        raise ValueError(f"kind must be 'linear' or 'spline'; got {kind!r}")
    scalar = isinstance(target, Integral) and not isinstance(target, bool)
    targets = [target] if scalar else list(target)
    frames = [_writable_target(track, t) for t in targets]
    user = track.user_frames()
    out = np.empty((len(frames), track.n_points, 2))
    occ = np.empty((len(frames), track.n_points), dtype=bool)
    spline = None
    for j, f in enumerate(frames):
        before, after = user[user < f], user[user > f]
        if not before.size or not after.size:
            raise ValueError(f"interpolating frame {f} of {track.name!r} needs USER frames "
                             f"before and after it; user frames are {user.tolist()}")
        a, b = before[-1], after[0]
        if kind == "linear":
            w = (f - a) / (b - a)
            out[j] = (1 - w) * track.points[a] + w * track.points[b]
        else:
            if spline is None:
                k = min(3, len(user) - 1)
                spline = make_interp_spline(user, track.points[user], k=k, axis=0)
            out[j] = spline(f)
        occ[j] = track.occluded[a] & track.occluded[b]
    if write and frames:
        track._write_frames(frames, out, FrameStatus.INTERPOLATED, occ, "interpolate")
    return out[0] if scalar else out


def to_grey_uint8(image) -> np.ndarray:
    """Greyscale ``uint8`` for optical flow.

    RGB ``(h, w, 3)`` uses the maximum of the channels (the paper's greyscale);
    floats are taken to be in [0, 1] and scaled by 255 (clipped).
    """
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] in (3, 4):
        if arr.dtype == np.uint8:
            out = np.empty(arr.shape[:2], np.uint8)
            _grey_max(arr, out)
            return out
        arr = np.maximum(np.maximum(arr[..., 0], arr[..., 1]), arr[..., 2])
    if arr.ndim != 2:
        raise ValueError(f"image must be (h, w) or (h, w, 3); got shape {arr.shape}")
    if arr.dtype == np.uint8:
        return np.ascontiguousarray(arr)
    if arr.dtype.kind == "f":
        return np.clip(np.nan_to_num(arr) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    if arr.dtype.kind in "iu":
        return np.clip(arr, 0, 255).astype(np.uint8)
    raise TypeError(f"image must be numeric; got dtype {arr.dtype}")


def _check_flow_options(win_size, max_level, fb_threshold, max_iter, eps, stride):
    if isinstance(win_size, bool) or not isinstance(win_size, Integral) or win_size < 5:
        raise ValueError(f"win_size must be an integer >= 5; got {win_size!r}")
    if isinstance(max_level, bool) or not isinstance(max_level, Integral) or max_level < 0:
        raise ValueError(f"max_level must be an integer >= 0; got {max_level!r}")
    if not isinstance(fb_threshold, Real) or not math.isfinite(fb_threshold) or fb_threshold <= 0:
        raise ValueError(f"fb_threshold must be a positive number; got {fb_threshold!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, Integral) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1; got {max_iter!r}")
    if not isinstance(eps, Real) or not math.isfinite(eps) or eps <= 0:
        raise ValueError(f"eps must be a positive number; got {eps!r}")
    if isinstance(stride, bool) or not isinstance(stride, Integral) or stride < 1:
        raise ValueError(f"stride must be an integer >= 1; got {stride!r}")


#: Smallest eigenvalue of the Lucas-Kanade structure tensor per window pixel, in
#: (grey levels per pixel)^2, below which a point is lost (as in OpenCV).
_MIN_EIG = 1e-4


def _pyramid(grey: np.ndarray, max_level: int, win_size: int) -> tuple:
    """Image pyramid for :func:`~fauna_nb.contours._kernels._lk_points`: level 0 first.

    Each level is ``cv2.pyrDown`` of the one before (5-tap Gaussian, then every
    second pixel), kept as ``uint8``; levels smaller than the window are not built.
    """
    levels = [np.ascontiguousarray(grey)]
    for _ in range(max_level):
        h, w = levels[-1].shape
        if (h + 1) // 2 <= win_size or (w + 1) // 2 <= win_size:
            break
        levels.append(cv2.pyrDown(levels[-1]))
    return tuple(levels)


def predict_optical_flow(prev_image, next_image, points, *, previous_points=None,
                         win_size: int = 21, max_level: int = 3, fb_threshold: float = 1.0,
                         max_iter: int = 30, eps: float = 0.01, stride: int = 1,
                         closed: bool = False):
    """Predict where control points move between two frames by pyramidal Lucas-Kanade.

    Runs pyramidal Lucas-Kanade (fauna_nb's numba implementation of the scheme
    of ``cv2.calcOpticalFlowPyrLK``, on ``cv2.pyrDown`` pyramids built once per
    image and shared by both passes) forward and backward; a point is *lost*
    when either pass fails, the forward-backward error exceeds
    ``fb_threshold`` pixels, or it leaves the image. Lost points fall back to
    constant velocity when ``previous_points`` is given, otherwise to the median
    displacement of the contour's good points (or no motion if none is good).

    Parameters
    ----------
    prev_image, next_image : array_like, shape (h, w) or (h, w, 3)
        Consecutive frames (see :func:`to_grey_uint8`).
    points : array_like, shape (n, 2)
        Control points in ``prev_image``, pixels.
    previous_points : array_like, shape (n, 2), optional
        The same points one frame earlier still (for the constant-velocity fallback).
    win_size : int
        Side of the square search window at each pyramid level, pixels (odd, >= 5).
    max_level : int
        Pyramid levels above the full image (motion up to about
        ``win_size / 2 * 2**max_level`` pixels is reachable).
    fb_threshold : float
        Largest accepted forward-backward error, pixels.
    max_iter, eps
        Lucas-Kanade iteration limits per level.
    stride : int
        Run the flow on every ``stride``-th point only (and the last point of
        an open contour). The points between two flowed points ``a`` and ``b``
        move by the similarity (rotation, uniform scale, translation) taking
        ``a`` and ``b`` to their new positions, which is exact for rigid motion;
        where it is degenerate (scale outside [0.5, 2]) their displacement is
        interpolated linearly. ``stride=4`` quarters the Lucas-Kanade work.
    closed : bool
        Whether the points form a closed contour (for the interpolation).

    Returns
    -------
    points : numpy.ndarray, shape (n, 2)
        Predicted points in ``next_image``.
    lost : numpy.ndarray, shape (n,), bool
        Points that used the fallback (with ``stride``, only flowed points count).

    See Also
    --------
    predict_optical_flow_many : several contours with one Lucas-Kanade call.
    """
    q, lost = predict_optical_flow_many(
        prev_image, next_image, [points],
        previous_points=None if previous_points is None else [previous_points],
        closed=[closed], win_size=win_size, max_level=max_level, fb_threshold=fb_threshold,
        max_iter=max_iter, eps=eps, stride=stride)
    return q[0], lost[0]


def predict_optical_flow_many(prev_image, next_image, contours, *, previous_points=None,
                              closed=None, win_size: int = 21, max_level: int = 3,
                              fb_threshold: float = 1.0, max_iter: int = 30,
                              eps: float = 0.01, stride: int = 1):
    """:func:`predict_optical_flow` for several contours in one pass.

    The image pyramids are built once for all points and both passes, which is
    what makes tracking many contours per frame cheap.

    Parameters
    ----------
    prev_image, next_image : array_like
        As for :func:`predict_optical_flow`.
    contours : sequence of array_like, each (n_i, 2)
        Control points per contour.
    previous_points : sequence of (array_like (n_i, 2) or None), optional
    closed : sequence of bool, optional
        Default all False.
    win_size, max_level, fb_threshold, max_iter, eps, stride
        As for :func:`predict_optical_flow`.

    Returns
    -------
    points : list of numpy.ndarray, each (n_i, 2)
    lost : list of numpy.ndarray, each (n_i,), bool
    """
    _check_flow_options(win_size, max_level, fb_threshold, max_iter, eps, stride)
    g0, g1 = to_grey_uint8(prev_image), to_grey_uint8(next_image)
    if g0.shape != g1.shape:
        raise ValueError(f"frames differ in size: {g0.shape} and {g1.shape}")
    pts, prevs, closed = _check_contours(contours, previous_points, closed)
    if not pts:
        return [], []
    return _flow_pyramids(_pyramid(g0, max_level, win_size), _pyramid(g1, max_level, win_size),
                          pts, prevs, closed, win_size=win_size, fb_threshold=fb_threshold,
                          max_iter=max_iter, eps=eps, stride=stride)


def _check_contours(contours, previous_points, closed):
    """Checked points, previous points and closed flags, one entry per contour."""
    pts = [as_points(c, name=f"contour {j} points", min_points=1)
           for j, c in enumerate(contours)]
    k = len(pts)
    prevs = [None] * k if previous_points is None else list(previous_points)
    closed = [False] * k if closed is None else [bool(c) for c in closed]
    if len(prevs) != k or len(closed) != k:
        raise ValueError(f"previous_points and closed need one entry per contour ({k})")
    for j, pv in enumerate(prevs):
        if pv is not None:
            prevs[j] = as_points(pv, name="previous_points", min_points=1)
            if prevs[j].shape != pts[j].shape:
                raise ValueError(f"previous_points[{j}] must have shape {pts[j].shape}; "
                                 f"got {prevs[j].shape}")
    return pts, prevs, closed


def _flow_pyramids(pyr0, pyr1, pts, prevs, closed, *, win_size, fb_threshold, max_iter, eps,
                   stride):
    """:func:`predict_optical_flow_many` on prebuilt pyramids (see :func:`_pyramid`).

    ``pts``, ``prevs`` and ``closed`` are checked lists, one entry per contour.
    The tracker calls this directly, reusing each frame's pyramid for the next frame.
    """
    # which points go through Lucas-Kanade
    picks = []
    for p, cl in zip(pts, closed, strict=True):
        n = len(p)
        if stride > 1 and n > 2:
            idx = np.arange(0, n, stride)
            if not cl and idx[-1] != n - 1:
                idx = np.append(idx, n - 1)
        else:
            idx = np.arange(n)
        picks.append(idx)
    sizes = [len(i) for i in picks]
    starts = np.concatenate([[0], np.cumsum(sizes)])
    p_all = np.concatenate([p[i] for p, i in zip(pts, picks, strict=True)])
    h, w = pyr0[0].shape
    # the kernel puts pixel centres at integer coordinates: shift by half a pixel.
    p_lk = np.ascontiguousarray(p_all - 0.5)
    q_lk, r_lk = np.empty_like(p_lk), np.empty_like(p_lk)
    st1, st2 = np.empty(len(p_lk), np.bool_), np.empty(len(p_lk), np.bool_)
    _lk_points(pyr0, pyr1, p_lk, int(win_size), int(max_iter), float(eps), _MIN_EIG, q_lk, st1)
    _lk_points(pyr1, pyr0, q_lk, int(win_size), int(max_iter), float(eps), _MIN_EIG, r_lk, st2)
    q_all = q_lk + 0.5
    fb = np.linalg.norm(r_lk - p_lk, axis=1)
    inside = (q_all[:, 0] >= 0) & (q_all[:, 0] <= w) & (q_all[:, 1] >= 0) & (q_all[:, 1] <= h)
    good_all = st1 & st2 & (fb <= fb_threshold) & inside
    good_all &= np.isfinite(q_all).all(axis=1)
    out_q, out_lost = [], []
    for j, (p, idx) in enumerate(zip(pts, picks, strict=True)):
        sl = slice(starts[j], starts[j + 1])
        q, good, p_sub = q_all[sl].copy(), good_all[sl], p[idx]
        lost_sub = ~good
        if lost_sub.any():
            if prevs[j] is not None:
                q[lost_sub] = 2.0 * p_sub[lost_sub] - prevs[j][idx][lost_sub]
            elif good.any():
                q[lost_sub] = p_sub[lost_sub] + np.median(q[good] - p_sub[good], axis=0)
            else:
                q[lost_sub] = p_sub[lost_sub]
        n = len(p)
        lost = np.zeros(n, dtype=bool)
        lost[idx] = lost_sub
        if len(idx) < n:  # carry the skipped points along with their flowed neighbours
            q_full = np.empty_like(p)
            _carry_points(p, idx, q, closed[j], q_full)
            q = q_full
        out_q.append(q)
        out_lost.append(lost)
    return out_q, out_lost

