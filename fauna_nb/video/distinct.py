"""Repeated frames: find the distinct pictures of a clip.

Clips made from photographs (Muybridge's plates) or converted between frame
rates show one picture for two or three video frames. Tracking, pulling and
tabulating every video frame then gives staircases on a wrong time base. This
module groups consecutive exact and near-duplicate frames.

A frame joins the current group when it differs little from the group's
*first* frame (comparing with the first, not the previous, frame stops a slow
pan from chaining into one long group). The difference is a high percentile of
the absolute difference of the two frames' greyscale, reduced to about
``size`` pixels wide (area averaging removes compression noise): a duplicate
differs by a few grey levels everywhere, a real new picture by tens of grey
levels where the animal moved, even when that is 1 % of the picture
(on the Muybridge clip: at most 5.5 within a repeated picture, at least 168
between two pictures).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

__all__ = ["DistinctFrames", "distinct_frames", "frame_difference"]


def _small_grey(frame, size: int) -> np.ndarray:
    import cv2

    a = np.asarray(frame)
    if a.ndim == 3:
        a = np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2]) if a.shape[2] >= 3 \
            else a[..., 0]
    if a.ndim != 2:
        raise ValueError(f"a frame must be (h, w) or (h, w, 3); got shape {np.shape(frame)}")
    a = np.ascontiguousarray(a, dtype=np.float32)
    h, w = a.shape
    if w > size:
        a = cv2.resize(a, (size, max(1, round(h * size / w))), interpolation=cv2.INTER_AREA)
    return a


def frame_difference(a, b, *, size: int = 240, percentile: float = 99.5) -> float:
    """How different two frames look, in grey levels (0-255).

    Parameters
    ----------
    a, b : numpy.ndarray, shape (h, w, 3) or (h, w)
        Frames (uint8 or float in 0-255).
    size : int
        Width (pixels) the greyscale is reduced to first.
    percentile : float
        Percentile of the absolute difference reported (99.5: a change on
        half a percent of the picture counts).

    Returns
    -------
    float
    """
    ga, gb = _small_grey(a, size), _small_grey(b, size)
    if ga.shape != gb.shape:
        raise ValueError(f"frames differ in size: {np.shape(a)} and {np.shape(b)}")
    return float(np.percentile(np.abs(ga - gb), percentile))


@dataclass(frozen=True, eq=False)
class DistinctFrames:
    """The distinct pictures of a clip.

    Attributes
    ----------
    first : numpy.ndarray, shape (k,), int
        First video frame of each distinct picture, ascending.
    group : numpy.ndarray, shape (n_frames,), int
        Index (0 .. k-1) of the distinct picture each video frame shows.
    difference : numpy.ndarray, shape (n_frames,), float
        Each frame's difference from its group's first frame (grey levels; 0
        for the first frame of a group).
    threshold : float
        The threshold used.
    fps : float
        Frame rate of the video (frames per second).
    """

    first: np.ndarray
    group: np.ndarray
    difference: np.ndarray
    threshold: float
    fps: float

    def __len__(self) -> int:
        return len(self.first)

    @property
    def n_frames(self) -> int:
        """Number of video frames."""
        return len(self.group)

    @property
    def counts(self) -> np.ndarray:
        """How many video frames show each distinct picture, shape (k,)."""
        return np.bincount(self.group, minlength=len(self.first))

    def groups(self) -> list[np.ndarray]:
        """The video frames of each distinct picture (a list of k ascending arrays)."""
        return np.split(np.arange(self.n_frames), self.first[1:])

    def times(self, mode: str = "uniform") -> np.ndarray:
        """Time (s) of each distinct picture, shape (k,).

        Parameters
        ----------
        mode : {"uniform", "first", "centre"}
            ``"uniform"``: the pictures are taken to be equally spaced in time
            over the span they are shown (photographs taken at a regular rate,
            re-timed for video): ``t_k = t_0 + k * duration / k_total``.
            ``"first"``: the time of each picture's first video frame.
            ``"centre"``: the mean time of the video frames showing it.
        """
        if mode == "first":
            return self.first / self.fps
        if mode == "centre":
            sums = np.bincount(self.group, weights=np.arange(self.n_frames, dtype=float))
            return sums / self.counts / self.fps
        if mode == "uniform":
            k = len(self.first)
            span = self.n_frames / self.fps
            return self.first[0] / self.fps + np.arange(k) * span / k
        raise ValueError(f"mode must be 'uniform', 'first' or 'centre'; got {mode!r}")

    def representative(self, frame: int) -> int:
        """The first video frame of the distinct picture shown in ``frame``."""
        return int(self.first[self.group[int(frame)]])

    def __repr__(self) -> str:
        return (f"DistinctFrames({len(self.first)} distinct of {self.n_frames} frames, "
                f"threshold={self.threshold:g})")


def distinct_frames(video, threshold: float = 10.0, *, frames=None, size: int = 240,
                    percentile: float = 99.5, fps: float | None = None) -> DistinctFrames:
    """Group consecutive exact and near-duplicate frames of a clip.

    Parameters
    ----------
    video : VideoSource or sequence of frames
        ``len(video)`` frames; ``video[i]`` an ``(h, w, 3)`` or ``(h, w)`` image.
    threshold : float
        A frame whose :func:`frame_difference` from its group's first frame is
        at most this many grey levels repeats that picture. 0 finds exact
        duplicates only. The default 10 sits between what video compression
        leaves on a repeated picture (at most 5.5 on the Muybridge clip) and what
        a moving animal changes (at least 168 there).
    frames : range, optional
        Consecutive frames to examine (default all); frames outside it are
        each their own group.
    size, percentile
        See :func:`frame_difference`.
    fps : float, optional
        Frame rate; default ``video.fps`` (or 1 if the sequence has none).

    Returns
    -------
    DistinctFrames
    """
    if isinstance(threshold, bool) or not isinstance(threshold, Real) or not threshold >= 0:
        raise ValueError(f"threshold must be a number of grey levels >= 0; got {threshold!r}")
    if isinstance(size, bool) or not isinstance(size, Integral) or size < 8:
        raise ValueError(f"size must be an integer >= 8 (pixels); got {size!r}")
    if not (hasattr(video, "__len__") and hasattr(video, "__getitem__")):
        raise TypeError(f"video must support len() and [i]; got {type(video).__name__}")
    n = len(video)
    if n == 0:
        raise ValueError("video has no frames")
    fr = range(n) if frames is None else frames
    if not isinstance(fr, range) or fr.step != 1 or not (0 <= fr.start and fr.stop <= n):
        raise ValueError(f"frames must be an ascending range within [0, {n}); got {frames!r}")
    fps = float(getattr(video, "fps", 1.0) if fps is None else fps)
    is_first = np.ones(n, dtype=bool)
    diff = np.zeros(n)
    ref = None
    for i in fr:
        g = _small_grey(video[i], size)
        if ref is not None:
            d = float(np.percentile(np.abs(g - ref), percentile))
            if d <= threshold:
                is_first[i] = False
                diff[i] = d
                continue
        ref = g
    first = np.flatnonzero(is_first)
    group = np.cumsum(is_first) - 1
    return DistinctFrames(first, group, diff, float(threshold), fps)
