"""Camera motion: recover the image motion of the world and remove it.

Two sources of the world's 2D motion, both as per-frame similarity transforms
``(n_frames, 2, 3)`` mapping reference-frame pixels to the frame's pixels
(``x' = A @ [x, y, 1]``):

* background contours anchored to the *world* pseudo-segment (paper,
  section 5.3): :func:`world_motion_from_tracks`;
* background features: ORB key points matched between consecutive frames,
  a RANSAC similarity fit (OpenCV ``estimateAffinePartial2D``), chained to
  the reference frame: :func:`world_motion_from_frames`.

:func:`remove_camera_motion` maps the subject's tracks back into the
reference frame's image, so the pull sees a static camera.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "camera_shift_from_stance",
    "invert_similarity",
    "remove_camera_motion",
    "similarity_from_points",
    "world_motion_from_frames",
    "world_motion_from_tracks",
]


def similarity_from_points(src, dst, weights=None) -> np.ndarray:
    """Least-squares similarity (rotation, uniform scale, translation) ``src -> dst``.

    Parameters
    ----------
    src, dst : array_like, shape (k, 2)
        Corresponding points (pixels); rows with NaN are ignored.
    weights : array_like, shape (k,), optional

    Returns
    -------
    ndarray, shape (2, 3)
        ``dst ~ A[:, :2] @ src + A[:, 2]``. Identity if fewer than 2 points.
    """
    s = np.asarray(src, dtype=float)
    d = np.asarray(dst, dtype=float)
    if s.shape != d.shape or s.ndim != 2 or s.shape[1] != 2:
        raise ValueError(f"src and dst must both be (k, 2), got {s.shape} and {d.shape}")
    w = np.ones(len(s)) if weights is None else np.asarray(weights, dtype=float).copy()
    ok = np.all(np.isfinite(s), axis=1) & np.all(np.isfinite(d), axis=1) & (w > 0)
    if ok.sum() < 2:
        return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    s, d, w = s[ok], d[ok], w[ok] / w[ok].sum()
    ms = w @ s
    md = w @ d
    s0 = s - ms
    d0 = d - md
    # complex-number form: d0 ~ z * s0, z = a + i b
    a = np.sum(w * (s0[:, 0] * d0[:, 0] + s0[:, 1] * d0[:, 1]))
    b = np.sum(w * (s0[:, 0] * d0[:, 1] - s0[:, 1] * d0[:, 0]))
    den = np.sum(w * (s0**2).sum(axis=1))
    a, b = (a / den, b / den) if den > 0 else (1.0, 0.0)
    M = np.array([[a, -b], [b, a]])
    return np.concatenate([M, (md - M @ ms)[:, None]], axis=1)


def invert_similarity(A) -> np.ndarray:
    """Inverse of one ``(2, 3)`` or many ``(..., 2, 3)`` transforms."""
    A = np.asarray(A, dtype=float)
    M = np.linalg.inv(A[..., :2])
    t = -np.einsum("...ij,...j->...i", M, A[..., 2])
    return np.concatenate([M, t[..., None]], axis=-1)


def world_motion_from_tracks(tracks, reference) -> np.ndarray:
    """Per-frame similarity from background vertices' reference positions to the tracks.

    Parameters
    ----------
    tracks : array_like, shape (n_frames, k, 2)
        Background contour vertices per frame, pixels (NaN where absent).
    reference : array_like, shape (k, 2)
        Their pixel positions in the reference (anchor) frame, e.g. the
        projections of their world anchors.

    Returns
    -------
    ndarray, shape (n_frames, 2, 3)
    """
    tr = np.asarray(tracks, dtype=float)
    ref = np.asarray(reference, dtype=float)
    if tr.ndim != 3 or tr.shape[2] != 2 or ref.shape != tr.shape[1:]:
        raise ValueError(
            f"tracks must be (n_frames, k, 2) and reference (k, 2), got {tr.shape} and {ref.shape}"
        )
    return np.stack([similarity_from_points(ref, tr[f]) for f in range(tr.shape[0])])


def remove_camera_motion(tracks, transforms) -> np.ndarray:
    """Map tracks into the reference frame's image: ``x_ref = A_f^-1 x_f``.

    Parameters
    ----------
    tracks : array_like, shape (n_frames, n, 2)
    transforms : array_like, shape (n_frames, 2, 3)
        Reference -> frame similarities (from the ``world_motion_*`` functions).

    Returns
    -------
    ndarray, shape (n_frames, n, 2)
    """
    tr = np.asarray(tracks, dtype=float)
    A = np.asarray(transforms, dtype=float)
    if tr.ndim != 3 or A.shape != (tr.shape[0], 2, 3):
        raise ValueError(
            f"tracks must be (n_frames, n, 2) with transforms (n_frames, 2, 3), got {tr.shape} "
            f"and {A.shape}"
        )
    inv = invert_similarity(A)
    return np.einsum("fij,fnj->fni", inv[:, :, :2], tr) + inv[:, None, :, 2]


def world_motion_from_frames(
    frames,
    *,
    reference: int = 0,
    mask=None,
    n_features: int = 1000,
    ransac_threshold: float = 2.0,
) -> np.ndarray:
    """Camera (world) motion from background features: ORB + RANSAC.

    Consecutive frames are matched (ORB descriptors, brute-force Hamming
    matching with cross-check), a similarity is fitted by RANSAC
    (``cv2.estimateAffinePartial2D``), and the frame-to-frame transforms are
    chained to the reference frame.

    Parameters
    ----------
    frames : sequence of ndarray, each (H, W) or (H, W, 3) uint8
    reference : int
        Frame whose transform is the identity.
    mask : ndarray (H, W) uint8 or sequence of them, optional
        Where features may be detected (non-zero): the background, e.g.
        everything outside the subject's silhouette.
    n_features : int
        ORB features per frame.
    ransac_threshold : float
        RANSAC inlier threshold, pixels.

    Returns
    -------
    ndarray, shape (n_frames, 2, 3)
        Reference -> frame similarities; identity where a fit failed.
    """
    import cv2

    imgs = [np.asarray(f) for f in frames]
    if not imgs:
        raise ValueError("frames must not be empty")
    if not 0 <= reference < len(imgs):
        raise ValueError(f"reference must be in 0..{len(imgs) - 1}, got {reference}")
    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) if f.ndim == 3 else f for f in imgs]
    if any(g.dtype != np.uint8 for g in grey):
        raise TypeError("frames must be uint8 images")
    masks = mask if isinstance(mask, (list, tuple)) else [mask] * len(grey)
    orb = cv2.ORB_create(nfeatures=int(n_features))
    feats = [orb.detectAndCompute(g, m) for g, m in zip(grey, masks, strict=False)]
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    eye = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    step = [eye]  # step[f]: frame f-1 -> frame f
    for f in range(1, len(grey)):
        (k0, d0), (k1, d1) = feats[f - 1], feats[f]
        A = None
        if d0 is not None and d1 is not None and len(k0) >= 3 and len(k1) >= 3:
            matches = matcher.match(d0, d1)
            if len(matches) >= 3:
                p0 = np.float32([k0[m.queryIdx].pt for m in matches])
                p1 = np.float32([k1[m.trainIdx].pt for m in matches])
                A, _ = cv2.estimateAffinePartial2D(
                    p0, p1, method=cv2.RANSAC, ransacReprojThreshold=float(ransac_threshold)
                )
        step.append(eye if A is None else A.astype(float))
    # chain: T[f] maps frame 0 -> frame f
    T = [eye]
    for f in range(1, len(grey)):
        M = np.vstack([step[f], [0, 0, 1]]) @ np.vstack([T[-1], [0, 0, 1]])
        T.append(M[:2])
    T = np.stack(T)
    ref_inv = np.vstack([invert_similarity(T[reference]), [0, 0, 1]])
    return np.stack([(np.vstack([t, [0, 0, 1]]) @ ref_inv)[:2] for t in T])


def camera_shift_from_stance(points, contacts) -> np.ndarray:
    """Image shift of the world from hooves in stance (they stand still on the ground).

    A follow camera keeps the subject in view, so the world slides through the
    image. A hoof on the ground does not move in the world: its image motion
    between two frames in which it is in stance is the camera's (with a
    side-on orthographic camera, a translation). Frames with no hoof in stance
    on both sides of a step (flight) get the mean shift of the steps that
    have one.

    Parameters
    ----------
    points : array_like, shape (n_frames, n_hooves, 2)
        Hoof pixels per frame (NaN where unknown).
    contacts : array_like of bool, shape (n_frames, n_hooves)
        Stance per frame and hoof.

    Returns
    -------
    ndarray, shape (n_frames,  2)
        Cumulative image shift of the world from frame 0, pixels (frame 0 is
        zero); the world point at pixel ``p`` in frame 0 is at ``p + shift[f]``
        in frame ``f``.

    Raises
    ------
    ValueError
        Shapes that do not match, or fewer than 2 frames.
    """
    p = np.asarray(points, dtype=float)
    c = np.asarray(contacts, dtype=bool)
    if p.ndim != 3 or p.shape[2] != 2 or c.shape != p.shape[:2]:
        raise ValueError(f"points must be (n, k, 2) and contacts (n, k); got {p.shape} and "
                         f"{c.shape}")
    n = p.shape[0]
    if n < 2:
        raise ValueError("camera_shift_from_stance needs at least 2 frames")
    steps = np.full((n - 1, 2), np.nan)
    for f in range(n - 1):
        both = c[f] & c[f + 1] & np.all(np.isfinite(p[f]), axis=1) & np.all(
            np.isfinite(p[f + 1]), axis=1)
        if both.any():
            steps[f] = np.mean(p[f + 1, both] - p[f, both], axis=0)
    ok = np.all(np.isfinite(steps), axis=1)
    fill = steps[ok].mean(axis=0) if ok.any() else np.zeros(2)
    steps[~ok] = fill
    return np.vstack([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
