"""Leg keypoints on the frames between key frames, from the image and the silhouette.

Flow cannot follow a galloping horse's legs from one photograph to the next
(they jump tens of pixels). What is left between two key frames ``a < b`` is
each frame's own picture: the leg is a dark, roughly known shape inside the
animal's silhouette. :func:`refine_chains` places every chain of keypoints (a
leg: carpus/hock, fetlock, hoof) at once, in every frame between the user's
key frames, by a dynamic programme over candidate positions (a pictorial
structure along the chain):

* **candidates**: a grid of positions (``step`` px) within ``radius`` px of
  the current estimate (the flow result, or linear interpolation), kept where
  they are on or near the silhouette; the ``max_candidates`` of lowest unary
  cost go on;
* **unary cost** of a candidate ``x`` for joint ``j``:
  ``w_app (1 - NCC(x)) + w_sil min(|sd(x) - d_j|, 10) / 10 + |x - p_j|^2 / (2 sigma_prior^2)``,
  where NCC is the best normalised cross-correlation of the patch at ``x``
  with the joint's patches at BOTH key frames, each rotated by ``angles``
  (a leg turns between photographs), ``sd`` the signed distance to the
  silhouette's outline (positive inside) and ``d_j`` the joint's depth in the
  silhouette at the key frames (interpolated in time: a fetlock lies half a
  leg's width inside, a hoof tip on the outline), ``p_j`` the current estimate;
* **pairwise cost** of neighbouring joints: ``((|x_j - x_k| - L) / sigma_bone)^2 / 2``
  with ``L`` the bone's length at the key frames, interpolated in time.

Legs are solved one after the other, the cheapest first; a joint another leg
already took costs ``w_exclusive`` more (within about ``exclusive_px``), so two
legs do not take the same leg of the picture. Only chains with a joint the
tracker is unsure of (confidence below ``below_confidence``) are refined.
The chain's minimum is exact (Viterbi). A chain whose mean NCC at the answer
is below ``min_ncc`` is left as it was (falls back to the estimate), and the
new position's confidence is its NCC (clipped to [0, 1]).

Leg contours follow the refined keypoints: :func:`carry_contour` moves the key
frames' contour with the two keypoints it runs between, and
:func:`snap_to_outline` puts it on the silhouette's outline where that is near.
"""

from __future__ import annotations

from numbers import Real

import cv2
import numpy as np
import pandas as pd

from .contour_track import FrameStatus

__all__ = ["HORSE10_ANCHORS", "HORSE10_LEGS", "LEG_REFINE", "carry_contour", "chain_viterbi",
           "refine_chains", "signed_distance", "snap_to_outline"]

#: the leg chains of the Horse-10 landmark set (top joint to hoof)
HORSE10_LEGS = {
    "near_fore": ("Elbow", "Nearknee", "Nearfrontfetlock", "Nearfrontfoot"),
    "off_fore": ("Elbow", "Offknee", "Offfrontfetlock", "Offfrontfoot"),
    "near_hind": ("Stifle", "Nearhindhock", "Nearhindfetlock", "Nearhindfoot"),
    "off_hind": ("Stifle", "Offhindhock", "Offhindfetlock", "Offhindfoot"),
}

#: joints of :data:`HORSE10_LEGS` shared by two chains: they anchor the chain
#: (searched within ``anchor_radius`` px) and are not moved
HORSE10_ANCHORS = ("Elbow", "Stifle")

#: default settings of :func:`refine_chains`
LEG_REFINE = {"radius": 60.0, "step": 2.0, "patch": 16, "angles": (0.0,),
              "w_app": 4.0, "w_sil": 3.0, "sigma_prior": 30.0, "sigma_bone": 4.0,
              "near_mask": 4.0, "min_ncc": 0.3, "anchor_radius": 12.0,
              "w_exclusive": 2.0, "exclusive_px": 6.0, "below_confidence": 0.5,
              "max_candidates": 500}


_MAY_BE_ZERO = ("w_sil", "w_app", "min_ncc", "w_exclusive", "below_confidence")


def _options(options) -> dict:
    o = dict(LEG_REFINE, **(options or {}))
    unknown = set(o) - set(LEG_REFINE)
    if unknown:
        raise ValueError(f"unknown leg-refinement options {sorted(unknown)}; "
                         f"expected some of {sorted(LEG_REFINE)}")
    for k, v in o.items():
        if k == "angles":
            o[k] = tuple(float(a) for a in v)
            if not o[k]:
                raise ValueError("angles must name at least one rotation (degrees)")
        elif k in ("patch", "max_candidates"):
            if int(v) != v or int(v) < 2:
                raise ValueError(f"{k} must be an integer >= 2; got {v!r}")
            o[k] = int(v)
        elif not isinstance(v, Real) or not np.isfinite(v) or (v <= 0 and k not in
                                                             _MAY_BE_ZERO) or v < 0:
            raise ValueError(f"{k} must be a positive finite number; got {v!r}")
    return o


