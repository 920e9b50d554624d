"""Compiled building blocks shared by the pull methods (numba, no Python objects).

Conventions: ``rest`` ``(n, 4, 4)`` rest transforms, ``parents`` ``(n,)``,
``axes`` ``(3,)`` Euler axis indices (0=X, 1=Y, 2=Z) of the intrinsic
sequence, ``world`` ``(n, 4, 4)`` scratch world transforms. Segments are in
depth-first order, so the descendants of ``i`` are ``i .. subtree_end[i]-1``.

Camera vector ``cam = (f, cx, cy, d)``: orthographic when ``d`` is ``inf``
(``f`` is then the scale in pixels per metre), else a pinhole at distance
``d`` on +Z with focal length ``f`` pixels.
"""

from __future__ import annotations

import numba
import numpy as np

# numba caches a kernel by its own file only: after changing these two in
# limits.py, delete this package's __pycache__/*.nbi and *.nbc
from fauna_nb.model.limits import _euler_angles, _wrap_near

PLANE = 1
XAXIS = 2
OUT = 16
TRANSLATE = 32


@numba.njit(cache=True, nogil=True)
def elementary(axis, a, out):  # pragma: no cover - compiled
    c = np.cos(a)
    s = np.sin(a)
    for r in range(3):
        for k in range(3):
            out[r, k] = 0.0
    out[axis, axis] = 1.0
    i = (axis + 1) % 3
    j = (axis + 2) % 3
    out[i, i] = c
    out[j, j] = c
    out[i, j] = -s
    out[j, i] = s


@numba.njit(cache=True, nogil=True)
def matmul3(a, b, out):  # pragma: no cover - compiled
    for r in range(3):
        for c in range(3):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]


@numba.njit(cache=True, nogil=True)
def euler_into(ang, axes, out, e, t):  # pragma: no cover - compiled
    """Rotation of intrinsic Euler angles ``ang`` into ``out`` (``e``, ``t``: 3x3 scratch)."""
    elementary(axes[0], ang[0], out)
    for k in range(1, 3):
        elementary(axes[k], ang[k], e)
        matmul3(out, e, t)
        for r in range(3):
            for c in range(3):
                out[r, c] = t[r, c]


@numba.njit(cache=True, nogil=True)
def euler_matrix(ang, axes, out):  # pragma: no cover - compiled
    e = np.empty((3, 3))
    t = np.empty((3, 3))
    euler_into(ang, axes, out, e, t)


@numba.njit(cache=True, nogil=True)
def euler_from(m, axes, ref, out):  # pragma: no cover - compiled
    """Intrinsic Tait-Bryan angles of ``m``; first and last wrapped near ``ref``.

    At gimbal lock the last angle is kept at ``ref[2]`` and the first takes the rest.
    """
    a, b, c, sign, sb = _euler_angles(m, axes)
    if abs(sb) > 1.0 - 1e-12:
        a -= ref[2] * sign * sb
        c = ref[2]
    else:
        c = _wrap_near(c, ref[2])
    a = _wrap_near(a, ref[0])
    out[0] = a
    out[1] = b
    out[2] = c


@numba.njit(cache=True, nogil=True)
def segment_world(rest, parents, axes, angles, root_t, world, i, rot, e, t):  # pragma: no cover
    """World transform of segment ``i`` from its parent's (``rot``, ``e``, ``t``: 3x3 scratch)."""
    euler_into(angles[i], axes, rot, e, t)
    p = parents[i]
    if p < 0:
        for r in range(3):
            for c in range(3):
                world[i, r, c] = (rest[i, r, 0] * rot[0, c] + rest[i, r, 1] * rot[1, c]
                                  + rest[i, r, 2] * rot[2, c])
            world[i, r, 3] = rest[i, r, 3] + root_t[r]
    else:
        # loc = rest[i, :3, :3] rot, then world = world[p] [loc | rest[i, :3, 3]]
        for r in range(3):
            for c in range(3):
                t[r, c] = (rest[i, r, 0] * rot[0, c] + rest[i, r, 1] * rot[1, c]
                           + rest[i, r, 2] * rot[2, c])
        for r in range(3):
            for c in range(3):
                world[i, r, c] = (world[p, r, 0] * t[0, c] + world[p, r, 1] * t[1, c]
                                  + world[p, r, 2] * t[2, c])
            world[i, r, 3] = (world[p, r, 0] * rest[i, 0, 3] + world[p, r, 1] * rest[i, 1, 3]
                              + world[p, r, 2] * rest[i, 2, 3] + world[p, r, 3])
    world[i, 3, 0] = 0.0
    world[i, 3, 1] = 0.0
    world[i, 3, 2] = 0.0
    world[i, 3, 3] = 1.0


