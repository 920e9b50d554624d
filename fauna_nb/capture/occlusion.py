"""Occlusion of anchors by the bone volumes (a depth test on the CPU).

This is the paper's frame-buffer test done by ray casting: an anchor is
visible when, at its pixel, the surface seen is its own segment's. The
viewing ray through the anchor (parallel to -Z for an orthographic camera,
from the pinhole for a perspective one) is intersected with every bone
volume; the reference is the first hit of the anchor's own volume (or the
anchor itself when that ray misses it or the anchor lies in front of it), and
the anchor is hidden when another segment's volume is hit more than ``tol``
before the reference. Anchors inside their own volume (on its long axis) are
therefore visible when their segment is the one seen. With
``exclude="adjacent"`` the parent's and children's volumes, which overlap at
the joints, never hide an anchor.

Volumes (:class:`fauna_nb.model.BoneVolume`) are intersected exactly: an
ellipsoid by the quadratic of the ray in its scaled frame, a capsule as the
nearest of its cylinder side and its two spherical caps.
"""

from __future__ import annotations

import numba
import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.skeleton import Skeleton

__all__ = ["hidden_anchors", "volume_arrays"]

_FAR = 1.0e3  # metres: length of the ray for an orthographic camera


def volume_arrays(skeleton: Skeleton) -> np.ndarray:
    """Bone volumes as an array ``(n_segments, 5)``: shape code, rx, ry, z0, z1.

    Shape code 0 = no volume, 1 = ellipsoid, 2 = capsule; ``z0``, ``z1`` in
    metres along the local z axis.
    """
    out = np.zeros((skeleton.n_segments, 5))
    for i, s in enumerate(skeleton.segments):
        v = s.volume
        if v is None:
            continue
        out[i] = (
            1.0 if v.shape == "ellipsoid" else 2.0,
            v.radius_x,
            v.radius_y,
            v.start * s.length,
            v.end * s.length,
        )
    return out


@numba.njit(cache=True, nogil=True)
def _first_hit(code, rx, ry, z0, z1, o, d):  # pragma: no cover - compiled
    """Smallest ``t >= 0`` with ``o + t d`` on the volume (local frame, |d| = 1); inf if none."""
    best = np.inf
    if code == 1.0:
        hz = max(0.5 * (z1 - z0), 1e-9)
        zc = 0.5 * (z0 + z1)
        ox = o[0] / rx
        oy = o[1] / ry
        oz = (o[2] - zc) / hz
        dx = d[0] / rx
        dy = d[1] / ry
        dz = d[2] / hz
        A = dx * dx + dy * dy + dz * dz
        B = 2.0 * (ox * dx + oy * dy + oz * dz)
        C = ox * ox + oy * oy + oz * oz - 1.0
        disc = B * B - 4.0 * A * C
        if disc >= 0.0 and A > 0.0:
            sq = np.sqrt(disc)
            ta = (-B - sq) / (2.0 * A)
            tb = (-B + sq) / (2.0 * A)
            if ta >= 0.0:
                best = ta
            elif tb >= 0.0:
                best = 0.0  # the origin is inside
        return best
    r = max(rx, ry)
    # cylinder side
    a = d[0] * d[0] + d[1] * d[1]
    b = 2.0 * (o[0] * d[0] + o[1] * d[1])
    c = o[0] * o[0] + o[1] * o[1] - r * r
    if a > 1e-15:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            t = (-b - np.sqrt(disc)) / (2.0 * a)
            if t >= 0.0:
                z = o[2] + t * d[2]
                if z0 <= z <= z1:
                    best = t
    # end caps (spheres)
    for zc in (z0, z1):
        px = o[0]
        py = o[1]
        pz = o[2] - zc
        bb = px * d[0] + py * d[1] + pz * d[2]
        cc = px * px + py * py + pz * pz - r * r
        disc = bb * bb - cc
        if disc >= 0.0:
            t = -bb - np.sqrt(disc)
            if 0.0 <= t < best:
                best = t
    return best