def signed_distance(mask) -> np.ndarray:
    """Signed distance (px) to the outline of a bool mask: positive inside, negative outside.

    Parameters
    ----------
    mask : ndarray of bool, shape (h, w)

    Returns
    -------
    ndarray of float32, shape (h, w)
    """
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"mask must be (h, w); got shape {m.shape}")
    inside = cv2.distanceTransform(m.astype(np.uint8), cv2.DIST_L2, 5)
    outside = cv2.distanceTransform((~m).astype(np.uint8), cv2.DIST_L2, 5)
    return (inside - outside).astype(np.float32)


def chain_viterbi(unaries, positions, lengths, sigma_bone: float) -> tuple[list[int], float]:
    """Exact minimum of a chain's unary plus bone-length costs.

    Parameters
    ----------
    unaries : list of ndarray, shapes (n_j,)
        Cost of each candidate of joint ``j`` (top joint first).
    positions : list of ndarray, shapes (n_j, 2)
        The candidates' pixels.
    lengths : sequence of float, length len(unaries) - 1
        Expected distance (px) between joint ``j`` and ``j + 1``.
    sigma_bone : float
        Tolerance (px) of a bone's length.

    Returns
    -------
    (list of int, float)
        The chosen candidate of every joint and the total cost.
    """
    if len(unaries) != len(positions) or len(lengths) != len(unaries) - 1:
        raise ValueError("need one unary and one position array per joint, one length per bone")
    if any(len(u) == 0 for u in unaries):
        raise ValueError("every joint needs at least one candidate")
    cost = np.asarray(unaries[0], dtype=np.float64)
    back = []
    for j in range(1, len(unaries)):
        d = np.linalg.norm(positions[j][:, None, :] - positions[j - 1][None, :, :], axis=-1)
        pair = 0.5 * ((d - lengths[j - 1]) / sigma_bone) ** 2
        total = pair + cost[None, :]
        arg = np.argmin(total, axis=1)
        back.append(arg)
        cost = total[np.arange(len(arg)), arg] + np.asarray(unaries[j], dtype=np.float64)
    best = [int(np.argmin(cost))]
    total_cost = float(cost[best[0]])
    for arg in reversed(back):
        best.append(int(arg[best[-1]]))
    return best[::-1], total_cost


def _grey(video, f, cache):
    if f not in cache:
        img = np.asarray(video[f])
        g = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
        cache[f] = np.ascontiguousarray(g, dtype=np.uint8).astype(np.float32)
    return cache[f]


def _templates(grey, xy, half: int, angles) -> list[np.ndarray]:
    """The patch around ``xy`` rotated by each angle (degrees), each ``(2 half + 1)^2``."""
    size = 2 * half + 1
    out = []
    for ang in angles:
        rot = cv2.getRotationMatrix2D((float(xy[0]) - 0.5, float(xy[1]) - 0.5), ang, 1.0)
        rot[:, 2] += half - (np.asarray(xy, float) - 0.5)
        out.append(cv2.warpAffine(grey, rot, (size, size), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REPLICATE))
    return out


def _ncc_window(grey, centre, radius: float, templates) -> tuple[np.ndarray, np.ndarray]:
    """Best NCC over templates at every pixel within ``radius`` of ``centre``.

    Returns ``(ncc (gh, gw), origin (2,))``: ``ncc[i, j]`` is at pixel centre
    ``origin + (j, i)``.
    """
    half = templates[0].shape[0] // 2
    h, w = grey.shape
    cx, cy = int(round(centre[0] - 0.5)), int(round(centre[1] - 0.5))
    r = int(np.ceil(radius))
    x0, y0 = max(cx - r - half, 0), max(cy - r - half, 0)
    x1, y1 = min(cx + r + half + 1, w), min(cy + r + half + 1, h)
    if x1 - x0 <= 2 * half + 1 or y1 - y0 <= 2 * half + 1:
        return np.zeros((0, 0), np.float32), np.array([x0 + half + 0.5, y0 + half + 0.5])
    win = grey[y0:y1, x0:x1]
    best = None
    for t in templates:
        res = cv2.matchTemplate(win, t, cv2.TM_CCOEFF_NORMED)
        best = res if best is None else np.maximum(best, res)
    return best, np.array([x0 + half + 0.5, y0 + half + 0.5])


