"""Keypoints as first-class tracks: one point over a clip with an appearance model.

A :class:`KeypointTrack` is one landmark (a hoof, the poll, the eye) over a
whole clip: ``(n_frames, 2)`` pixels with a :class:`~fauna_nb.contours.FrameStatus`
per frame and per-frame quality. It follows the same rules as a
:class:`~fauna_nb.contours.ContourTrack`: ``USER`` frames are never
overwritten, every edit and every tracking run is one undo step.

:func:`track_keypoints` follows keypoints from frame to frame as marker
trackers do (Kinovea, Tracker):

1. **Flow.** Pyramidal Lucas-Kanade (``cv2.calcOpticalFlowPyrLK``) from the
   previous frame, started at the previous position, then backward from the
   result: the forward-backward distance is the point's flow error.
2. **Appearance.** The normalised cross-correlation (NCC) of a square patch
   around the new position with two templates: the patch at the last ``USER``
   frame (what the user pointed at) and the patch in the previous frame (what
   it looks like now).
3. **Re-detection.** When the flow failed, its forward-backward error is above
   ``fb_threshold`` or its NCC is below ``min_ncc``, the previous patch is
   searched for (``cv2.matchTemplate``) within ``search`` pixels around the
   flow's answer and the previous position; the best match wins if it
   correlates better.

Each written frame gets a ``confidence`` in [0, 1]:
``max(ncc, 0) * exp(-fb_error / fb_threshold)`` (a re-detected point, which
has no flow, uses its NCC alone, times 0.9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
import pandas as pd

from .contour import _as_xy
from .contour_track import (
    FrameStatus,
    _check_color,
    _check_max_undo,
    _check_name,
    _check_positive_int,
    _check_state_meta,
    _check_status,
    _FrameTrack,
    _track_list,
)
from .propagate import to_grey_uint8

__all__ = ["KEYPOINT_FLOW", "KeypointResult", "KeypointTrack", "track_keypoints"]

_STATE_FORMAT = "fauna_nb.KeypointTrack"
_STATE_VERSION = 1

#: default settings of :func:`track_keypoints`
KEYPOINT_FLOW = {"win_size": 31, "max_level": 4, "fb_threshold": 2.0, "patch": 21,
                 "search": 40, "min_ncc": 0.7, "prior": "dis", "refine": False,
                 "max_refine": 2.0, "redetect": False, "redetect_margin": 0.15}

_PRIORS = ("dis", "none")


class KeypointTrack(_FrameTrack):
    """One keypoint over a clip: ``(n_frames, 2)`` pixels with status and quality.

    Parameters
    ----------
    name : str
        Unique name within a project (e.g. ``"LF_fetlock"``).
    n_frames : int
        Number of frames of the clip.
    color : str
        Display colour ``'#rrggbb'``.
    max_undo : int
        Number of edits kept for :meth:`undo`.

    Attributes
    ----------
    points : numpy.ndarray, shape (n_frames, 2), float64
        Pixels ``(x, y)``; NaN where absent.
    status : numpy.ndarray, shape (n_frames,), int8
        :class:`FrameStatus` code per frame.
    confidence : numpy.ndarray, shape (n_frames,), float64
        Tracking confidence in [0, 1] (1 for ``USER`` frames, NaN where absent).
    fb_error : numpy.ndarray, shape (n_frames,), float64
        Forward-backward flow error, pixels (NaN where not tracked by flow).
    ncc : numpy.ndarray, shape (n_frames,), float64
        Appearance match (NCC with the templates) in [-1, 1] (NaN where unknown).
    """

    def __init__(self, name: str, n_frames: int, *, color: str = "#ffff00",
                 max_undo: int = 100):
        self.name = _check_name(name)
        self.color = _check_color(color)
        n = _check_positive_int(n_frames, "n_frames")
        max_undo = _check_max_undo(max_undo)
        self.points = np.full((n, 2), np.nan)
        self.status = np.zeros(n, dtype=np.int8)
        self.confidence = np.full(n, np.nan)
        self.fb_error = np.full(n, np.nan)
        self.ncc = np.full(n, np.nan)
        self.max_undo = int(max_undo)
        self._undo: list = []
        self.revision = 0

    @classmethod
    def from_points(cls, name: str, n_frames: int, frame: int, xy, **kwargs) -> KeypointTrack:
        """A new keypoint placed by the user at ``xy`` in ``frame``."""
        tr = cls(name, n_frames, **kwargs)
        tr.set_frame(frame, xy)
        tr._undo.clear()
        return tr

    @classmethod
    def from_array(cls, name: str, points, *, status=FrameStatus.USER, **kwargs
                   ) -> KeypointTrack:
        """A keypoint from an ``(n_frames, 2)`` array (NaN rows absent), e.g. a DLC file.

        Finite rows get ``status`` (``USER`` by default: labels are the user's).
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (n_frames, 2); got {pts.shape}")
        status = _check_status(status)
        tr = cls(name, len(pts), **kwargs)
        ok = np.isfinite(pts).all(axis=1)
        tr.points[ok] = pts[ok]
        tr.status[ok] = status
        tr.confidence[ok] = 1.0
        return tr

    # ------------------------------------------------------------ queries
    def __repr__(self) -> str:
        return (f"KeypointTrack({self.name!r}, n_frames={self.n_frames}, "
                f"user_frames={self.user_frames().tolist()[:10]})")

    # ------------------------------------------------------------ undo
    def _arrays(self):
        return (self.points, self.status, self.confidence, self.fb_error, self.ncc)

    def _push(self, label: str, frames=None) -> None:
        if frames is None:
            saved = tuple(a.copy() for a in self._arrays())
        else:
            fr = np.atleast_1d(np.asarray(frames, dtype=int))
            saved = (fr, tuple(a[fr].copy() for a in self._arrays()))
        self._undo.append((label, frames is not None, saved))
        while len(self._undo) > self.max_undo:
            self._undo.pop(0)

    def undo(self) -> str | None:
        """Revert the last edit or tracking run; returns its label (None if nothing)."""
        if not self._undo:
            return None
        label, partial, saved = self._undo.pop()
        if partial:
            fr, vals = saved
            for a, v in zip(self._arrays(), vals, strict=True):
                a[fr] = v
        else:
            (self.points, self.status, self.confidence, self.fb_error, self.ncc) = saved
        self.revision += 1
        return label

    @property
    def can_undo(self) -> bool:
        """True if :meth:`undo` would revert something."""
        return bool(self._undo)

    # ------------------------------------------------------------ edits
    def set_frame(self, frame: int, xy, status: FrameStatus = FrameStatus.USER) -> None:
        """Place the keypoint at ``xy`` (pixels) in ``frame``; ``USER`` by default."""
        f = self._frame_index(frame)
        xy = _as_xy(xy)
        status = _check_status(status)
        if status == FrameStatus.ABSENT:
            raise ValueError("set_frame cannot set ABSENT; use clear_frame(frame)")
        self._push("set_frame", f)
        self.points[f] = xy
        self.status[f] = status
        self.confidence[f] = 1.0 if status == FrameStatus.USER else np.nan
        self.fb_error[f] = np.nan
        self.ncc[f] = np.nan
        self.revision += 1

    def move_point(self, frame: int, xy) -> None:
        """Move the keypoint in ``frame`` to ``xy``; the frame becomes ``USER``."""
        self.set_frame(frame, xy, FrameStatus.USER)

    def clear_frame(self, frame: int) -> None:
        """Remove the keypoint from ``frame`` (``ABSENT``)."""
        f = self._frame_index(frame)
        self._push("clear_frame", f)
        self.points[f] = np.nan
        self.status[f] = FrameStatus.ABSENT
        self.confidence[f] = self.fb_error[f] = self.ncc[f] = np.nan
        self.revision += 1

    def _write_frames(self, frames, points, status, label: str, *, confidence=None,
                      fb_error=None, ncc=None) -> None:
        """Write several frames with one undo step (used by the trackers)."""
        fr = np.asarray(frames, dtype=int)
        self._push(label)
        self.points[fr] = points
        self.status[fr] = status
        for arr, v in ((self.confidence, confidence), (self.fb_error, fb_error),
                       (self.ncc, ncc)):
            arr[fr] = np.nan if v is None else v
        self.revision += 1

    def copy(self) -> KeypointTrack:
        """Independent copy (without undo history)."""
        meta, arrays = self.to_state()
        return KeypointTrack.from_state(meta, arrays)

    # ------------------------------------------------------------ files
    def to_state(self) -> tuple[dict, dict]:
        """``(meta, arrays)`` for project files (JSON-safe meta; copies of the arrays)."""
        meta = {"format": _STATE_FORMAT, "version": _STATE_VERSION, "name": self.name,
                "color": self.color, "n_frames": self.n_frames,
                "status_names": {str(int(s)): s.name for s in FrameStatus}}
        arrays = {"points": self.points.copy(), "status": self.status.copy(),
                  "confidence": self.confidence.copy(), "fb_error": self.fb_error.copy(),
                  "ncc": self.ncc.copy()}
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: dict) -> KeypointTrack:
        """Rebuild a track from :meth:`to_state` output."""
        _check_state_meta(meta, _STATE_FORMAT, _STATE_VERSION, "KeypointTrack")
        n = int(meta["n_frames"])
        tr = cls(meta["name"], n, color=meta["color"])
        pts = np.asarray(arrays["points"], dtype=np.float64)
        st = np.asarray(arrays["status"])
        if pts.shape != (n, 2) or st.shape != (n,):
            raise ValueError(f"points must have shape ({n}, 2) and status ({n},); got {pts.shape}, "
                             f"{st.shape}")
        if not np.isin(st, [int(s) for s in FrameStatus]).all():
            raise ValueError("status contains unknown codes")
        tr.points, tr.status = pts.copy(), st.astype(np.int8)
        for key in ("confidence", "fb_error", "ncc"):
            if key in arrays:
                a = np.asarray(arrays[key], dtype=np.float64)
                if a.shape != (n,):
                    raise ValueError(f"{key} must have shape ({n},); got {a.shape}")
                setattr(tr, key, a.copy())
        return tr


