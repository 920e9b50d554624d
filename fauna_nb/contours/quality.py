"""Honest quality per contour-frame and keypoint-frame, and where the user is needed.

Every tracked frame of a :class:`~fauna_nb.contours.ContourTrack` gets, in
``track.quality`` (a :class:`FrameQuality`):

* ``converged`` (1.0 / 0.0): the relaxation stopped below its tolerance
  rather than at its iteration cap;
* ``iterations`` and ``residual`` (summed force magnitude at the end, px per
  iteration);
* ``edge``: mean edge-image value under the control points (the edge image's
  own units, e.g. 0-1 for the default pipeline), i.e. how strong an edge the
  contour sits on;
* ``fb_error``: when tracked between key frames, the mean distance (px)
  between the forward and the backward estimates before blending (else the
  optical flow's forward-backward error is not known per contour: NaN);
* ``confidence`` in [0, 1].

A :class:`~fauna_nb.contours.keypoints.KeypointTrack` carries ``confidence``,
``fb_error`` and ``ncc`` itself.

:func:`needs_attention` lists the (track, frame) pairs a user should look at;
:func:`next_attention_frame` gives the studio's "next frame that needs
attention"; :func:`attention_summary` is the text of the warning
:func:`warn_attention` raises after tracking.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from .contour_track import FrameStatus

__all__ = ["FrameQuality", "TrackingQualityWarning", "attention_summary",
           "contour_confidence", "needs_attention", "next_attention_frame", "warn_attention"]

_FIELDS = ("converged", "iterations", "residual", "edge", "fb_error", "confidence")

#: default confidence below which a tracked frame needs the user
MIN_CONFIDENCE = 0.5


class TrackingQualityWarning(UserWarning):
    """Tracked frames need the user (not converged or low confidence)."""


class FrameQuality:
    """Per-frame quality arrays of one contour track (all ``(n_frames,)`` float64, NaN = unknown).

    Attributes
    ----------
    converged, iterations, residual, edge, fb_error, confidence : numpy.ndarray
        See the module notes.
    """

    def __init__(self, n_frames: int):
        for name in _FIELDS:
            setattr(self, name, np.full(int(n_frames), np.nan))

    def set(self, frames, **values) -> None:
        """Write ``values`` (field name -> scalar or array) at ``frames``."""
        fr = np.atleast_1d(np.asarray(frames, dtype=int))
        for k, v in values.items():
            if k not in _FIELDS:
                raise ValueError(f"unknown quality field {k!r}; known: {_FIELDS}")
            getattr(self, k)[fr] = v

    def clear(self, frames=None) -> None:
        """Forget the quality of ``frames`` (all by default)."""
        for name in _FIELDS:
            a = getattr(self, name)
            if frames is None:
                a[:] = np.nan
            else:
                a[np.atleast_1d(np.asarray(frames, dtype=int))] = np.nan

    def table(self) -> pd.DataFrame:
        """All fields as a DataFrame indexed by frame."""
        return pd.DataFrame({k: getattr(self, k) for k in _FIELDS}).rename_axis("frame")


def contour_confidence(converged, edge, fb_error, *, edge_scale: float = 0.1,
                       fb_scale: float = 2.0) -> np.ndarray:
    """Confidence in [0, 1] of contour-frames from their quality.

    ``c = (1 if converged else 0.6) * (1 - exp(-edge / edge_scale)) * exp(-fb / fb_scale)``
    (unknown ``edge`` or ``fb_error`` count as 1).

    Parameters
    ----------
    converged, edge, fb_error : array_like, shape (k,)
    edge_scale : float
        Edge strength giving 63 % of full confidence.
    fb_scale : float
        Forward-backward disagreement (px) giving 37 %.
    """
    conv = np.where(np.asarray(converged, dtype=float) > 0.5, 1.0, 0.6)
    e = np.asarray(edge, dtype=float)
    fe = 1 - np.exp(-np.where(np.isfinite(e), np.maximum(e, 0), math.inf) / edge_scale)
    fb = np.asarray(fb_error, dtype=float)
    ff = np.exp(-np.where(np.isfinite(fb), fb, 0.0) / fb_scale)
    return np.clip(conv * fe * ff, 0.0, 1.0)


def _kind_and_arrays(track):
    from .keypoints import KeypointTrack

    if isinstance(track, KeypointTrack):
        return "keypoint", track.confidence, None
    q = getattr(track, "quality", None)
    if q is None:
        raise TypeError(f"expected a ContourTrack or KeypointTrack; got {type(track).__name__}")
    return "contour", q.confidence, q.converged


def needs_attention(tracks, *, min_confidence: float = MIN_CONFIDENCE) -> pd.DataFrame:
    """Tracked frames that need the user, one row per (track, frame).

    A contour-frame is flagged when its relaxation did not converge or its
    confidence is below ``min_confidence``; a keypoint-frame when its
    confidence is below ``min_confidence``. Only frames whose status is
    ``TRACKED`` are considered (the user's own frames never are).

    Parameters
    ----------
    tracks : iterable of ContourTrack / KeypointTrack, or a dict name -> track
    min_confidence : float

    Returns
    -------
    pandas.DataFrame
        Columns ``name``, ``kind`` ("contour" or "keypoint"), ``frame``,
        ``reason`` ("not converged", "low confidence" or both joined by ", "),
        ``confidence``; sorted by frame, then name.
    """
    if isinstance(tracks, dict):
        tracks = tracks.values()
    rows = []
    for t in tracks:
        kind, conf, conv = _kind_and_arrays(t)
        tracked = t.status == FrameStatus.TRACKED
        low = tracked & np.isfinite(conf) & (conf < min_confidence)
        nc = tracked & (conv == 0) if conv is not None else np.zeros_like(tracked)
        for f in np.flatnonzero(low | nc):
            why = [w for w, m in (("not converged", nc[f]), ("low confidence", low[f])) if m]
            rows.append((t.name, kind, int(f), ", ".join(why), float(conf[f])))
    df = pd.DataFrame(rows, columns=["name", "kind", "frame", "reason", "confidence"])
    return df.sort_values(["frame", "name"], kind="stable").reset_index(drop=True)


def next_attention_frame(tracks, frame: int, *, min_confidence: float = MIN_CONFIDENCE,
                         wrap: bool = True) -> int | None:
    """The first frame after ``frame`` that needs the user (None if none).

    With ``wrap`` the search continues from frame 0 (as a "next" button does).
    """
    frames = np.unique(needs_attention(tracks, min_confidence=min_confidence)["frame"])
    if not frames.size:
        return None
    later = frames[frames > int(frame)]
    if later.size:
        return int(later[0])
    return int(frames[0]) if wrap else None


def _ranges(frames) -> str:
    frames = sorted(int(f) for f in frames)
    out, start, prev = [], None, None
    for f in frames:
        if start is None:
            start = prev = f
        elif f == prev + 1:
            prev = f
        else:
            out.append(f"{start}" if start == prev else f"{start}-{prev}")
            start = prev = f
    if start is not None:
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
    return ", ".join(out)


def attention_summary(table: pd.DataFrame, *, max_names: int = 12) -> str:
    """One readable paragraph from a :func:`needs_attention` table ('' when empty)."""
    if table.empty:
        return ""
    parts = []
    for name, g in list(table.groupby("name", sort=False))[:max_names]:
        nc = int(g["reason"].str.contains("not converged").sum())
        low = int(g["reason"].str.contains("low confidence").sum())
        parts.append(f"{g['kind'].iloc[0]} {name!r}: frames {_ranges(g['frame'])} "
                     f"({nc} not converged, {low} low confidence)")
    more = table["name"].nunique() - max_names
    tail = f"; and {more} more" if more > 0 else ""
    return (f"{len(table)} tracked frame(s) need attention: " + "; ".join(parts) + tail
            + ". Correct them (the frame becomes a key frame) and track between keys again.")


def warn_attention(tracks, *, min_confidence: float = MIN_CONFIDENCE, stacklevel: int = 2
                   ) -> pd.DataFrame:
    """Warn (:class:`TrackingQualityWarning`) when frames need attention; return the table."""
    table = needs_attention(tracks, min_confidence=min_confidence)
    if not table.empty:
        warnings.warn(attention_summary(table), TrackingQualityWarning,
                      stacklevel=stacklevel + 1)
    return table