@numba.njit(cache=True, nogil=True)
def fk_range(rest, parents, axes, angles, root_t, world, i0, i1):  # pragma: no cover
    """World transforms of segments ``i0 .. i1-1`` (their parents must be current)."""
    rot = np.empty((3, 3))
    e = np.empty((3, 3))
    t = np.empty((3, 3))
    for i in range(i0, i1):
        segment_world(rest, parents, axes, angles, root_t, world, i, rot, e, t)


@numba.njit(cache=True, nogil=True)
def rigid_subtree(world, i0, i1, G, o):  # pragma: no cover - compiled
    """Apply the rotation ``G`` about the point ``o`` to the transforms ``i0 .. i1-1``.

    Used after one joint of an articulated chain changed: its descendants move
    rigidly with it, which is much cheaper than forward kinematics.
    """
    for k in range(i0, i1):
        for c in range(3):
            x = world[k, 0, c]
            y = world[k, 1, c]
            z = world[k, 2, c]
            for r in range(3):
                world[k, r, c] = G[r, 0] * x + G[r, 1] * y + G[r, 2] * z
        x = world[k, 0, 3] - o[0]
        y = world[k, 1, 3] - o[1]
        z = world[k, 2, 3] - o[2]
        for r in range(3):
            world[k, r, 3] = o[r] + G[r, 0] * x + G[r, 1] * y + G[r, 2] * z


@numba.njit(cache=True, nogil=True)
def pre_joint(rest, parents, root_t, world, i, P, origin):  # pragma: no cover - compiled
    """Rotation ``P`` (world <- frame before the joint rotation) and joint origin of ``i``."""
    p = parents[i]
    if p < 0:
        for r in range(3):
            for c in range(3):
                P[r, c] = rest[i, r, c]
            origin[r] = rest[i, r, 3] + root_t[r]
    else:
        for r in range(3):
            for c in range(3):
                P[r, c] = (
                    world[p, r, 0] * rest[i, 0, c]
                    + world[p, r, 1] * rest[i, 1, c]
                    + world[p, r, 2] * rest[i, 2, c]
                )
            origin[r] = (
                world[p, r, 0] * rest[i, 0, 3]
                + world[p, r, 1] * rest[i, 1, 3]
                + world[p, r, 2] * rest[i, 2, 3]
                + world[p, r, 3]
            )


@numba.njit(cache=True, nogil=True)
def anchor_world(world, seg, local, out):  # pragma: no cover - compiled
    for r in range(3):
        out[r] = (
            world[seg, r, 0] * local[0]
            + world[seg, r, 1] * local[1]
            + world[seg, r, 2] * local[2]
            + world[seg, r, 3]
        )


@numba.njit(cache=True, nogil=True)
def project(cam, p, out):  # pragma: no cover - compiled
    if np.isinf(cam[3]):
        k = cam[0]
    else:
        k = cam[0] / (cam[3] - p[2])
    out[0] = cam[1] + k * p[0]
    out[1] = cam[2] - k * p[1]


@numba.njit(cache=True, nogil=True)
def camera_jacobian(cam, p, out):  # pragma: no cover - compiled
    """d pixel / d world point, ``out`` (2, 3)."""
    if np.isinf(cam[3]):
        out[0, 0] = cam[0]
        out[0, 1] = 0.0
        out[0, 2] = 0.0
        out[1, 0] = 0.0
        out[1, 1] = -cam[0]
        out[1, 2] = 0.0
    else:
        w = cam[3] - p[2]
        k = cam[0] / w
        out[0, 0] = k
        out[0, 1] = 0.0
        out[0, 2] = k * p[0] / w
        out[1, 0] = 0.0
        out[1, 1] = -k
        out[1, 2] = -k * p[1] / w