def _key_frames(track, f, pic):
    """The nearest USER frames of ``track`` before and after video frame ``f`` (or None)."""
    users = np.flatnonzero(track.status == FrameStatus.USER)
    before = users[pic[users] < pic[f]]
    after = users[pic[users] > pic[f]]
    if not before.size or not after.size:
        return None
    return int(before[np.argmax(pic[before])]), int(after[np.argmin(pic[after])])


def _depth_at(s, p) -> float:
    return float(s[int(np.clip(p[1] - 0.5, 0, s.shape[0] - 1)),
                   int(np.clip(p[0] - 0.5, 0, s.shape[1] - 1))])


def _chain_problem(video, tracks, joints, anchors, f, pic, o, greys, sd, templates):
    """Candidates and costs of one chain in frame ``f``, or None when it cannot be refined.

    Returns ``(unaries, candidates, nccs, bone lengths, estimate (n_joints, 2))``.
    """
    own = [j for j in joints if j not in anchors]
    if all(tracks[j].status[f] == FrameStatus.USER for j in own):
        return None
    conf = np.array([tracks[j].confidence[f] for j in own])
    if np.isfinite(conf).all() and conf.min() >= o["below_confidence"]:
        return None  # the tracker is sure of every joint: keep its answer
    kf = [_key_frames(tracks[j], f, pic) for j in joints]
    if any(k is None for k in kf) or len(set(kf)) != 1:
        return None
    a, b = kf[0]
    u = (pic[f] - pic[a]) / (pic[b] - pic[a])
    prior = np.array([tracks[j].points[f] for j in joints])
    ka = np.array([tracks[j].points[a] for j in joints])
    kb = np.array([tracks[j].points[b] for j in joints])
    if not (np.isfinite(prior).all() and np.isfinite(ka).all() and np.isfinite(kb).all()):
        return None
    g = _grey(video, f, greys)
    s_f, s_a, s_b = sd(f), sd(a), sd(b)
    step = o["step"]
    unaries, cands, nccs = [], [], []
    for j, name in enumerate(joints):
        radius = o["anchor_radius"] if name in anchors else o["radius"]
        ncc, origin = _ncc_window(g, prior[j], radius, templates(name, a) + templates(name, b))
        if ncc.size == 0:
            return None
        gy, gx = np.mgrid[0:ncc.shape[0]:step, 0:ncc.shape[1]:step]
        gy, gx = gy.astype(int).ravel(), gx.astype(int).ravel()
        xy = np.column_stack([gx, gy]) + origin
        keep = np.linalg.norm(xy - prior[j], axis=1) <= radius
        cost = o["w_app"] * (1.0 - ncc[gy, gx])
        if s_f is not None:
            ix = np.clip((xy[:, 0] - 0.5).round().astype(int), 0, s_f.shape[1] - 1)
            iy = np.clip((xy[:, 1] - 0.5).round().astype(int), 0, s_f.shape[0] - 1)
            depth = s_f[iy, ix]
            keep &= depth >= -o["near_mask"]
            want = (1 - u) * _depth_at(s_a, ka[j]) + u * _depth_at(s_b, kb[j])
            cost = cost + o["w_sil"] * np.minimum(np.abs(depth - want), 10.0) / 10.0
        cost = cost + ((xy - prior[j]) ** 2).sum(1) / (2 * o["sigma_prior"] ** 2)
        if not keep.any():
            keep = np.linalg.norm(xy - prior[j], axis=1) <= max(radius, step)
        idx = np.flatnonzero(keep)
        if len(idx) > o["max_candidates"]:  # the cheapest ones: keeps the programme small
            idx = idx[np.argpartition(cost[idx], o["max_candidates"] - 1)[:o["max_candidates"]]]
            keep = np.zeros_like(keep)
            keep[idx] = True
        unaries.append(cost[keep])
        cands.append(xy[keep])
        nccs.append(ncc[gy, gx][keep])
    lengths = [(1 - u) * np.linalg.norm(ka[j + 1] - ka[j])
               + u * np.linalg.norm(kb[j + 1] - kb[j]) for j in range(len(joints) - 1)]
    return unaries, cands, nccs, lengths, prior


