"""Track contours through a clip: predict each frame, then relax on its edge image.

For every frame of the walk the tracker predicts each contour from the frame
before it (optical flow, copy or constant-velocity extrapolation), computes the
frame's force field once (edge-image gradient, on the region around all
contours), relaxes all contours in one compiled call and writes them with
status ``TRACKED``.

Rules that keep the user's work safe:

* ``USER`` frames are never overwritten. Meeting one during the walk, the
  tracker continues *from* it (it becomes the new source and rest shape).
* Only frames in the requested range are written (plus, when the range starts
  on a frame where a contour is absent, the gap back to that contour's last
  user frame, which the walk has to cross).
* Each call is one undo step per track (``track.undo()`` reverts it).

With optical flow, occluded points are not flowed (the flow there belongs to
the occluder): they move by the median displacement of the contour's visible
points.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np
import pandas as pd

from ._kernels import _any_self_crossing, _bilinear_mean
from .contour_track import ContourTrack, FrameStatus, _track_list
from .forces import Forces, prepare_field, rest_shape, sample_hue
from .propagate import (
    TRACKER_FLOW,
    _check_contours,
    _check_flow_options,
    _flow_pyramids,
    _pyramid,
    to_grey_uint8,
)
from .quality import contour_confidence
from .relaxation import _check_pos, relax_many

__all__ = ["TrackResult", "Tracker", "track"]

_PREDICT = ("flow", "copy", "extrapolate", "dense")


@dataclass(eq=False)
class TrackResult:
    """What a tracking run did.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per (frame, contour) written, in walk order, with columns
        ``frame``, ``contour`` (track name), ``iterations``, ``residual``
        (summed force magnitude at the end), ``converged``, ``lost_points``
        (optical-flow points that used the fallback) and ``seconds`` (wall time
        of the whole frame, shared by its contours).
    stopped : bool
        True if ``should_stop`` ended the run early.
    frames : list of int
        Frames processed, in walk order.
    """

    table: pd.DataFrame
    stopped: bool = False
    frames: list = field(default_factory=list)

    def __repr__(self) -> str:
        t = self.table
        if t.empty:
            return f"TrackResult(no frames, stopped={self.stopped})"
        return (f"TrackResult({len(self.frames)} frames, {t['contour'].nunique()} contours, "
                f"median iterations {t['iterations'].median():.0f}, "
                f"max residual {t['residual'].max():.3g}, stopped={self.stopped})")


def _check_int(name, v, lo=0):
    if isinstance(v, bool) or not isinstance(v, Integral) or v < lo:
        raise ValueError(f"{name} must be an integer >= {lo}; got {v!r}")
    return int(v)


def _frame_sequence(source, name):
    if not (hasattr(source, "__getitem__") and hasattr(source, "__len__")):
        raise TypeError(f"{name} must support len() and [i] (a video, ProcessedVideo or "
                        f"array of frames); got {type(source).__name__}")
    return source


class _Applied:
    """Sequence view applying ``pipeline.apply`` to each frame on access."""

    def __init__(self, pipeline, video):
        self._p, self._v = pipeline, video

    def __len__(self):
        return len(self._v)

    def __getitem__(self, i):
        return self._p.apply(self._v[i])


def _processed(pipeline, video, name):
    if hasattr(pipeline, "on"):
        return pipeline.on(video)
    if hasattr(pipeline, "apply"):
        return _Applied(pipeline, video)
    raise TypeError(f"{name} must be a Pipeline (with .on(video) or .apply(frame)); "
                    f"got {type(pipeline).__name__}")


class Tracker:
    """Tracks :class:`ContourTrack` objects through a video.

    Parameters
    ----------
    video : sequence of frames or None
        ``len(video)`` frames, ``video[i]`` RGB ``uint8`` ``(h, w, 3)`` or
        greyscale ``(h, w)``: e.g. :func:`fauna_nb.open_video`. Used for the
        optical-flow prediction and, through ``pipeline``, for the edge images.
        May be None when ``edges`` is given (flow then runs on the edge images).
    pipeline : Pipeline, optional
        Preprocessing producing the edge image; default
        ``fauna_nb.image.edge_pipeline()``. Ignored when ``edges`` is given.
    edges : sequence of (h, w) float images, optional
        Precomputed edge images (e.g. a ProcessedVideo, or an array).
    hue : sequence of (h, w) images in [0, 1), or a Pipeline, optional
        Hue images for the hue force; default ``fauna_nb.image.hue_pipeline()``
        when ``forces.hue != 0``.
    forces : Forces, optional
        Force weights and modes; default ``Forces()``.
    predict : {"flow", "copy", "extrapolate", "dense"} or callable
        How each frame is predicted from the previous one (see module notes).
        ``"dense"``: OpenCV's dense DIS optical flow (medium preset) on the
        region around the contours, which follows large motions (a galloping
        leg moves tens of pixels between pictures) that the sparse pyramid
        loses; slower (about 0.1-0.3 s per frame).
        A callable ``predict(frame, direction, names, previous)`` gets the
        frame to predict, +1/-1, the contours' names and their ``(n_i, 2)``
        points in the previous frame of the walk, and returns the predictions
        (a list of ``(n_i, 2)`` arrays): e.g. the pulled model's pose
        extrapolated in time (``Project.track(predict="model")``).
    sigma : float
        Smoothing of the edge image before its gradient, pixels.
    max_iter, tol, step, max_step
        Relaxation settings (see :func:`~fauna_nb.contours.relax_many`).
    roi_margin : int
        The force field is computed on the bounding box of the predicted
        contours grown by this many pixels; image forces vanish beyond it.
    flow : dict, optional
        Keyword arguments for :func:`~fauna_nb.contours.propagate.predict_optical_flow`
        (``win_size``, ``max_level``, ``fb_threshold``, ``max_iter``, ``eps``, ``stride``)
        overriding :data:`~fauna_nb.contours.propagate.TRACKER_FLOW` entry by entry,
        e.g. ``flow=FAST_FLOW`` or ``flow={"stride": 1, "win_size": 21}``. The flow runs
        on the greyscale of the region around the contours only (their bounding
        box grown by the reach of the pyramid, ``win_size / 2 * 2**max_level +
        win_size`` px, plus 32 px slack).
    threads : int or None
        Threads numba (relaxation) and OpenCV (optical flow, filtering) may use
        while tracking; the previous settings are restored afterwards. Default
        1: the per-frame work is a few milliseconds, and with 2 CPUs shared with
        other work, two thread pools that wait for each other made frames 1.5-3x
        slower (median) than one thread. None leaves both libraries' settings alone.
    progress : bool
        Show a ``tqdm.auto`` progress bar.
    should_stop : callable, optional
        Called before each frame; returning True ends the run (work so far is kept).
    untangle : bool
        Never write a self-crossing contour: a relaxed contour that crosses
        itself is replaced by its prediction, or when that crosses too, by the
        previous frame's contour moved by the prediction's median displacement
        (the row's ``untangled`` column says so).
    """

    def __init__(self, video, *, pipeline=None, edges=None, hue=None,
                 forces: Forces | None = None, predict: str = "flow", sigma: float = 1.5,
                 max_iter: int = 200, tol: float = 0.05, step: float = 1.0,
                 max_step: float = 1.0, roi_margin: int = 32, flow: dict | None = None,
                 threads: int | None = 1, progress: bool = True,
                 should_stop: Callable[[], bool] | None = None, untangle: bool = True):
        self.forces = Forces() if forces is None else forces
        if not isinstance(self.forces, Forces):
            raise TypeError(f"forces must be a Forces; got {type(self.forces).__name__}")
        if not callable(predict) and predict not in _PREDICT:
            raise ValueError(f"predict must be one of {_PREDICT} or a callable; got {predict!r}")
        self.predict = predict
        if video is None and edges is None:
            raise ValueError("give a video, or precomputed edges")
        self.video = None if video is None else _frame_sequence(video, "video")
        if edges is not None:
            self.edges = _frame_sequence(edges, "edges")
        else:
            if pipeline is None:
                from fauna_nb.image import edge_pipeline

                pipeline = edge_pipeline()
            self.edges = _processed(pipeline, self.video, "pipeline")
        if self.video is not None and len(self.edges) != len(self.video):
            raise ValueError(f"edges has {len(self.edges)} frames; video has {len(self.video)}")
        self.hue = None
        if self.forces.hue != 0:
            if hue is None:
                if self.video is None:
                    raise ValueError("forces.hue != 0 needs hue images or a video")
                from fauna_nb.image import hue_pipeline

                hue = hue_pipeline()
            if hasattr(hue, "on") or hasattr(hue, "apply"):
                if self.video is None:
                    raise ValueError("a hue pipeline needs a video")
                hue = _processed(hue, self.video, "hue")
            self.hue = _frame_sequence(hue, "hue")
            if len(self.hue) != len(self.edges):
                raise ValueError(f"hue has {len(self.hue)} frames; edges has {len(self.edges)}")
        self.sigma = _check_pos("sigma", sigma, allow_zero=True)
        self.max_iter = _check_int("max_iter", max_iter)
        self.tol = _check_pos("tol", tol, allow_zero=True)
        self.step = _check_pos("step", step)
        self.max_step = _check_pos("max_step", max_step)
        self.roi_margin = _check_int("roi_margin", roi_margin)
        flow = dict(flow or {})
        bad = set(flow) - {"win_size", "max_level", "fb_threshold", "max_iter", "eps",
                           "stride"}
        if bad:
            raise ValueError(f"unknown flow options {sorted(bad)}")
        self.flow = {"fb_threshold": 1.0, **TRACKER_FLOW, **flow}
        _check_flow_options(**self.flow)
        self.threads = None if threads is None else _check_int("threads", threads, lo=1)
        self.progress = bool(progress)
        self.untangle = bool(untangle)
        if should_stop is not None and not callable(should_stop):
            raise TypeError("should_stop must be callable (returning bool) or None")
        self.should_stop = should_stop

    @property
    def n_frames(self) -> int:
        """Number of frames of the clip."""
        return len(self.edges)

    # ------------------------------------------------------------------ helpers
    def _frame(self, f: int) -> np.ndarray:
        """Frame ``f`` of the images the optical flow runs on."""
        return np.asarray(self.video[f] if self.video is not None else self.edges[f])

    def _crop_pyramid(self, image, box) -> tuple:
        """Greyscale pyramid of ``image`` cropped to ``box``."""
        x0, y0, x1, y1 = box
        grey = to_grey_uint8(image[y0:y1, x0:x1])
        return _pyramid(grey, self.flow["max_level"], self.flow["win_size"])

    def _flow_box(self, pts_list, shape, cached):
        """Region the optical flow runs on: ``cached`` if it still holds the contours.

        The bounding box of all points grown by the pyramid's reach (and 32 px
        slack, so the box can be kept for a few frames), its corner aligned to
        ``2**max_level`` pixels so the crop's pyramid levels sample the same
        pixels as the whole frame's.
        """
        h, w = shape
        o = self.flow
        reach = int(math.ceil(o["win_size"] / 2 * 2 ** o["max_level"])) + o["win_size"]
        allp = np.concatenate(pts_list)
        lo = np.floor(allp.min(axis=0)).astype(int) - reach
        hi = np.ceil(allp.max(axis=0)).astype(int) + reach
        if cached is not None:
            x0, y0, x1, y1 = cached
            if (x0 <= max(lo[0], 0) and y0 <= max(lo[1], 0) and x1 >= min(hi[0], w)
                    and y1 >= min(hi[1], h)):
                return cached
        al = 2 ** o["max_level"]
        x0 = min(max(int(lo[0]) - 32, 0), w - 2) // al * al
        y0 = min(max(int(lo[1]) - 32, 0), h - 2) // al * al
        x1, y1 = min(int(hi[0]) + 32, w), min(int(hi[1]) + 32, h)
        return x0, y0, max(x1, x0 + 2), max(y1, y0 + 2)

    @contextlib.contextmanager
    def _thread_limits(self):
        if self.threads is None:
            yield
            return
        import cv2
        import numba

        old_nb, old_cv = numba.get_num_threads(), cv2.getNumThreads()
        numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        cv2.setNumThreads(0 if self.threads == 1 else self.threads)  # 0: no thread pool
        try:
            yield
        finally:
            numba.set_num_threads(old_nb)
            cv2.setNumThreads(old_cv)

    def _field(self, f: int, pts_list):
        """Force field of frame ``f`` around the given contours.

        One patch per contour (its bounding box grown by ``roi_margin``), or a
        single patch on the union box when that is smaller in total area.
        """
        e = np.asarray(self.edges[f])
        h, w = e.shape[:2]
        m = self.roi_margin

        def box(p):
            x0, y0 = np.floor(p.min(axis=0)).astype(int) - m
            x1, y1 = np.ceil(p.max(axis=0)).astype(int) + m
            x0, y0 = min(max(x0, 0), w - 2), min(max(y0, 0), h - 2)
            x1, y1 = max(min(x1, w), x0 + 2), max(min(y1, h), y0 + 2)
            return x0, y0, x1, y1

        boxes = [box(p) for p in pts_list]
        union = box(np.concatenate(pts_list))
        area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in boxes)
        u_area = (union[2] - union[0]) * (union[3] - union[1])
        rois = [union] if len(boxes) == 1 or u_area <= area else boxes
        hue = None if self.hue is None else np.asarray(self.hue[f])
        return prepare_field(e, hue=hue, sigma=self.sigma, rois=rois)

    def _walk(self, frames, direction):
        n = self.n_frames
        if frames is None:
            return None, 1 if direction in (None, "forward") else -1
        if isinstance(frames, Integral) and not isinstance(frames, bool):
            frames = [int(frames)]
        try:
            order = [int(f) for f in frames]
        except (TypeError, ValueError):
            raise TypeError("frames must be a range or sequence of frame indices") from None
        if not order:
            raise ValueError("frames is empty")
        for f in order:
            if not 0 <= f < n:
                raise IndexError(f"frame {f} out of range [0, {n - 1}]")
        steps = np.diff(order)
        if len(order) > 1 and not ((steps == 1).all() or (steps == -1).all()):
            raise ValueError("frames must be consecutive, ascending (forward) or descending "
                             "(backward), e.g. range(10, 60) or range(59, 9, -1)")
        d = 1 if len(order) == 1 else int(steps[0])
        if direction is not None:
            want = {"forward": 1, "backward": -1}.get(direction)
            if want is None:
                raise ValueError(f"direction must be 'forward' or 'backward'; got {direction!r}")
            if len(order) > 1 and want != d:
                raise ValueError(f"direction={direction!r} contradicts the order of frames")
            d = want
        return order, d

    # --------------------------------------------------------------------- run
    def track(self, contours, frames=None, *, direction: str | None = None) -> TrackResult:
        """Track ``contours`` over ``frames``.

        Parameters
        ----------
        contours : ContourTrack or sequence of ContourTrack
            Changed in place (one undo step each).
        frames : range or sequence of int, optional
            Consecutive frames to fill, ascending to track forward, descending
            to track backward. The first frame is the starting point when a
            contour exists there; otherwise the walk starts at the contour's
            last user frame before it. Default: from each contour's last user
            frame to the end of the clip (or the start when backward).
        direction : {"forward", "backward"}, optional
            Needed only for a single frame or ``frames=None``.

        Returns
        -------
        TrackResult
        """
        tracks = _track_list(contours, ContourTrack, "contour", self.n_frames)
        for t in tracks:
            if not t.user_frames().size and not t.present_frames().size:
                raise ValueError(f"contour {t.name!r} has no frames to track from")
        order, d = self._walk(frames, direction)
        seeds = []
        for t in tracks:
            seeds.append(self._seed(t, order, d))
        if order is None:
            last = self.n_frames - 1 if d == 1 else 0
            first = min(seeds) if d == 1 else max(seeds)
            walk = list(range(first + d, last + d, d))
        else:
            first = min(seeds + [order[0]]) if d == 1 else max(seeds + [order[0]])
            walk = list(range(first, order[-1] + d, d))
        return self._run(tracks, seeds, walk, d)

    @staticmethod
    def _seed(t: ContourTrack, order, d) -> int:
        if order is None:
            users = t.user_frames()
            if not users.size:
                raise ValueError(f"contour {t.name!r} has no USER frame to track from")
            return int(users[-1] if d == 1 else users[0])
        f0 = order[0]
        if t.has_frame(f0):
            return f0
        users = t.user_frames()
        users = users[users < f0] if d == 1 else users[users > f0]
        if not users.size:
            raise ValueError(
                f"contour {t.name!r} is absent in frame {f0} and has no USER frame "
                f"{'before' if d == 1 else 'after'} it to track from")
        return int(users[-1] if d == 1 else users[0])

    def _rest_frame(self, t: ContourTrack, seed: int, d: int) -> int:
        users = t.user_frames()
        users = users[users <= seed] if d == 1 else users[users >= seed]
        if not users.size:
            return seed
        return int(users[-1] if d == 1 else users[0])

    def _run(self, tracks, seeds, walk, d) -> TrackResult:
        from tqdm.auto import tqdm

        k = len(tracks)
        work_pts = [t.points.copy() for t in tracks]
        work_occ = [t.occluded.copy() for t in tracks]
        written = [[] for _ in tracks]
        qual = [[] for _ in tracks]
        rests, refs = [None] * k, [None] * k
        for j, t in enumerate(tracks):
            rf = self._rest_frame(t, seeds[j], d)
            rests[j], refs[j] = self._rest_and_hue(t, rf)
        rows = []
        stopped = False
        done = []
        pyr_prev = pyr_prev_f = box = None
        bar = tqdm(walk, desc="tracking", unit="frame", disable=not self.progress, leave=False)
        limits = self._thread_limits()
        limits.__enter__()
        try:
            for f in bar:
                if self.should_stop is not None and self.should_stop():
                    stopped = True
                    break
                t0 = time.perf_counter()
                active, preds, prev2s, lost = [], [], [], []
                for j, t in enumerate(tracks):
                    if (f - seeds[j]) * d <= 0:  # the seed itself, or before it
                        continue
                    if t.status[f] == FrameStatus.USER:  # re-anchor on the user's frame
                        rests[j], refs[j] = self._rest_and_hue(t, f)
                        continue
                    prev = work_pts[j][f - d]
                    prev2 = None
                    f2 = f - 2 * d
                    if 0 <= f2 < self.n_frames and (f2 - seeds[j]) * d >= 0 \
                            and np.isfinite(work_pts[j][f2]).all():
                        prev2 = work_pts[j][f2]
                    active.append(j)
                    if self.predict in ("copy", "dense") or callable(self.predict):
                        preds.append(prev.copy())
                    elif self.predict == "extrapolate":
                        preds.append(prev.copy() if prev2 is None else 2 * prev - prev2)
                    else:
                        preds.append(prev)
                        prev2s.append(prev2)
                    lost.append(0)
                if active and self.predict == "dense":
                    from .keypoints import _dis_prior

                    allp = _dis_prior(to_grey_uint8(self._frame(f - d)),
                                      to_grey_uint8(self._frame(f)), np.concatenate(preds))
                    cuts = np.cumsum([len(p) for p in preds])[:-1]
                    preds = [np.ascontiguousarray(p) for p in np.split(allp, cuts)]
                if active and callable(self.predict):
                    preds = [np.asarray(p, dtype=np.float64) for p in self.predict(
                        f, d, [tracks[j].name for j in active], preds)]
                if active and self.predict == "flow":
                    image = self._frame(f)
                    new_box = self._flow_box(preds, image.shape[:2], box)
                    if pyr_prev_f != f - d or new_box != box:
                        pyr_prev = self._crop_pyramid(self._frame(f - d), new_box)
                    box = new_box
                    pyr_f = self._crop_pyramid(image, box)
                    off = np.array(box[:2], dtype=np.float64)
                    pts, pv, cl = _check_contours(
                        [p - off for p in preds],
                        [None if p2 is None else p2 - off for p2 in prev2s],
                        [tracks[j].closed for j in active])
                    o = self.flow
                    preds, lms = _flow_pyramids(
                        pyr_prev, pyr_f, pts, pv, cl, win_size=o["win_size"],
                        fb_threshold=o["fb_threshold"], max_iter=o["max_iter"], eps=o["eps"],
                        stride=o["stride"])
                    preds = [p + off for p in preds]
                    lost = [int(m.sum()) for m in lms]
                    for m, j in enumerate(active):  # hidden points move with the visible ones
                        occ = work_occ[j][f - d]
                        if occ.any() and not occ.all():
                            prev = work_pts[j][f - d]
                            shift = np.median(preds[m][~occ] - prev[~occ], axis=0)
                            preds[m][occ] = prev[occ] + shift
                    pyr_prev, pyr_prev_f = pyr_f, f  # the next frame's "prev" pyramid
                if active:
                    fld = self._field(f, preds)
                    res = relax_many(
                        [(p, tracks[j].closed) for p, j in zip(preds, active, strict=True)],
                        fld, forces=self.forces, rests=[rests[j] for j in active],
                        occluded=[work_occ[j][f - d] for j in active],
                        ref_hues=None if self.hue is None else [refs[j] for j in active],
                        max_iter=self.max_iter, tol=self.tol, step=self.step,
                        max_step=self.max_step, untangle=False)  # untangled below
                    edge_img = np.asarray(self.edges[f])
                    secs = time.perf_counter() - t0
                    for m, j in enumerate(active):
                        p, untangled = res.points[m], False
                        if self.untangle and _crosses(p, tracks[j].closed):
                            p, untangled = _untangle(p, preds[m], work_pts[j][f - d],
                                                     tracks[j].closed), True
                        work_pts[j][f] = p
                        work_occ[j][f] = work_occ[j][f - d]
                        written[j].append(f)
                        edge = _mean_edge(edge_img, p)
                        qual[j].append((bool(res.converged[m]), int(res.iterations[m]),
                                        float(res.residual[m]), edge))
                        rows.append((f, tracks[j].name, int(res.iterations[m]),
                                     float(res.residual[m]), bool(res.converged[m]),
                                     lost[m], secs, edge, untangled))
                done.append(f)
        finally:
            limits.__exit__(None, None, None)
            bar.close()
            for j, t in enumerate(tracks):
                if written[j]:
                    fr = np.array(written[j])
                    t._write_frames(fr, work_pts[j][fr], FrameStatus.TRACKED, work_occ[j][fr],
                                    "track")
                    conv, its, resid, edge = (np.array(v, dtype=float)
                                              for v in zip(*qual[j], strict=True))
                    t.quality.set(fr, converged=conv, iterations=its, residual=resid,
                                  edge=edge, fb_error=np.nan,
                                  confidence=contour_confidence(conv, edge, np.nan))
        table = pd.DataFrame(rows, columns=["frame", "contour", "iterations", "residual",
                                            "converged", "lost_points", "seconds", "edge",
                                            "untangled"])
        return TrackResult(table, stopped, done)

    def _rest_and_hue(self, t: ContourTrack, f: int):
        pts = t.points[f]
        rest = rest_shape(pts, closed=t.closed)
        ref = None
        if self.hue is not None:
            fld = self._field(f, [pts])
            ref = sample_hue(fld, pts)
            ref = np.where(np.isfinite(ref), ref, 0.0)
        return rest, ref


def _mean_edge(edge, pts) -> float:
    """Mean of the edge image bilinearly sampled at ``pts`` (pixel centres at +0.5)."""
    e = edge if edge.ndim == 2 else edge[..., 0]
    return float(_bilinear_mean(e, np.ascontiguousarray(pts, dtype=np.float64)))


def _crosses(pts, closed) -> bool:
    return bool(_any_self_crossing(np.ascontiguousarray(pts, dtype=np.float64), bool(closed)))


def _untangle(relaxed, predicted, previous, closed) -> np.ndarray:
    """A non-self-crossing replacement for a relaxed contour that crosses itself."""
    if not _crosses(predicted, closed):
        return np.array(predicted, dtype=np.float64)
    shift = np.median(np.asarray(predicted) - previous, axis=0)
    return np.asarray(previous, dtype=np.float64) + shift


def track(video, contours, frames=None, *, pipeline=None, edges=None, hue=None,
          forces: Forces | None = None, predict: str = "flow", direction: str | None = None,
          progress: bool = True, should_stop: Callable[[], bool] | None = None,
          **options) -> TrackResult:
    """Track contours through a video from a notebook cell.

    Parameters
    ----------
    video : VideoSource or sequence of frames
        E.g. ``fauna_nb.open_video(path)``.
    contours : ContourTrack or sequence of ContourTrack
        Each needs a contour (usually drawn by the user) to start from; changed in place.
    frames : range or sequence of int, optional
        Consecutive frames to fill (descending to go backward); see :meth:`Tracker.track`.
    pipeline : Pipeline, optional
        Edge preprocessing; default ``fauna_nb.image.edge_pipeline()``.
    edges, hue, forces, predict, progress, should_stop
        See :class:`Tracker`.
    direction : {"forward", "backward"}, optional
        See :meth:`Tracker.track`.
    **options
        Further :class:`Tracker` settings (``sigma``, ``max_iter``, ``tol``,
        ``step``, ``max_step``, ``roi_margin``, ``flow``, ``threads``).

    Returns
    -------
    TrackResult

    Examples
    --------
    >>> video = fauna_nb.open_video(fauna_nb.data.race_horse_path())  # doctest: +SKIP
    >>> back = fauna_nb.ContourTrack.from_points("back", len(video), 0, points)  # doctest: +SKIP
    >>> fauna_nb.track(video, [back], range(0, 50)).table  # doctest: +SKIP
    """
    tracker = Tracker(video, pipeline=pipeline, edges=edges, hue=hue, forces=forces,
                      predict=predict, progress=progress, should_stop=should_stop, **options)
    return tracker.track(contours, frames, direction=direction)