@numba.njit(cache=True, nogil=True)
def target_at_depth(cam, target0, z, out):  # pragma: no cover - compiled
    """World point of a contour vertex on its viewing ray at depth ``z``.

    ``target0`` is the vertex unprojected onto the plane ``Z = 0``.
    """
    if np.isinf(cam[3]):
        f = 1.0
    else:
        f = (cam[3] - z) / cam[3]
    out[0] = target0[0] * f
    out[1] = target0[1] * f
    out[2] = z


@numba.njit(cache=True, nogil=True)
def mean_residual(world, pseg, plocal, target_px, weight, cam):  # pragma: no cover - compiled
    a = np.empty(3)
    q = np.empty(2)
    tot = 0.0
    wsum = 0.0
    for j in range(pseg.shape[0]):
        if weight[j] <= 0.0:
            continue
        anchor_world(world, pseg[j], plocal[j], a)
        project(cam, a, q)
        dx = q[0] - target_px[j, 0]
        dy = q[1] - target_px[j, 1]
        tot += weight[j] * np.sqrt(dx * dx + dy * dy)
        wsum += weight[j]
    if wsum == 0.0:
        return 0.0
    return tot / wsum


@numba.njit(cache=True, nogil=True)
def axis_angle_matrix(u, delta, out):  # pragma: no cover - compiled
    """Rotation by ``delta`` about the unit axis ``u`` (Rodrigues) into ``out`` (3x3)."""
    x = u[0]
    y = u[1]
    z = u[2]
    c = np.cos(delta)
    s = np.sin(delta)
    C = 1.0 - c
    out[0, 0] = c + x * x * C
    out[0, 1] = x * y * C - z * s
    out[0, 2] = x * z * C + y * s
    out[1, 0] = y * x * C + z * s
    out[1, 1] = c + y * y * C
    out[1, 2] = y * z * C - x * s
    out[2, 0] = z * x * C - y * s
    out[2, 1] = z * y * C + x * s
    out[2, 2] = c + z * z * C


@numba.njit(cache=True, nogil=True)
def rotate_joint_about(rest, parents, axes, angles, root_t, world, i, u, delta, lower, upper):
    """Rotate segment ``i`` by ``delta`` about the world axis ``u`` through its joint.

    The new joint rotation is ``P^T R_u(delta) P Rot`` expressed back in Euler
    angles (wrapped near the old ones) and clipped to the box limits.
    """  # pragma: no cover - compiled
    P = np.empty((3, 3))
    o = np.empty(3)
    pre_joint(rest, parents, root_t, world, i, P, o)
    # axis in the pre-joint frame
    ul = np.empty(3)
    for r in range(3):
        ul[r] = P[0, r] * u[0] + P[1, r] * u[1] + P[2, r] * u[2]
    n = np.sqrt(ul[0] ** 2 + ul[1] ** 2 + ul[2] ** 2)
    if n == 0.0:
        return
    ul /= n
    Ru = np.empty((3, 3))
    axis_angle_matrix(ul, delta, Ru)
    R = np.empty((3, 3))
    euler_matrix(angles[i], axes, R)
    M = np.empty((3, 3))
    matmul3(Ru, R, M)
    e = np.empty(3)
    euler_from(M, axes, angles[i], e)
    for k in range(3):
        v = e[k]
        if v < lower[i, k]:
            v = lower[i, k]
        elif v > upper[i, k]:
            v = upper[i, k]
        angles[i, k] = v


