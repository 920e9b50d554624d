"""The key-frame workflow: track between the user's frames, both ways, and blend.

The user sets or corrects a contour or keypoint at a few frames (``USER``
frames, the *key frames*). For every span between two consecutive key frames
``a < b``:

1. a forward run tracks from ``a`` to ``b`` (estimate ``F``) and a backward run
   from ``b`` to ``a`` (estimate ``B``), each ignoring the other key frame;
2. each run's *drift* is removed: the forward run ends at ``F_b`` where the user
   says ``K_b``, so frame ``t`` gets ``F_t + u (K_b - F_b)`` with
   ``u = (t - a) / (b - a)``; the backward run likewise with ``(1 - u)``;
3. the two are blended by distance in time: ``(1 - u) F' + u B'`` (keypoints
   also weight each run by its confidence), so a correction at a key frame
   propagates both ways and the result meets both key frames exactly.

Before the first key frame only the backward run exists, after the last only
the forward one. With ``distinct`` (a :class:`~fauna_nb.video.distinct.DistinctFrames`)
tracking steps between distinct pictures only and repeated frames get the
result of their picture.

Each span has a *signature* (its key frames and their contents); pass the
signatures of a previous run as ``done`` and only spans whose key frames
changed are tracked again: after an edit only the affected spans are re-tracked.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .contour_track import ContourTrack, FrameStatus
from .keypoints import KeypointTrack, track_keypoints
from .quality import contour_confidence

__all__ = ["KEYPOINT_TRUST", "BetweenKeysResult", "FrameSubset", "blend_estimates", "blend_trusted",
           "key_spans", "track_between_keys", "trusted_prefix"]


class FrameSubset:
    """Sequence view of some frames of a video: ``sub[i] = video[indices[i]]``."""

    def __init__(self, video, indices):
        self.video = video
        self.indices = np.asarray(indices, dtype=int)
        self.fps = getattr(video, "fps", 1.0)

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, i):
        return self.video[int(self.indices[i])]


def key_spans(key_frames, n_frames: int) -> list[tuple[int | None, int | None]]:
    """Spans to fill between sorted key frames of a sequence of ``n_frames``.

    Returns ``(a, b)`` pairs: ``(None, k0)`` before the first key, ``(a, b)``
    between keys with a gap, ``(k_last, None)`` after the last key.
    """
    k = sorted(int(f) for f in key_frames)
    if not k:
        return []
    out: list[tuple[int | None, int | None]] = []
    if k[0] > 0:
        out.append((None, k[0]))
    out += [(a, b) for a, b in zip(k[:-1], k[1:], strict=True) if b - a > 1]
    if k[-1] < n_frames - 1:
        out.append((k[-1], None))
    return out


def blend_estimates(forward, backward, a: int, b: int, key_a, key_b, *, drift: bool = True,
                    w_forward=None, w_backward=None) -> tuple[np.ndarray, np.ndarray]:
    """Blend forward and backward estimates of the frames strictly between ``a`` and ``b``.

    Parameters
    ----------
    forward : numpy.ndarray, shape (b - a, ..., 2)
        Forward estimates of frames ``a + 1 .. b`` (the last one is the forward
        run's answer at key frame ``b``).
    backward : numpy.ndarray, shape (b - a, ..., 2)
        Backward estimates of frames ``a .. b - 1`` (the first is at ``a``).
    key_a, key_b : numpy.ndarray, shape (..., 2)
        The user's positions at ``a`` and ``b``.
    drift : bool
        Remove each run's drift (its error at the far key frame), spread
        linearly in time.
    w_forward, w_backward : array_like, shape (b - a - 1, ...), optional
        Extra weights (e.g. tracking confidence) of each run per frame; the
        time weights ``1 - u`` and ``u`` are multiplied by them.

    Returns
    -------
    blended : numpy.ndarray, shape (b - a - 1, ..., 2)
    disagreement : numpy.ndarray, shape (b - a - 1, ...)
        Distance (px) between the (drift-corrected) forward and backward estimates.
    """
    n = b - a
    fw = np.asarray(forward, dtype=np.float64)
    bw = np.asarray(backward, dtype=np.float64)
    u = (np.arange(1, n) / n).reshape((-1,) + (1,) * (fw.ndim - 1))
    f_in, b_in = fw[:-1], bw[1:]
    if drift:
        f_in = f_in + u * (np.asarray(key_b) - fw[-1])
        b_in = b_in + (1 - u) * (np.asarray(key_a) - bw[0])
    wf = (1 - u)[..., 0]
    wb = u[..., 0]
    if w_forward is not None:
        wf = wf * np.maximum(np.asarray(w_forward, dtype=float), 1e-3)
    if w_backward is not None:
        wb = wb * np.maximum(np.asarray(w_backward, dtype=float), 1e-3)
    s = wf + wb
    out = (wf[..., None] * f_in + wb[..., None] * b_in) / s[..., None]
    return out, np.linalg.norm(f_in - b_in, axis=-1)


#: when a keypoint run is trusted (see :func:`trusted_prefix`): forward-backward
#: error at most ``fb`` px and appearance match (NCC) at least ``ncc``
KEYPOINT_TRUST = {"fb": 1.5, "ncc": 0.5}


def trusted_prefix(fb_error, ncc, *, fb: float = KEYPOINT_TRUST["fb"],
                   ncc_min: float = KEYPOINT_TRUST["ncc"]) -> np.ndarray:
    """Which steps of one run are still trusted: all until the first failed step.

    Parameters
    ----------
    fb_error, ncc : array_like, shape (n,)
        Per step of a run (in walk order): forward-backward error (px) and NCC.
    fb, ncc_min : float
        A step fails when its error is above ``fb``, its NCC below ``ncc_min``,
        or either is NaN.

    Returns
    -------
    numpy.ndarray of bool, shape (n,)
        True up to (not including) the first failed step, False from there on:
        once a run has lost its point it may follow anything (the background,
        another leg), so nothing after is believed.
    """
    e = np.asarray(fb_error, dtype=float)
    c = np.asarray(ncc, dtype=float)
    good = (e <= fb) & (c >= ncc_min)
    return np.cumprod(good).astype(bool)


def blend_trusted(forward, backward, key_a, key_b, trust_f, trust_b, *, drift: bool = True,
                  w_forward=None, w_backward=None) -> tuple[np.ndarray, np.ndarray]:
    """Blend a keypoint's forward and backward runs where each is trusted, bridge the rest.

    For one keypoint over a span ``a < b`` of ``n = b - a`` steps. The forward
    run is believed from ``a`` up to its last trusted frame ``fa``, the
    backward run from ``b`` down to its last trusted frame ``bb``:

    * where both are believed (``bb <= t <= fa``) they are blended, the weight
      moving from the forward to the backward run across that overlap (times
      the runs' confidences ``w_*``), so the result is continuous;
    * where one is believed, it is taken;
    * where neither is (``fa < t < bb``: both lost the point), the gap is
      bridged linearly between the forward run at ``fa`` and the backward run
      at ``bb`` (never worse than linear interpolation of two key frames that
      are closer in time).

    A run trusted all the way to the far key frame has its drift removed
    there, spread linearly in time (as :func:`blend_estimates`).

    Parameters
    ----------
    forward : numpy.ndarray, shape (n, 2)
        Frames ``a + 1 .. b``.
    backward : numpy.ndarray, shape (n, 2)
        Frames ``a .. b - 1`` (ascending).
    key_a, key_b : numpy.ndarray, shape (2,)
        The user's positions at ``a`` and ``b``.
    trust_f : numpy.ndarray of bool, shape (n,)
        Per forward frame ``a + 1 .. b`` (from :func:`trusted_prefix`).
    trust_b : numpy.ndarray of bool, shape (n,)
        Per backward frame ``a .. b - 1`` (ascending; trusted frames at the end).
    w_forward, w_backward : array_like, shape (n - 1,), optional
        Confidences of the runs at frames ``a + 1 .. b - 1``.

    Returns
    -------
    blended : numpy.ndarray, shape (n - 1, 2)
        Frames ``a + 1 .. b - 1``.
    disagreement : numpy.ndarray, shape (n - 1,)
        Distance (px) between the runs where both are trusted, NaN elsewhere.
    """
    fw = np.asarray(forward, dtype=np.float64)
    bw = np.asarray(backward, dtype=np.float64)
    n = len(fw)
    ka = np.asarray(key_a, dtype=np.float64)
    kb = np.asarray(key_b, dtype=np.float64)
    F = np.vstack([ka[None], fw])  # frames a .. b
    B = np.vstack([bw, kb[None]])
    tf = np.concatenate([[True], np.cumprod(np.asarray(trust_f, bool)).astype(bool)])
    tb = np.concatenate([np.cumprod(np.asarray(trust_b, bool)[::-1])[::-1].astype(bool),
                         [True]])
    fa = int(np.flatnonzero(tf)[-1])
    bb = int(np.flatnonzero(tb)[0])
    u = np.arange(n + 1)[:, None] / n
    if drift and fa == n:
        F = F + u * (kb - F[n])
    if drift and bb == 0:
        B = B + (1 - u) * (ka - B[0])
    cf = np.ones(n + 1)
    cb = np.ones(n + 1)
    if w_forward is not None:
        cf[1:n] = np.maximum(np.asarray(w_forward, dtype=float), 1e-3)
    if w_backward is not None:
        cb[1:n] = np.maximum(np.asarray(w_backward, dtype=float), 1e-3)
    out = np.empty((n - 1, 2))
    dis = np.full(n - 1, np.nan)
    for t in range(1, n):
        inf, inb = t <= fa, t >= bb
        if inf and inb:
            v = (t - bb) / (fa - bb) if fa > bb else 0.5
            wf, wb = (1 - v) * cf[t], v * cb[t]
            out[t - 1] = (wf * F[t] + wb * B[t]) / max(wf + wb, 1e-12)
            dis[t - 1] = float(np.linalg.norm(F[t] - B[t]))
        elif inf:
            out[t - 1] = F[t]
        elif inb:
            out[t - 1] = B[t]
        else:
            v = (t - fa) / (bb - fa)
            out[t - 1] = (1 - v) * F[fa] + v * B[bb]
    return out, dis


@dataclass(eq=False)
class BetweenKeysResult:
    """What :func:`track_between_keys` did.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per (track, tracked distinct frame): ``name``, ``kind``,
        ``frame`` (video frame), ``span`` (``"a-b"`` in video frames, ``a`` or
        ``b`` empty at the clip's ends), ``confidence``, ``fb_error`` (px:
        forward-backward disagreement), ``converged`` (contours; NaN for keypoints).
    signatures : dict
        name -> set of span signatures now tracked (pass as ``done`` next time).
    skipped : int
        Spans left alone because they were tracked before and their key frames
        did not change.
    """

    table: pd.DataFrame
    signatures: dict = field(default_factory=dict)
    skipped: int = 0


def _sub_keys(track, group, n_sub):
    """Per distinct picture: the user's points (first USER frame in it) or None."""
    keys = {}
    for f in track.user_frames():
        g = int(group[f])
        if g >= 0 and g not in keys:
            keys[g] = np.array(track.points[f], dtype=np.float64)
    return {g: keys[g] for g in sorted(keys) if g < n_sub}


def _signature(track, a, b, keys) -> str:
    h = hashlib.sha1(f"{type(track).__name__}:{a}:{b}:".encode())
    for g in (a, b):
        if g is not None:
            h.update(np.ascontiguousarray(keys[g]).tobytes())
    return h.hexdigest()


def _run_contour(tracker, track, n_sub, start, stop, key_pts, d):
    """Track a one-key sub-track from ``start`` over ``start + d .. stop``; arrays out."""
    sub = ContourTrack(track.name, n_sub, closed=track.closed, color=track.color, max_undo=0)
    sub.set_frame(start, key_pts)
    res = tracker.track(sub, range(start, stop + d, d))
    fr = np.arange(start + d, stop + d, d)
    conv = sub.quality.converged[fr]
    edge = sub.quality.edge[fr]
    return sub.points[fr], conv, edge, res


def _keypoint_runs(video_sub, jobs, n_sub, options):
    """Run every needed keypoint pass, all keypoints sharing a pass in one call.

    ``jobs`` maps ``(start, stop, d)`` to a list of ``(name, key_xy)``; returns
    ``(name, start, stop, d) -> (points, confidence, fb_error, ncc)`` of frames
    ``start + d .. stop``.
    """
    out = {}
    for (start, stop, d), items in jobs.items():
        subs = []
        for name, xy in items:
            sub = KeypointTrack(name, n_sub, max_undo=0)
            sub.set_frame(start, xy)
            subs.append(sub)
        track_keypoints(video_sub, subs, range(start, stop + d, d), **options)
        fr = np.arange(start + d, stop + d, d)
        for sub in subs:
            out[(sub.name, start, stop, d)] = (sub.points[fr], sub.confidence[fr],
                                               sub.fb_error[fr], sub.ncc[fr])
    return out


def _span_needed(t, a, b, keys, group, n_sub, done):
    sig = _signature(t, a, b, keys)
    lo = 0 if a is None else a + 1
    hi = n_sub - 1 if b is None else b - 1
    span_frames = np.flatnonzero((group >= lo) & (group <= hi))
    needed = not (sig in done.get(t.name, set())
                  and (t.status[span_frames] != FrameStatus.ABSENT).all())
    return sig, lo, hi, needed


def track_between_keys(video, tracks, *, distinct=None, pipeline=None, edges=None,
                       done: dict | None = None, drift: bool = True, contour_options=None,
                       keypoint_options=None, frames=None, weigh_confidence: bool = True,
                       trust: dict | None = None, progress: bool = False,
                       refine_legs=None, masks=None) -> BetweenKeysResult:
    """Fill every frame between (and beyond) the user's key frames, both ways.

    Parameters
    ----------
    video : sequence of frames
        ``video[i]`` RGB uint8 (e.g. :func:`fauna_nb.open_video`).
    tracks : iterable of ContourTrack / KeypointTrack
        Each needs at least one ``USER`` frame; changed in place, one undo
        step each (label ``"track_between_keys"``). ``USER`` frames are never
        changed.
    distinct : DistinctFrames, optional
        Track between distinct pictures only (see :mod:`fauna_nb.video.distinct`);
        a key frame stands for its whole picture.
    pipeline, edges
        Edge images for the contours (see :class:`~fauna_nb.contours.Tracker`).
    done : dict, optional
        ``name -> set`` of span signatures of a previous run
        (:attr:`BetweenKeysResult.signatures`): those spans are skipped when
        unchanged.
    drift : bool
        Remove each run's drift at the far key frame (see :func:`blend_estimates`).
    contour_options : dict, optional
        :class:`~fauna_nb.contours.Tracker` settings (``forces``, ``predict``, ``flow``...).
    keypoint_options : dict, optional
        :func:`~fauna_nb.contours.keypoints.track_keypoints` options.
    weigh_confidence : bool
        Keypoints: weight each run by its confidence as well as by time.
    trust : dict, optional
        Keypoints: when a run is believed (keys ``fb``, ``ncc``; default
        :data:`KEYPOINT_TRUST`); each run counts up to its first failed step and
        gaps where both runs failed are bridged (see :func:`blend_trusted`).
    frames : range, optional
        Work within these video frames only (default the whole clip): key
        frames outside are ignored and nothing outside is written.
    progress : bool
        Progress bars.
    refine_legs : bool or dict, optional
        Keypoints: afterwards re-place the leg chains on the tracked pictures
        from the image, the silhouette and the bone lengths
        (:func:`fauna_nb.contours.legs.refine_chains`; a dict gives its
        options, plus ``chains`` / ``anchors``). Off by default.
    masks : callable or sequence, optional
        ``masks[f]`` / ``masks(f)``: the animal's silhouette (bool ``(h, w)``)
        in video frame ``f``, for ``refine_legs``.

    Returns
    -------
    BetweenKeysResult
    """
    from .tracker import Tracker

    tracks = list(tracks.values()) if isinstance(tracks, dict) else list(tracks)
    if not tracks:
        raise ValueError("no tracks to fill")
    n = len(video)
    if distinct is not None:
        if distinct.n_frames != n:
            raise ValueError(f"distinct describes {distinct.n_frames} frames; the video has {n}")
        idx, group = np.asarray(distinct.first), np.asarray(distinct.group)
    else:
        idx, group = np.arange(n), np.arange(n)
    if frames is not None:
        if not isinstance(frames, range) or frames.step != 1 or not (
                0 <= frames.start < frames.stop <= n):
            raise ValueError(f"frames must be an ascending range within [0, {n}); got {frames!r}")
        keep = (idx >= frames.start) & (idx < frames.stop)
        g_lo = int(np.flatnonzero(keep)[0])
        idx = idx[keep]
        group = group - g_lo
        group = np.where((np.arange(n) >= frames.start) & (np.arange(n) < frames.stop)
                         & (group >= 0) & (group < len(idx)), group, -1)
    n_sub = len(idx)
    video_sub = FrameSubset(video, idx)
    tracker = None
    kp_opt = dict(keypoint_options or {})
    weigh = bool(weigh_confidence)
    trust = dict(KEYPOINT_TRUST, **(trust or {}))
    if set(trust) != set(KEYPOINT_TRUST):
        raise ValueError(f"trust takes the keys {sorted(KEYPOINT_TRUST)}; got {sorted(trust)}")
    done = {} if done is None else done
    rows, sigs, skipped = [], {}, 0
    jobs: dict = {}
    for t in tracks:  # keypoint passes first, batched: dense flow once per frame pair
        if not isinstance(t, KeypointTrack) or t.n_frames != n:
            continue
        keys = _sub_keys(t, group, n_sub)
        for a, b in key_spans(keys, n_sub):
            if not _span_needed(t, a, b, keys, group, n_sub, done)[3]:
                continue
            if a is not None:
                jobs.setdefault((a, n_sub - 1 if b is None else b, 1), []).append(
                    (t.name, keys[a]))
            if b is not None:
                jobs.setdefault((b, 0 if a is None else a, -1), []).append((t.name, keys[b]))
    kp_runs = _keypoint_runs(video_sub, jobs, n_sub, kp_opt)
    for t in tracks:
        if not isinstance(t, (ContourTrack, KeypointTrack)):
            raise TypeError(f"expected ContourTrack or KeypointTrack; got {type(t).__name__}")
        if t.n_frames != n:
            raise ValueError(f"{t.name!r} has {t.n_frames} frames; the video has {n}")
        keys = _sub_keys(t, group, n_sub)
        if not keys:
            raise ValueError(f"{t.name!r} has no USER (key) frame to track from")
        is_kp = isinstance(t, KeypointTrack)
        if not is_kp and tracker is None:
            if edges is None:
                if pipeline is None:
                    from fauna_nb.image import edge_pipeline

                    pipeline = edge_pipeline()
                edges = pipeline.on(video) if hasattr(pipeline, "on") else None
                if edges is None:
                    raise TypeError("pipeline must have .on(video)")
            opts = dict(contour_options or {})
            opts.setdefault("progress", False)
            opts.setdefault("predict", "flow")
            tracker = Tracker(video_sub, edges=FrameSubset(edges, idx), **opts)
        sigs[t.name] = set()
        shape = (2,) if is_kp else (t.n_points, 2)
        res_pts = {}  # sub frame -> (points, confidence, fb, converged, span)
        for a, b in key_spans(keys, n_sub):
            sig, lo, hi, needed = _span_needed(t, a, b, keys, group, n_sub, done)
            sigs[t.name].add(sig)
            if not needed:
                skipped += 1
                continue
            label = (f"{'' if a is None else int(idx[a])}-"
                     f"{'' if b is None else int(idx[b])}")
            fw = bw = None
            if a is not None:
                stop = n_sub - 1 if b is None else b
                if is_kp:
                    fw = kp_runs[(t.name, a, stop, 1)]
                else:
                    fw = _run_contour(tracker, t, n_sub, a, stop, keys[a], 1)
            if b is not None:
                stop = 0 if a is None else a
                if is_kp:
                    bw = kp_runs[(t.name, b, stop, -1)]
                else:
                    bw = _run_contour(tracker, t, n_sub, b, stop, keys[b], -1)
                bw = tuple(x[::-1] if isinstance(x, np.ndarray) else x for x in bw)
            frames = np.arange(lo, hi + 1)
            if fw is not None and bw is not None:
                if is_kp:
                    tr_f = trusted_prefix(fw[2], fw[3], fb=trust["fb"], ncc_min=trust["ncc"])
                    tr_b = trusted_prefix(bw[2][::-1], bw[3][::-1], fb=trust["fb"],
                                          ncc_min=trust["ncc"])[::-1]
                    pts, dis = blend_trusted(fw[0], bw[0], keys[a], keys[b], tr_f, tr_b,
                                             drift=drift,
                                             w_forward=fw[1][:-1] if weigh else None,
                                             w_backward=bw[1][1:] if weigh else None)
                    # a frame is as sure as the runs that agree there (0 where bridged)
                    one = np.where(tr_f[:-1], fw[1][:-1], 0.0)
                    other = np.where(tr_b[1:], bw[1][1:], 0.0)
                    conf = np.where(np.isfinite(dis), np.maximum(one, other)
                                    * np.exp(-np.nan_to_num(dis) / 4.0), np.maximum(one, other))
                    conv = np.full(len(frames), np.nan)
                    fb = dis
                else:
                    pts, dis = blend_estimates(fw[0], bw[0], a, b, keys[a], keys[b],
                                               drift=drift)
                    pts = _untangled(pts, fw[0][:-1], bw[0][1:], keys[a], keys[b], t.closed)
                    fb = dis.mean(axis=1)
                    conv = np.minimum(fw[1][:-1], bw[1][1:])
                    edge = np.nanmean([fw[2][:-1], bw[2][1:]], axis=0)
                    conf = contour_confidence(conv, edge, fb)
            else:
                one = fw if fw is not None else bw
                sl = slice(None) if fw is not None else slice(None)
                pts = one[0][sl]
                fb = np.full(len(frames), np.nan)
                if is_kp:
                    conf, conv = one[1][sl], np.full(len(frames), np.nan)
                else:
                    conv = one[1][sl]
                    conf = contour_confidence(conv, one[2][sl], np.nan)
            for m, g in enumerate(frames):
                res_pts[int(g)] = (pts[m].reshape(shape), float(conf[m]), float(fb[m]),
                                   float(conv[m]), label)
        if not res_pts:
            continue
        # write back to every video frame of the tracked pictures (one undo step)
        out_f, out_p, out_q = [], [], []
        copies = []
        for j in range(n):
            g = int(group[j])
            if g < 0 or t.status[j] == FrameStatus.USER:
                continue
            if g in res_pts:
                out_f.append(j)
                out_p.append(res_pts[g][0])
                out_q.append(res_pts[g][1:4])
            elif g in keys and g not in res_pts:
                copies.append(j)
        for g, (_p, c, fbe, cv, label) in res_pts.items():
            rows.append((t.name, "keypoint" if is_kp else "contour", int(idx[g]), label, c,
                         fbe, cv))
        _write_back(t, out_f, out_p, out_q, copies, keys, group)
    table = pd.DataFrame(rows, columns=["name", "kind", "frame", "span", "confidence",
                                        "fb_error", "converged"])
    if refine_legs:
        from .legs import refine_chains

        leg_opt = dict(refine_legs) if isinstance(refine_legs, dict) else {}
        chains, anchors = leg_opt.pop("chains", None), leg_opt.pop("anchors", None)
        kp_tracks = [t for t in tracks if isinstance(t, KeypointTrack)]
        done_frames = table.loc[table["kind"] == "keypoint", "frame"].unique()
        if kp_tracks and len(done_frames):
            refine_chains(video, kp_tracks, chains, anchors=anchors, masks=masks,
                          frames=done_frames, distinct=distinct, options=leg_opt)
    return BetweenKeysResult(table.sort_values(["name", "frame"]).reset_index(drop=True),
                             sigs, skipped)


def _untangled(blended, forward, backward, key_a, key_b, closed) -> np.ndarray:
    """Replace self-crossing blended contours by the nearest non-crossing alternative.

    Tried in turn: the forward or backward estimate nearer in time, the other
    one, the linear interpolation of the two key frames; the first that does
    not cross itself is taken (the key frames are the user's, so if neither
    they nor the runs are simple the blend is kept).
    """
    from .contour import self_crossings

    out = np.array(blended, dtype=np.float64)
    m = len(out)
    for i in range(m):
        if not self_crossings(out[i], closed=closed).size:
            continue
        u = (i + 1) / (m + 1)
        near, far = (forward[i], backward[i]) if u <= 0.5 else (backward[i], forward[i])
        for cand in (near, far, (1 - u) * np.asarray(key_a) + u * np.asarray(key_b)):
            if not self_crossings(cand, closed=closed).size:
                out[i] = cand
                break
    return out


def _write_back(t, frames, pts, qual, copies, keys, group):
    """One undo step: tracked frames, plus repeats of a key frame's picture (``COPIED``)."""
    allf = list(frames) + list(copies)
    if not allf:
        return
    pts = list(pts) + [keys[int(group[j])] for j in copies]
    status = np.array([FrameStatus.TRACKED] * len(frames) + [FrameStatus.COPIED] * len(copies),
                      dtype=np.int8)
    q = np.array(list(qual) + [(1.0, 0.0, 1.0)] * len(copies), dtype=float).reshape(-1, 3)
    fr = np.array(allf)
    if isinstance(t, KeypointTrack):
        t._write_frames(fr, np.array(pts), FrameStatus.TRACKED, "track_between_keys",
                        confidence=q[:, 0], fb_error=q[:, 1], ncc=np.nan)
        t.status[fr] = status
    else:
        t._write_frames(fr, np.array(pts), FrameStatus.TRACKED, t.occluded[fr],
                        "track_between_keys")
        t.status[fr] = status
        t.quality.set(fr, confidence=q[:, 0], fb_error=q[:, 1], converged=q[:, 2])