# ---------------------------------------------------------------------- tracking
@dataclass(eq=False)
class KeypointResult:
    """What :func:`track_keypoints` did.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per (frame, keypoint) written: ``frame``, ``keypoint``,
        ``fb_error`` (px, NaN when re-detected), ``ncc``, ``redetected``,
        ``confidence``.
    frames : list of int
        Frames processed, in walk order.
    """

    table: pd.DataFrame
    frames: list


def _check_options(o: dict) -> dict:
    unknown = set(o) - set(KEYPOINT_FLOW)
    if unknown:
        raise ValueError(f"unknown keypoint option(s) {sorted(unknown)}; "
                         f"known: {sorted(KEYPOINT_FLOW)}")
    out = dict(KEYPOINT_FLOW, **o)
    for k in ("win_size", "max_level", "patch", "search"):
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, Integral) or v < (0 if k == "max_level"
                                                                       else 3):
            raise ValueError(f"{k} must be an integer >= 3 (max_level >= 0); got {v!r}")
    if out["prior"] not in _PRIORS:
        raise ValueError(f"prior must be one of {_PRIORS}; got {out['prior']!r}")
    for k in ("redetect", "refine"):
        if not isinstance(out[k], bool):
            raise TypeError(f"{k} must be a bool; got {out[k]!r}")
    for k in ("fb_threshold", "min_ncc", "max_refine", "redetect_margin"):
        if not isinstance(out[k], Real) or not math.isfinite(out[k]):
            raise ValueError(f"{k} must be a finite number; got {out[k]!r}")
    return out