def refine_chains(video, tracks, chains=None, *, anchors=None, masks=None, frames=None,
                  distinct=None, options=None) -> pd.DataFrame:
    """Re-place chains of keypoints (legs) on the frames between key frames.

    Parameters
    ----------
    video : sequence of frames
        ``video[i]`` RGB or grey uint8.
    tracks : dict or iterable of KeypointTrack
        The keypoints, already filled between their key frames (e.g. by
        :func:`~fauna_nb.contours.keyframes.track_between_keys`); the
        estimates there are the starting points. Changed in place (one undo
        step per track that changed, label ``"refine_chains"``); ``USER``
        frames are never changed.
    chains : dict, optional
        ``chain name -> (joint names, top to bottom)`` (default
        :data:`HORSE10_LEGS`); chains with a joint missing from ``tracks`` are
        skipped.
    anchors : iterable of str, optional
        Joints that only anchor chains (searched within ``anchor_radius`` px
        of their estimate, never written); default :data:`HORSE10_ANCHORS`
        with the default chains, none otherwise.
    masks : callable or sequence, optional
        ``masks[f]`` (or ``masks(f)``): the animal's silhouette in video frame
        ``f`` as a bool ``(h, w)`` array. Without it only appearance and bone
        lengths are used.
    frames : iterable of int, optional
        Video frames to refine (default: every frame of the first joint's
        track with a key frame before and after it; with ``distinct``, the
        first frame of each picture).
    distinct : DistinctFrames, optional
        Repeated pictures: time is counted in pictures, and the answer is
        written to every video frame of the picture.
    options : dict, optional
        Overrides of :data:`LEG_REFINE`.

    Returns
    -------
    pandas.DataFrame
        One row per chain and refined picture: ``chain, frame, moved`` (mean
        px the joints moved), ``ncc`` (mean NCC at the answer), ``kept`` (True
        where the chain fell back to its estimate).
    """
    from .keypoints import KeypointTrack

    o = _options(options)
    tracks = list(tracks.values()) if isinstance(tracks, dict) else list(tracks)
    for t in tracks:
        if not isinstance(t, KeypointTrack):
            raise TypeError(f"expected KeypointTrack; got {type(t).__name__}")
    tracks = {t.name: t for t in tracks}
    if anchors is None:
        anchors = HORSE10_ANCHORS if chains is None else ()
    anchors = set(anchors)
    chains = HORSE10_LEGS if chains is None else dict(chains)
    chains = {c: tuple(js) for c, js in chains.items() if all(j in tracks for j in js)}
    if not chains:
        return pd.DataFrame(columns=["chain", "frame", "moved", "ncc", "kept"])
    n = len(video)
    if distinct is not None:
        pic = np.asarray(distinct.group)
        firsts = np.asarray(distinct.first)
    else:
        pic = np.arange(n)
        firsts = np.arange(n)
    if frames is None:
        frames = firsts
    frames = sorted({int(f) for f in frames})
    greys: dict = {}
    sd_cache: dict = {}
    tmpl_cache: dict = {}

    def sd(f):
        if masks is None:
            return None
        if f not in sd_cache:
            m = masks(f) if callable(masks) else masks[f]
            sd_cache[f] = signed_distance(m)
        return sd_cache[f]

    def templates(name, f):
        if (name, f) not in tmpl_cache:
            tmpl_cache[(name, f)] = _templates(_grey(video, f, greys), tracks[name].points[f],
                                               o["patch"], o["angles"])
        return tmpl_cache[(name, f)]

    new: dict = {name: {} for js in chains.values() for name in js if name not in anchors}
    rows = []
    for f in frames:
        problems = []
        for cname, joints in chains.items():
            pr = _chain_problem(video, tracks, joints, anchors, f, pic, o, greys, sd, templates)
            if pr is not None:
                problems.append((cname, joints) + pr)
        # solve alone, then again from the cheapest chain on with the joints already placed
        # made expensive for the others (two legs must not take the same leg in the picture)
        alone = [chain_viterbi(un, ca, ln, o["sigma_bone"])[1] for _, _, un, ca, _, ln, _
                 in problems]
        placed: list = []
        for i in np.argsort(alone, kind="stable"):
            cname, joints, unaries, cands, nccs, lengths, prior = problems[i]
            if placed and o["w_exclusive"] > 0:
                pts = np.array(placed)
                unaries = [u if joints[j] in anchors else u + o["w_exclusive"] * np.exp(
                    -(np.linalg.norm(cands[j][:, None] - pts[None], axis=-1) ** 2).min(1)
                    / (2 * o["exclusive_px"] ** 2)) for j, u in enumerate(unaries)]
            pick, _ = chain_viterbi(unaries, cands, lengths, o["sigma_bone"])
            pos = np.array([cands[j][k] for j, k in enumerate(pick)])
            placed += [pos[j] for j in range(len(joints)) if joints[j] not in anchors]
            score = float(np.mean([nccs[j][k] for j, k in enumerate(pick)
                                   if joints[j] not in anchors]))
            kept = score < o["min_ncc"]
            if not kept:
                for j, name in enumerate(joints):
                    if name in anchors or tracks[name].status[f] == FrameStatus.USER:
                        continue
                    new[name][f] = (pos[j], float(np.clip(nccs[j][pick[j]], 0, 1)))
            rows.append((cname, int(f), float(np.linalg.norm(pos - prior, axis=1).mean()),
                         score, bool(kept)))
    for name, per in new.items():
        if not per:
            continue
        t = tracks[name]
        out_f, out_p, out_c = [], [], []
        for f, (p, c) in per.items():
            same = np.flatnonzero((pic == pic[f]) & (t.status != FrameStatus.USER))
            for g in same:
                out_f.append(int(g))
                out_p.append(p)
                out_c.append(c)
        fr = np.array(out_f)
        status = t.status[fr].copy()
        t._write_frames(fr, np.array(out_p), FrameStatus.TRACKED, "refine_chains",
                        confidence=np.array(out_c), fb_error=np.nan, ncc=np.array(out_c))
        t.status[fr] = status
    return pd.DataFrame(rows, columns=["chain", "frame", "moved", "ncc", "kept"])