@numba.njit(cache=True, nogil=True)
def _segment_hit(world, vol, i, o, d, ol, dl):  # pragma: no cover - compiled
    """First hit of the ray ``o + t d`` (world) with segment ``i``'s volume; ``ol``, ``dl``
    are scratch for the ray in the segment's frame."""
    for r in range(3):
        ol[r] = 0.0
        dl[r] = 0.0
        for k in range(3):
            ol[r] += world[i, k, r] * (o[k] - world[i, k, 3])
            dl[r] += world[i, k, r] * d[k]
    return _first_hit(vol[i, 0], vol[i, 1], vol[i, 2], vol[i, 3], vol[i, 4], ol, dl)


@numba.njit(cache=True, nogil=True)
def _hidden_kernel(world, vol, parents, pts, pseg, cam_d, adjacent, tol, out):  # pragma: no cover
    n = world.shape[0]
    m = pts.shape[0]
    o = np.empty(3)
    d = np.empty(3)
    ol = np.empty(3)
    dl = np.empty(3)
    for j in range(m):
        out[j] = False
        a = pts[j]
        # ray from the camera side toward the anchor
        if np.isinf(cam_d):
            o[0] = a[0]
            o[1] = a[1]
            o[2] = a[2] + _FAR
            d[0] = 0.0
            d[1] = 0.0
            d[2] = -1.0
            t_anchor = _FAR
        else:
            o[0] = 0.0
            o[1] = 0.0
            o[2] = cam_d
            t_anchor = np.sqrt(a[0] ** 2 + a[1] ** 2 + (a[2] - cam_d) ** 2)
            for r in range(3):
                d[r] = (a[r] - o[r]) / t_anchor
        s = pseg[j]
        t_ref = t_anchor
        if s >= 0 and vol[s, 0] != 0.0:
            t_own = _segment_hit(world, vol, s, o, d, ol, dl)
            if t_own < t_ref:
                t_ref = t_own
        for i in range(n):
            code = vol[i, 0]
            if code == 0.0 or i == s:
                continue
            if adjacent and s >= 0 and (parents[s] == i or parents[i] == s):
                continue
            t = _segment_hit(world, vol, i, o, d, ol, dl)
            if t < t_ref - tol:
                out[j] = True
                break


def hidden_anchors(
    skeleton: Skeleton,
    state,
    anchor_points_world,
    anchor_segments,
    camera,
    *,
    exclude: str = "self",
    tol: float = 0.005,
) -> np.ndarray:
    """Which anchors are hidden behind another segment's bone volume.

    Parameters
    ----------
    skeleton : Skeleton
        Segments with :class:`~fauna_nb.model.BoneVolume` (segments without a
        volume hide nothing).
    state : Pose, (rotations, root_translation) or ndarray (n_segments, 4, 4)
        The pose, or its world transforms from :func:`forward_kinematics`.
    anchor_points_world : array_like, shape (m, 3)
        World positions of the anchors in this pose, metres.
    anchor_segments : array_like of int, shape (m,)
        Anchoring segment of each point (-1 for world anchors: never excluded).
    camera : OrthographicCamera or PerspectiveCamera
    exclude : {"self", "adjacent"}
        Volumes that cannot hide a point: only its own (default, the paper's
        frame-buffer test), or also its parent's and children's.
    tol : float
        Depth tolerance, metres: a volume hides the point only if its surface
        is more than ``tol`` nearer the camera than the reference.

    Returns
    -------
    ndarray of bool, shape (m,)
    """
    if exclude not in ("adjacent", "self"):
        raise ValueError(f"exclude must be 'adjacent' or 'self', got {exclude!r}")
    if isinstance(state, np.ndarray) and state.shape == (skeleton.n_segments, 4, 4):
        world = np.ascontiguousarray(state, dtype=float)
    else:
        world = forward_kinematics(skeleton, state)
    pts = np.ascontiguousarray(anchor_points_world, dtype=float)
    seg = np.ascontiguousarray(anchor_segments, dtype=np.int64)
    if pts.ndim != 2 or pts.shape[1] != 3 or seg.shape != (pts.shape[0],):
        raise ValueError(
            f"anchor points must be (m, 3) with (m,) segments, got {pts.shape} and {seg.shape}"
        )
    cam_d = float(getattr(camera, "distance", np.inf)) if camera.kind == "perspective" else np.inf
    out = np.zeros(pts.shape[0], dtype=bool)
    _hidden_kernel(
        world, volume_arrays(skeleton), np.ascontiguousarray(skeleton.parents, dtype=np.int64),
        pts, seg, cam_d, exclude == "adjacent", float(tol), out,
    )
    return out