def _patch(img: np.ndarray, xy, half: int) -> np.ndarray | None:
    """Square ``(2 half + 1)`` float32 patch centred at ``xy`` (sub-pixel), None off-image."""
    import cv2

    x, y = float(xy[0]) - 0.5, float(xy[1]) - 0.5  # pixel-centre coordinates
    h, w = img.shape
    if not (half <= x < w - half - 1 and half <= y < h - half - 1):
        return None
    size = 2 * half + 1
    return cv2.getRectSubPix(img, (size, size), (x, y)).astype(np.float32)


def _ncc(a, b) -> float:
    if a is None or b is None:
        return float("nan")
    a = a - a.mean()
    b = b - b.mean()
    d = math.sqrt(float((a * a).sum()) * float((b * b).sum()))
    return float((a * b).sum() / d) if d > 1e-9 else 0.0


def _search(img: np.ndarray, template: np.ndarray, centres, radius: int):
    """Best NCC match of ``template`` within ``radius`` px of any of ``centres``.

    Returns ``(xy, score)`` with sub-pixel refinement of the peak, or ``(None, -1)``.
    """
    import cv2

    half = template.shape[0] // 2
    h, w = img.shape
    best, best_xy = -1.0, None
    for c in centres:
        if c is None or not np.isfinite(c).all():
            continue
        cx, cy = int(round(c[0] - 0.5)), int(round(c[1] - 0.5))
        x0, y0 = max(cx - radius - half, 0), max(cy - radius - half, 0)
        x1, y1 = min(cx + radius + half + 1, w), min(cy + radius + half + 1, h)
        if x1 - x0 <= template.shape[1] or y1 - y0 <= template.shape[0]:
            continue
        res = cv2.matchTemplate(img[y0:y1, x0:x1].astype(np.float32), template,
                                cv2.TM_CCOEFF_NORMED)
        _, score, _, loc = cv2.minMaxLoc(res)
        if score > best:
            px, py = loc
            dx = dy = 0.0
            if 0 < px < res.shape[1] - 1:  # parabolic sub-pixel peak
                a, b, cc = res[py, px - 1], res[py, px], res[py, px + 1]
                den = a - 2 * b + cc
                dx = 0.5 * (a - cc) / den if den < 0 else 0.0
            if 0 < py < res.shape[0] - 1:
                a, b, cc = res[py - 1, px], res[py, px], res[py + 1, px]
                den = a - 2 * b + cc
                dy = 0.5 * (a - cc) / den if den < 0 else 0.0
            best = float(score)
            best_xy = np.array([x0 + px + dx + half + 0.5, y0 + py + dy + half + 0.5])
    return best_xy, best