@numba.njit(cache=True, nogil=True)
def mirror_pairs(rest, parents, pairs):  # pragma: no cover - compiled
    """Corresponding joints of mirror-image sibling subtrees (left/right limbs).

    Two children of one segment form a bilateral pair when their subtrees
    have the same size and, in the rest posture, the second one's joints are
    the first one's reflected across one plane (within 10 % of the subtrees'
    size; single joints do not count). The pair's representative joints are the first ones, in
    depth-first order, that do not coincide (a BVH ``LHipJoint`` starts at the
    pelvis; its child ``LeftUpLeg`` does not).

    Parameters
    ----------
    rest : ndarray, shape (n, 4, 4)
    parents : ndarray of int, shape (n,)
    pairs : ndarray of int, shape (n, 3)
        Output rows ``(left joint, right joint, subtree size)``.

    Returns
    -------
    int
        Number of pairs found (rows of ``pairs`` written).
    """
    n = parents.shape[0]
    pos = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    for i in range(n):
        p = parents[i]
        for r in range(3):
            if p < 0:
                pos[i, r] = rest[i, r, 3]
                for c in range(3):
                    rot[i, r, c] = rest[i, r, c]
            else:
                pos[i, r] = (pos[p, r] + rot[p, r, 0] * rest[i, 0, 3] + rot[p, r, 1] * rest[i, 1, 3]
                             + rot[p, r, 2] * rest[i, 2, 3])
                for c in range(3):
                    rot[i, r, c] = (rot[p, r, 0] * rest[i, 0, c] + rot[p, r, 1] * rest[i, 1, c]
                                    + rot[p, r, 2] * rest[i, 2, c])
    size = np.ones(n, dtype=np.int64)
    for i in range(n - 1, 0, -1):
        if parents[i] >= 0:
            size[parents[i]] += size[i]
    scale = 0.0
    for i in range(n):
        for r in range(3):
            scale = max(scale, abs(pos[i, r] - pos[0, r]))
    eps = 1e-6 * max(scale, 1e-12)
    count = 0
    for i in range(1, n):
        for j in range(i + 1, n):
            if parents[j] != parents[i] or size[j] != size[i] or size[i] < 2:
                continue
            L = size[i]
            k0 = -1
            for k in range(L):
                d = 0.0
                for r in range(3):
                    d += (pos[i + k, r] - pos[j + k, r]) ** 2
                if np.sqrt(d) > eps:
                    k0 = k
                    break
            if k0 < 0:
                continue
            m = np.empty(3)
            mid = np.empty(3)
            nm = 0.0
            for r in range(3):
                m[r] = pos[i + k0, r] - pos[j + k0, r]
                mid[r] = 0.5 * (pos[i + k0, r] + pos[j + k0, r])
                nm += m[r] * m[r]
            nm = np.sqrt(nm)
            for r in range(3):
                m[r] /= nm
            extent = nm
            for k in range(L):
                d = 0.0
                for r in range(3):
                    d += (pos[i + k, r] - pos[i, r]) ** 2
                extent = max(extent, np.sqrt(d))
            ok = True
            for k in range(L):
                h = 0.0
                for r in range(3):
                    h += (pos[i + k, r] - mid[r]) * m[r]
                err = 0.0
                for r in range(3):
                    err += (pos[i + k, r] - 2.0 * h * m[r] - pos[j + k, r]) ** 2
                if np.sqrt(err) > 0.1 * extent:
                    ok = False
                    break
            if ok:
                pairs[count, 0] = i + k0
                pairs[count, 1] = j + k0
                pairs[count, 2] = L
                count += 1
    return count


@numba.njit(cache=True, nogil=True)
def lateral_axis(world, pairs, n_pairs, out):  # pragma: no cover - compiled
    """The body's left-right axis in world coordinates, from its mirror pairs.

    The mean of the unit vectors between the joints of each pair
    (:func:`mirror_pairs`), weighted by the pairs' subtree sizes (limbs
    count more than eyes), signs aligned with the first pair. It is the
    normal of the sagittal plane, in which legs and arms swing. Falls back
    to the image normal (+Z) without pairs; ``out`` (3) is written.

    Returns
    -------
    bool
        Whether an axis was found.
    """
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    for k in range(n_pairs):
        i = pairs[k, 0]
        j = pairs[k, 1]
        d0 = world[i, 0, 3] - world[j, 0, 3]
        d1 = world[i, 1, 3] - world[j, 1, 3]
        d2 = world[i, 2, 3] - world[j, 2, 3]
        nd = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if nd == 0.0:
            continue
        w = pairs[k, 2] / nd
        if k == 0:
            f0, f1, f2 = d0, d1, d2
        elif d0 * f0 + d1 * f1 + d2 * f2 < 0.0:
            w = -w
        out[0] += w * d0
        out[1] += w * d1
        out[2] += w * d2
    nrm = np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2)
    if nrm < 1e-12:
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 1.0
        return False
    for r in range(3):
        out[r] /= nrm
    if out[2] < 0.0:  # the same sense as the image normal (the axes are sign-free)
        for r in range(3):
            out[r] = -out[r]
    return True