def _similarity(p0, p1, q0, q1):
    """The 2-D similarity (rotation, scale, shift) taking ``p0 -> q0`` and ``p1 -> q1``.

    Returns a function of ``(n, 2)`` points.
    """
    p0, p1, q0, q1 = (np.asarray(v, dtype=np.float64) for v in (p0, p1, q0, q1))
    dp, dq = p1 - p0, q1 - q0
    den = float(dp @ dp)
    if den < 1e-12:
        return lambda x: np.asarray(x, float) - p0 + q0
    a = (dp[0] * dq[0] + dp[1] * dq[1]) / den  # s cos
    b = (dp[0] * dq[1] - dp[1] * dq[0]) / den  # s sin
    rot = np.array([[a, -b], [b, a]])
    return lambda x: (np.asarray(x, float) - p0) @ rot.T + q0


def carry_contour(contour_a, contour_b, ends_a, ends_b, ends, u: float) -> np.ndarray:
    """A contour between two key frames, carried by the two keypoints it runs between.

    Each key frame's contour is moved by the similarity that takes its two
    keypoints (e.g. the knee and the hoof) to where they are in this frame,
    and the two are blended by time.

    Parameters
    ----------
    contour_a, contour_b : array_like, shape (n, 2)
        The contour at the key frames before and after, px.
    ends_a, ends_b : array_like, shape (2, 2)
        The two keypoints at those key frames, px.
    ends : array_like, shape (2, 2)
        The two keypoints in this frame (e.g. from :func:`refine_chains`), px.
    u : float
        Time between the key frames, 0 at ``a`` and 1 at ``b``.

    Returns
    -------
    ndarray, shape (n, 2)
    """
    ca, cb = np.asarray(contour_a, float), np.asarray(contour_b, float)
    if ca.shape != cb.shape or ca.ndim != 2 or ca.shape[1] != 2:
        raise ValueError(f"contours must both be (n, 2); got {ca.shape} and {cb.shape}")
    ea, eb, e = (np.asarray(v, float).reshape(2, 2) for v in (ends_a, ends_b, ends))
    if not 0.0 <= u <= 1.0:
        raise ValueError(f"u must be in [0, 1]; got {u!r}")
    ta = _similarity(ea[0], ea[1], e[0], e[1])
    tb = _similarity(eb[0], eb[1], e[0], e[1])
    return (1.0 - u) * ta(ca) + u * tb(cb)


def snap_to_outline(points, mask, *, max_dist: float = 10.0, closed: bool = False
                    ) -> np.ndarray:
    """Move contour points onto the silhouette's outline where it is near.

    Each point within ``max_dist`` px of the outline goes to the nearest
    outline pixel (boundary pixel centre, holes included); the others stay. If
    the snapped contour would cross itself, the points are returned unchanged.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Contour points, px.
    mask : ndarray of bool, shape (h, w)
        The silhouette.
    max_dist : float
        Farthest a point is moved, px.
    closed : bool
        The contour is a loop (for the self-crossing check).

    Returns
    -------
    ndarray, shape (n, 2)
    """
    from scipy.spatial import cKDTree

    from .contour import self_crossings

    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must be (n, 2); got {p.shape}")
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"mask must be (h, w); got shape {m.shape}")
    cs, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return p.copy()
    edge = np.concatenate([c[:, 0, :] for c in cs]).astype(np.float64) + 0.5
    d, i = cKDTree(edge).query(p)
    out = np.where((d <= max_dist)[:, None], edge[i], p)
    if self_crossings(out, closed=closed).size:
        return p.copy()
    return out