def _flow_at(flow: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Dense ``flow (h, w, 2)`` sampled bilinearly at pixel-centre coordinates ``q (m, 2)``."""
    import cv2

    qx = q[:, 0].reshape(1, -1).astype(np.float32)
    qy = q[:, 1].reshape(1, -1).astype(np.float32)
    return np.column_stack([cv2.remap(flow[..., c], qx, qy, cv2.INTER_LINEAR,
                                      borderMode=cv2.BORDER_REPLICATE).ravel() for c in (0, 1)])


def _dis_prior(g0, g1, pts, margin: int = 160, *, backward: bool = False):
    """Where dense DIS optical flow (OpenCV, medium preset) moves ``pts`` from g0 to g1.

    Computed on the bounding box of the points grown by ``margin`` px only.
    DIS finds large displacements (a galloping leg moves tens of pixels between
    pictures) where a sparse pyramid does not; LK then refines from there.

    With ``backward=True`` also the flow from g1 back to g0 is computed and
    ``(moved, fb)`` is returned: ``fb (m,)`` is the distance (px) between a
    point and where the backward flow takes its moved position (the dense
    forward-backward error; NaN for absent points). A large ``fb`` marks a
    step the flow got wrong (an occlusion, a fast thin leg over texture).
    """
    import cv2

    h, w = g0.shape
    ok = np.isfinite(pts).all(axis=1)
    out = pts.copy()
    fb = np.full(len(pts), np.nan)
    if ok.any():
        lo = np.floor(pts[ok].min(axis=0)).astype(int) - margin
        hi = np.ceil(pts[ok].max(axis=0)).astype(int) + margin
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], w), min(hi[1], h)
        if x1 - x0 >= 16 and y1 - y0 >= 16:
            dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
            a = np.ascontiguousarray(g0[y0:y1, x0:x1])
            b = np.ascontiguousarray(g1[y0:y1, x0:x1])
            q = pts[ok] - 0.5 - [x0, y0]
            moved = q + _flow_at(dis.calc(a, b, None), q)
            out[ok] = moved + 0.5 + [x0, y0]
            if backward:
                back = moved + _flow_at(dis.calc(b, a, None), moved)
                fb[ok] = np.linalg.norm(back - q, axis=1)
    return (out, fb) if backward else out


def _grey(video, f, cache):
    g = cache.get(f)
    if g is None:
        g = to_grey_uint8(np.asarray(video[f]))
        cache.clear() if len(cache) > 4 else None
        cache[f] = g
    return g


def track_keypoints(video, keypoints, frames, *, write: bool = True, progress: bool = False,
                    **options) -> KeypointResult:
    """Track keypoints along consecutive ``frames`` of ``video``.

    Parameters
    ----------
    video : sequence of frames
        ``video[i]`` RGB ``(h, w, 3)`` or grey ``(h, w)`` uint8.
    keypoints : KeypointTrack or sequence of KeypointTrack
        Each must exist at ``frames[0]``; changed in place (one undo step each)
        unless ``write=False``.
    frames : range or sequence of int
        Consecutive frames, ascending (forward) or descending (backward); the
        first is the starting point. ``USER`` frames met on the way are kept
        and tracking continues from them.
    write : bool
        Write into the tracks; with False the tracks are left alone and the
        result's table holds the positions (columns ``x``, ``y``).
    progress : bool
        Show a ``tqdm.auto`` progress bar.
    **options
        Override :data:`KEYPOINT_FLOW` entries: ``win_size`` (LK window, px),
        ``max_level`` (pyramid levels), ``fb_threshold`` (px), ``patch``
        (template size, px, odd), ``search`` (re-detection radius, px),
        ``min_ncc``.

    Returns
    -------
    KeypointResult
        Its table also has ``x`` and ``y`` (the written positions).
    """
    import cv2
    from tqdm.auto import tqdm

    o = _check_options(options)
    kps = _track_list(keypoints, KeypointTrack, "keypoint", len(video))
    order = [int(f) for f in frames]
    if not order:
        raise ValueError("frames is empty")
    steps = np.diff(order)
    if len(order) > 1 and not ((steps == 1).all() or (steps == -1).all()):
        raise ValueError("frames must be consecutive, ascending or descending")
    f0 = order[0]
    for k in kps:
        if not k.has_frame(f0):
            raise ValueError(f"keypoint {k.name!r} is absent in frame {f0}, the first frame")
    half = o["patch"] // 2
    win = (o["win_size"], o["win_size"])
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
    n = len(kps)
    cur = np.array([k.points[f0] for k in kps])
    cache: dict = {}
    g_prev = _grey(video, f0, cache)
    ref_f = [f0] * n
    ref_t = [_patch(g_prev, cur[i], half) for i in range(n)]
    out = {i: ([], [], [], [], []) for i in range(n)}  # frames, xy, conf, fb, ncc
    rows = []
    for f in tqdm(order[1:], disable=not progress, desc="keypoints", leave=False):
        g = _grey(video, f, cache)
        p0 = cur.astype(np.float32).reshape(-1, 1, 2) - 0.5
        guess = p0.copy()
        dense = o["prior"] == "dis"
        if dense:
            if o["refine"]:
                moved, fb_dense = _dis_prior(g_prev, g, cur), None
            else:
                moved, fb_dense = _dis_prior(g_prev, g, cur, backward=True)
            guess = (moved - 0.5).astype(np.float32).reshape(-1, 1, 2)
        if dense and not o["refine"]:
            # the dense flow's answer, checked by the dense flow backward
            p1 = guess
            fb = np.nan_to_num(fb_dense, nan=np.inf)
            ok = np.isfinite(fb)
        else:
            p1, st1, _ = cv2.calcOpticalFlowPyrLK(g_prev, g, p0, guess.copy(), winSize=win,
                                                  maxLevel=o["max_level"], criteria=crit,
                                                  flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
            p2, st2, _ = cv2.calcOpticalFlowPyrLK(g, g_prev, p1, p0.copy(), winSize=win,
                                                  maxLevel=o["max_level"], criteria=crit,
                                                  flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
            fb = np.linalg.norm((p2 - p0).reshape(-1, 2), axis=1)
            ok = (st1.ravel() == 1) & (st2.ravel() == 1)
        new = p1.reshape(-1, 2).astype(np.float64) + 0.5
        if o["prior"] == "dis" and o["refine"]:
            # LK only polishes the dense flow's answer: a refinement that wanders
            # off it (onto the background, another leg) is not taken
            g_xy = guess.reshape(-1, 2).astype(np.float64) + 0.5
            far = ~(np.linalg.norm(new - g_xy, axis=1) <= o["max_refine"])
            new[far] = g_xy[far]
            if far.any():
                p_back, st_b, _ = cv2.calcOpticalFlowPyrLK(
                    g, g_prev, (new - 0.5).astype(np.float32).reshape(-1, 1, 2), p0.copy(),
                    winSize=win, maxLevel=o["max_level"], criteria=crit,
                    flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
                fb = np.linalg.norm((p_back - p0).reshape(-1, 2), axis=1)
                ok = (st_b.ravel() == 1)
        for i, k in enumerate(kps):
            if k.status[f] == FrameStatus.USER:  # the user's frame: continue from it
                cur[i] = k.points[f]
                ref_f[i], ref_t[i] = f, _patch(g, cur[i], half)
                continue
            prev_t = _patch(g_prev, cur[i], half)
            cand = new[i] if ok[i] and np.isfinite(new[i]).all() else None
            fb_i = float(fb[i]) if cand is not None else float("nan")
            score = float("nan")
            if cand is not None:
                here = _patch(g, cand, half)
                score = np.nanmax([_ncc(here, prev_t), _ncc(here, ref_t[i])]) \
                    if here is not None else float("nan")
            redetected = False
            if o["prior"] == "dis" and cand is None:
                cand = guess[i, 0].astype(np.float64) + 0.5  # the dense flow's answer
                fb_i = 10.0 * o["fb_threshold"]
            if o["redetect"] and (cand is None or not fb_i <= o["fb_threshold"]
                                  or not score >= o["min_ncc"]):
                best_xy, best = (None, -1.0) if prev_t is None else _search(
                    g, prev_t, [cand, cur[i]], o["search"])
                if best_xy is not None and (not np.isfinite(score)
                                            or best > score + o["redetect_margin"]):
                    cand, score, redetected = best_xy, best, True
            if cand is None:
                cand = cur[i].copy()  # nothing better: stay, with zero confidence
                score = 0.0
            if redetected:
                conf = 0.9 * max(score, 0.0)
                fb_i = float("nan")
            else:
                conf = max(float(np.nan_to_num(score)), 0.0) * math.exp(
                    -np.nan_to_num(fb_i, nan=10 * o["fb_threshold"]) / o["fb_threshold"])
            cur[i] = cand
            fr, xy, cf, fbs, nc = out[i]
            fr.append(f)
            xy.append(cand.copy())
            cf.append(min(max(conf, 0.0), 1.0))
            fbs.append(fb_i)
            nc.append(score)
            rows.append((f, k.name, fb_i, score, redetected, cf[-1], cand[0], cand[1]))
        g_prev = g
    if write:
        for i, k in enumerate(kps):
            fr, xy, cf, fbs, nc = out[i]
            if fr:
                k._write_frames(fr, np.array(xy), FrameStatus.TRACKED, "track",
                                confidence=cf, fb_error=fbs, ncc=nc)
    table = pd.DataFrame(rows, columns=["frame", "keypoint", "fb_error", "ncc", "redetected",
                                        "confidence", "x", "y"])
    return KeypointResult(table, order)
