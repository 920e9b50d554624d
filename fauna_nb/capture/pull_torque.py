"""The paper's pull: root translation, virtual torques, out-of-plane rotation.

One sweep adjusts the root translation, then every segment from proximal to
distal (the skeleton's depth-first order); sweeps repeat until the mean
residual stops changing. Each adjustment (see ``docs/pull.md`` for the
derivations):

* **Root translation** (parallel to the image plane): the weighted mean of
  ``c_j - a_j`` over the vertices, with ``a_j`` the anchor's world point and
  ``c_j`` the vertex on its viewing ray at the anchor's depth.
* **Virtual torque** about an axis ``u`` through the segment's joint ``o``:
  with ``q = a - o`` and ``p = c - o`` projected onto the plane normal to
  ``u``, the angle ``phi_j = atan2(u . (q x p), q . p)``; the applied change
  is ``sum w_j |q_j|^2 phi_j / sum w_j |q_j|^2``. ``u`` is the image normal
  (``"plane"``) or the axis of one Euler angle (``"x"``, ``"y"``, ``"z"``,
  which then changes only that angle).
* **Out of the image plane**: rotation by ``beta`` about
  ``v = z x d / |z x d|`` (``d`` the long axis), with the closed form
  ``tan beta = sum w a_z (c_x - a_x) / sum w (a_z^2 + a_x (c_x - a_x))`` in
  the frame whose X axis is the projected long axis (a Newton step; the
  Gauss-Newton denominator ``sum w a_z^2`` is used when the Newton one is not
  positive).
* **Sagittal first** (default, ``sagittal=True``, for skeletons with
  mirror-image limbs): ``"plane"`` turns about the body's left-right axis
  ``n`` (:func:`~fauna_nb.capture._kernels.lateral_axis`, the normal of the
  plane in which legs and arms swing) and ``"out"`` about ``n x d``, both by
  the exact minimiser of the image residual along that one rotation
  (:func:`_axis_step`). In a side view ``n`` is the image normal and this is
  the method above; in an oblique view (limb planes turned from the image
  plane) the image-normal rotations split each swing into an in-image turn
  plus an out-of-plane turn, and when a bone crossed the image plane the
  out-of-plane step mirrored its depth (the 30-degree horse gallop: 9.7 %
  of height before, 5.6 % after; see ``docs/pull.md``).

Joint limits (box limits on the Euler angles) are enforced after every
adjustment. Speed: forward kinematics runs once per sweep; an adjustment
moves its segment's subtree rigidly (see :func:`_rotate_world`), and no array
is allocated inside the sweeps.
"""

from __future__ import annotations

import numba
import numpy as np

from ._kernels import (
    OUT,
    PLANE,
    TRANSLATE,
    XAXIS,
    anchor_world,
    axis_angle_matrix,
    elementary,
    euler_from,
    fk_range,
    lateral_axis,
    matmul3,
    mean_residual,
    mirror_pairs,
    pre_joint,
    rigid_subtree,
    segment_world,
    target_at_depth,
)

__all__ = ["torque_pull_frame"]

#: default relative stop of the sweeps (fraction of the mean residual): with noisy keypoints
#: the residual levels off at the noise, and further sweeps only drift along the nearly
#: unobservable directions (out-of-plane angles, axial twists), away from the prediction
REL_TOLERANCE = 1e-2


@numba.njit(cache=True, nogil=True)
def _vertex(world, pseg, plocal, target0, weight, cam, j, a, c):  # pragma: no cover
    """Weight of vertex ``j``; when positive, its world anchor ``a`` and its contour vertex
    ``c`` at the anchor's depth are written."""
    w = weight[j]
    if w > 0.0:
        anchor_world(world, pseg[j], plocal[j], a)
        target_at_depth(cam, target0[j], a[2], c)
    return w


@numba.njit(cache=True, nogil=True)
def _offsets(world, pseg, plocal, target0, weight, cam, j, o, q, p):  # pragma: no cover
    """Weight of vertex ``j``; when positive, ``q = a_j - o`` and ``p = c_j - o`` (its anchor and
    target at the anchor's depth) are written."""
    w = _vertex(world, pseg, plocal, target0, weight, cam, j, q, p)
    if w <= 0.0:
        return 0.0
    for r in range(3):
        q[r] -= o[r]
        p[r] -= o[r]
    return w


@numba.njit(cache=True, nogil=True)
def _atan2(y, x):  # pragma: no cover - compiled
    """``arctan2(y, x)``; small angles (``|y| < 0.1 x``) by their series, exact to 1e-13."""
    if x > 0.0 and abs(y) < 0.1 * x:
        t = y / x
        t2 = t * t
        return t * (1.0 - t2 * (1.0 / 3.0 - t2 * (0.2 - t2 * (1.0 / 7.0 - t2 * (
            1.0 / 9.0 - t2 * (1.0 / 11.0 - t2 / 13.0))))))
    return np.arctan2(y, x)


@numba.njit(cache=True, nogil=True)
def _torque_angle(world, pseg, plocal, target0, weight, cam, idx, o, u, a, c):  # pragma: no cover
    """Virtual-torque angle about ``u`` through ``o`` (``a``, ``c``: 3-vector scratch)."""
    num = 0.0
    den = 0.0
    for jj in range(idx.shape[0]):
        w = _offsets(world, pseg, plocal, target0, weight, cam, idx[jj], o, a, c)
        if w <= 0.0:
            continue
        q0, q1, q2 = a[0], a[1], a[2]
        p0, p1, p2 = c[0], c[1], c[2]
        qu = q0 * u[0] + q1 * u[1] + q2 * u[2]
        pu = p0 * u[0] + p1 * u[1] + p2 * u[2]
        q0 -= qu * u[0]
        q1 -= qu * u[1]
        q2 -= qu * u[2]
        p0 -= pu * u[0]
        p1 -= pu * u[1]
        p2 -= pu * u[2]
        qq = q0 * q0 + q1 * q1 + q2 * q2
        if qq < 1e-18:
            continue
        cx = q1 * p2 - q2 * p1
        cy = q2 * p0 - q0 * p2
        cz = q0 * p1 - q1 * p0
        sn = cx * u[0] + cy * u[1] + cz * u[2]
        cs = q0 * p0 + q1 * p1 + q2 * p2
        num += w * qq * _atan2(sn, cs)
        den += w * qq
    if den == 0.0:
        return 0.0
    return num / den


@numba.njit(cache=True, nogil=True)
def _trig_energy(k, b):  # pragma: no cover - compiled
    return (k[0] * np.cos(b) + k[1] * np.sin(b) + k[2] * np.cos(2.0 * b)
            + k[3] * np.sin(2.0 * b))


@numba.njit(cache=True, nogil=True)
def _descending(k, b, e0):  # pragma: no cover - compiled
    """``b`` halved (up to 8 times) until the energy ``k`` is below ``e0`` there, else 0."""
    for _ in range(8):
        if _trig_energy(k, b) < e0:
            return b
        b *= 0.5
    return 0.0


@numba.njit(cache=True, nogil=True)
def _out_of_plane_angle(world, pseg, plocal, target0, weight, cam, idx, o, X, max_step, a, c,
                        k):  # pragma: no cover - compiled
    """Out-of-plane angle: the paper's closed form, guarded on the exact 1D energy.

    With ``A = a_x``, ``B = a_z`` and ``C = c_x`` (frame of the projected long
    axis), ``E(b) = sum w (C - A cos b - B sin b)^2`` is, up to a constant,
    ``k0 cos b + k1 sin b + k2 cos 2b + k3 sin 2b``. The closed form
    ``tan b = sum w B (C - A) / sum w (B^2 + A (C - A))`` is Newton's step on
    ``E`` at 0; when its denominator is not positive the Gauss-Newton one
    ``sum w B^2`` is used. The step is clipped to ``max_step`` and halved
    until ``E`` decreases (else no rotation). Near ``B = 0`` (a bone in the
    image plane) the numerator vanishes, so noise in the apparent length
    does not flip bones out of the plane. ``a``, ``c`` (3) and ``k`` (4) are
    scratch.
    """
    k[:] = 0.0
    num = newton = gn = 0.0
    for jj in range(idx.shape[0]):
        w = _vertex(world, pseg, plocal, target0, weight, cam, idx[jj], a, c)
        if w <= 0.0:
            continue
        A = (a[0] - o[0]) * X[0] + (a[1] - o[1]) * X[1]
        B = a[2] - o[2]
        C = (c[0] - o[0]) * X[0] + (c[1] - o[1]) * X[1]
        r = C - A
        num += w * B * r
        newton += w * (B * B + A * r)
        gn += w * B * B
        k[0] -= 2.0 * w * C * A
        k[1] -= 2.0 * w * C * B
        k[2] += 0.5 * w * (A * A - B * B)
        k[3] += w * A * B
    e0 = _trig_energy(k, 0.0)
    den = newton if newton > 0.0 else gn
    if den <= 0.0 or num == 0.0:
        return 0.0
    b = np.arctan(num / den)
    b = min(max(b, -max_step), max_step)
    return _descending(k, b, e0)


@numba.njit(cache=True, nogil=True)
def _axis_step(world, pseg, plocal, target0, weight, cam, idx, o, u, max_step, a, c,
               k):  # pragma: no cover - compiled
    """Rotation angle about the unit world axis ``u`` through ``o`` minimising the image residual.

    A vertex ``q = a - o`` turned by ``b`` about ``u`` is ``q_u + cos b q_p + sin b (u x q)``
    (``q_u`` its part along ``u``, ``q_p`` the rest); its image-plane error to the target ``c``
    (on the vertex's viewing ray at its depth) is ``g + cos b A + sin b B`` with ``g = o + q_u -
    c``, ``A = q_p`` and ``B = u x q`` in X and Y. Summed with the weights, the energy is exactly
    ``k0 cos b + k1 sin b + k2 cos 2b + k3 sin 2b`` (plus a constant) for any axis, tilted to the
    image or not. Newton's iteration on it from ``b = 0`` (Gauss-Newton's curvature where the
    exact one is not positive), clipped to ``max_step``, then halved until the energy decreases
    (else no rotation). ``a``, ``c`` (3) and ``k`` (4) are scratch.
    """
    for r in range(4):
        k[r] = 0.0
    gn = 0.0
    for jj in range(idx.shape[0]):
        w = _offsets(world, pseg, plocal, target0, weight, cam, idx[jj], o, a, c)
        if w <= 0.0:
            continue
        qu = a[0] * u[0] + a[1] * u[1] + a[2] * u[2]
        A0 = a[0] - qu * u[0]
        A1 = a[1] - qu * u[1]
        B0 = u[1] * a[2] - u[2] * a[1]
        B1 = u[2] * a[0] - u[0] * a[2]
        g0 = qu * u[0] - c[0]
        g1 = qu * u[1] - c[1]
        k[0] += 2.0 * w * (g0 * A0 + g1 * A1)
        k[1] += 2.0 * w * (g0 * B0 + g1 * B1)
        k[2] += 0.5 * w * (A0 * A0 + A1 * A1 - B0 * B0 - B1 * B1)
        k[3] += w * (A0 * B0 + A1 * B1)
        gn += 2.0 * w * (B0 * B0 + B1 * B1)
    if gn <= 1e-300:
        return 0.0
    e0 = _trig_energy(k, 0.0)
    b = 0.0
    for _ in range(4):
        cb = np.cos(b)
        sb = np.sin(b)
        c2 = np.cos(2.0 * b)
        s2 = np.sin(2.0 * b)
        d1 = -k[0] * sb + k[1] * cb - 2.0 * k[2] * s2 + 2.0 * k[3] * c2
        d2 = -k[0] * cb - k[1] * sb - 4.0 * k[2] * c2 - 4.0 * k[3] * s2
        if d2 <= 0.0:
            d2 = gn
        step = d1 / d2
        b = min(max(b - step, -max_step), max_step)
        if abs(step) < 1e-10:
            break
    return _descending(k, b, e0)


@numba.njit(cache=True, nogil=True)
def _clip(v, m):  # pragma: no cover
    if v > m:
        return m
    if v < -m:
        return -m
    return v


@numba.njit(cache=True, nogil=True)
def _save_rotation(world, i, Rold):  # pragma: no cover - compiled
    for r in range(3):
        for c in range(3):
            Rold[r, c] = world[i, r, c]


@numba.njit(cache=True, nogil=True)
def _update_subtree(rest, parents, axes, angles, root_t, world, i, i1, Rold, o, G, rot, e,
                    t):  # pragma: no cover - compiled
    """After joint ``i`` changed: its world transform, then its subtree moved rigidly.

    ``Rold`` is the world rotation of ``i`` before the change and ``o`` its
    joint (which a rotation of ``i`` does not move); the descendants
    ``i+1 .. i1-1`` are rotated about ``o`` by ``G = R_new Rold^T`` instead of
    being recomputed by forward kinematics.
    """
    segment_world(rest, parents, axes, angles, root_t, world, i, rot, e, t)
    if i1 <= i + 1:
        return
    for r in range(3):
        for c in range(3):
            G[r, c] = (world[i, r, 0] * Rold[c, 0] + world[i, r, 1] * Rold[c, 1]
                       + world[i, r, 2] * Rold[c, 2])
    rigid_subtree(world, i + 1, i1, G, o)


@numba.njit(cache=True, nogil=True)
def _rotate_world(rest, parents, axes, angles, root_t, world, i, i1, P, o, u, delta, lower,
                  upper, G, M, T, ev, Rold, R, E):  # pragma: no cover - compiled
    """Rotate joint ``i`` by ``delta`` about the unit world axis ``u`` through its joint ``o``.

    The new joint rotation is ``P^T G W_i`` (``G`` the world rotation, ``W_i``
    the segment's world rotation, ``P`` the pre-joint rotation), stored as
    Euler angles wrapped near the old ones and clipped to the box limits.
    Unclipped, the subtree ``i .. i1-1`` is moved by ``G`` directly (no
    trigonometry of forward kinematics); clipped, segment ``i`` is recomputed
    from its angles and the subtree follows (:func:`_update_subtree`). The
    remaining arguments are scratch (``ev`` a 3-vector, the others 3x3).
    """
    axis_angle_matrix(u, delta, G)
    for r in range(3):
        for q in range(3):
            T[r, q] = G[r, 0] * world[i, 0, q] + G[r, 1] * world[i, 1, q] + G[r, 2] * world[i, 2, q]
    for r in range(3):
        for q in range(3):
            M[r, q] = P[0, r] * T[0, q] + P[1, r] * T[1, q] + P[2, r] * T[2, q]
    euler_from(M, axes, angles[i], ev)
    clipped = False
    for k in range(3):
        v = ev[k]
        if v < lower[i, k]:
            v = lower[i, k]
            clipped = True
        elif v > upper[i, k]:
            v = upper[i, k]
            clipped = True
        angles[i, k] = v
    if not clipped:
        rigid_subtree(world, i, i1, G, o)
    else:
        _save_rotation(world, i, Rold)
        _update_subtree(rest, parents, axes, angles, root_t, world, i, i1, Rold, o, G, R, E, T)


@numba.njit(cache=True, nogil=True)
def torque_kernel(
    rest, parents, axes, subtree_end, angles, root_t, pseg, plocal, target0, target_px,
    weight, cam, adjust, infl_ptr, infl_idx, trans_idx, lower, upper, n_iter, tol, max_step,
    relax, world, sagittal=True, symmetric=False, rel_tol=0.0,
):  # pragma: no cover - compiled
    """Pull one frame in place; returns (sweeps done, final mean residual px).

    The sweeps stop when the mean residual changes by less than ``tol + rel_tol * residual``
    (px), or falls below ``tol``.

    Forward kinematics runs once per sweep; in between, each adjustment
    recomputes only the adjusted segment and moves its subtree rigidly
    (:func:`_update_subtree`), and the root translation shifts every
    transform. No array is allocated inside the sweeps.
    """
    n = angles.shape[0]
    vec = np.zeros((8, 3))  # scratch vectors
    o, u, a, c, X, ev, zaxis, lat = vec[0], vec[1], vec[2], vec[3], vec[4], vec[5], vec[6], vec[7]
    zaxis[2] = 1.0
    lat[2] = 1.0
    kk = np.empty(4)
    mat = np.empty((7, 3, 3))  # scratch matrices
    P, E, T, G, Rold, R, M = mat[0], mat[1], mat[2], mat[3], mat[4], mat[5], mat[6]
    pairs = np.empty((n, 3), dtype=np.int64)
    n_pairs = mirror_pairs(rest, parents, pairs) if sagittal else 0
    fk_range(rest, parents, axes, angles, root_t, world, 0, n)
    res = mean_residual(world, pseg, plocal, target_px, weight, cam)
    it = 0
    for it in range(1, n_iter + 1):  # noqa: B007 - returned
        if n_pairs > 0:
            lateral_axis(world, pairs, n_pairs, lat)
        # ---- root translation parallel to the image plane
        if adjust[0] & TRANSLATE:
            sx = 0.0
            sy = 0.0
            sw = 0.0
            for jj in range(trans_idx.shape[0]):
                w = _vertex(world, pseg, plocal, target0, weight, cam, trans_idx[jj], a, c)
                if w <= 0.0:
                    continue
                sx += w * (c[0] - a[0])
                sy += w * (c[1] - a[1])
                sw += w
            if sw > 0.0:
                dx = relax * sx / sw
                dy = relax * sy / sw
                root_t[0] += dx
                root_t[1] += dy
                for s in range(n):  # every transform shifts with the root
                    world[s, 0, 3] += dx
                    world[s, 1, 3] += dy
        # ---- rotations, proximal to distal (then back, distal to proximal, when symmetric)
        for step in range(2 * n if symmetric else n):
            i = step if step < n else 2 * n - 1 - step
            idx = infl_idx[infl_ptr[i]:infl_ptr[i + 1]]
            if idx.shape[0] == 0:
                continue
            flags = adjust[i]
            i1 = subtree_end[i]
            if flags & PLANE:
                pre_joint(rest, parents, root_t, world, i, P, o)
                if n_pairs > 0:  # about the left-right axis: the swing in the sagittal plane
                    d = relax * _axis_step(world, pseg, plocal, target0, weight, cam, idx, o,
                                           lat, max_step, a, c, kk)
                else:
                    d = _clip(relax * _torque_angle(world, pseg, plocal, target0, weight, cam,
                                                    idx, o, zaxis, a, c), max_step)
                if d != 0.0:
                    _rotate_world(rest, parents, axes, angles, root_t, world, i, i1, P, o,
                                  lat if n_pairs > 0 else zaxis, d, lower, upper, G, M, T, ev,
                                  Rold, R, E)
            for k in range(3):
                if flags & (XAXIS << k):
                    pre_joint(rest, parents, root_t, world, i, P, o)
                    # world axis of Euler angle k: P R_0(a0) .. R_{k-1}(a_{k-1}) e_{axes[k]}
                    for r in range(3):
                        for q in range(3):
                            T[r, q] = P[r, q]
                    for m in range(k):
                        elementary(axes[m], angles[i, m], E)
                        matmul3(T, E, M)
                        for r in range(3):
                            for q in range(3):
                                T[r, q] = M[r, q]
                    for r in range(3):
                        u[r] = T[r, axes[k]]
                    d = _clip(relax * _torque_angle(world, pseg, plocal, target0, weight, cam, idx,
                                                    o, u, a, c), max_step)
                    if d != 0.0:
                        v = angles[i, k] + d
                        if v < lower[i, k]:
                            v = lower[i, k]
                        elif v > upper[i, k]:
                            v = upper[i, k]
                        _save_rotation(world, i, Rold)
                        angles[i, k] = v
                        _update_subtree(rest, parents, axes, angles, root_t, world, i, i1, Rold,
                                        o, G, R, E, T)
            if flags & OUT and n_pairs > 0:
                # out of the sagittal plane: about n x d (d the long axis)
                pre_joint(rest, parents, root_t, world, i, P, o)
                u[0] = lat[1] * world[i, 2, 2] - lat[2] * world[i, 1, 2]
                u[1] = lat[2] * world[i, 0, 2] - lat[0] * world[i, 2, 2]
                u[2] = lat[0] * world[i, 1, 2] - lat[1] * world[i, 0, 2]
                nu = np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
                if nu > 1e-6:
                    for r in range(3):
                        u[r] /= nu
                    b = relax * _axis_step(world, pseg, plocal, target0, weight, cam, idx, o, u,
                                           max_step, a, c, kk)
                    if b != 0.0:
                        _rotate_world(rest, parents, axes, angles, root_t, world, i, i1, P, o,
                                      u, b, lower, upper, G, M, T, ev, Rold, R, E)
            elif flags & OUT:
                pre_joint(rest, parents, root_t, world, i, P, o)
                dx = world[i, 0, 2]
                dy = world[i, 1, 2]
                nrm = np.sqrt(dx * dx + dy * dy)
                if nrm > 1e-6:
                    X[0] = dx / nrm
                    X[1] = dy / nrm
                    X[2] = 0.0
                    b = relax * _out_of_plane_angle(world, pseg, plocal, target0, weight, cam,
                                                    idx, o, X, max_step, a, c, kk)
                    if b != 0.0:
                        # Y' = z x X'
                        u[0] = -X[1]
                        u[1] = X[0]
                        u[2] = 0.0
                        _rotate_world(rest, parents, axes, angles, root_t, world, i, i1, P, o,
                                      u, b, lower, upper, G, M, T, ev, Rold, R, E)
        # exact transforms again (no drift from the rigid updates)
        fk_range(rest, parents, axes, angles, root_t, world, 0, n)
        new = mean_residual(world, pseg, plocal, target_px, weight, cam)
        done = abs(res - new) < tol + rel_tol * new or new < tol
        res = new
        if done:
            break
    return it, res


def torque_pull_frame(problem, angles, root_t, target_px, weight, *, n_iterations, tolerance,
                      max_step, relaxation=1.0, sagittal=True, symmetric=False,
                      polish=float("inf"), polish_iterations=5, rel_tolerance=None):
    """Pull one frame with the torque method (in place on ``angles``, ``root_t``).

    Parameters
    ----------
    problem : fauna_nb.capture.pull_driver._Problem
        Arrays prepared once per pull (skeleton, anchors, settings, camera).
    angles : ndarray, shape (n_segments, 3)
        Initial joint rotations, radians; overwritten with the result.
    root_t : ndarray, shape (3,)
        Initial root translation, metres; overwritten.
    target_px : ndarray, shape (m, 2)
        Contour vertices in pixels (finite where ``weight > 0``).
    weight : ndarray, shape (m,)
        Per-vertex weight; 0 for absent or hidden vertices.
    n_iterations, tolerance, max_step, relaxation
        Sweeps at most, residual change that stops them (px), largest single
        rotation (rad), over-relaxation factor.
    sagittal : bool
        Turn segments about the body's left-right axis (the normal of the
        sagittal plane, from the skeleton's mirror-image limbs) and out of
        that plane, instead of about the image normal and out of the image
        plane. The same in a side view; in an oblique view the limbs' swing
        stays one rotation, so a bone crossing the image plane continues
        instead of taking its depth mirror. Without mirror pairs the image
        normal is used.
    symmetric : bool
        Each sweep visits the segments proximal to distal, then back distal
        to proximal (symmetric Gauss-Seidel).
    rel_tolerance : float, optional
        The sweeps also stop when the residual changes by less than this fraction of itself;
        default the module's ``REL_TOLERANCE`` (1 %; 0 gives the absolute stop alone).
    polish : float
        When the sweeps end above this mean residual (px), up to
        ``polish_iterations`` Levenberg-Marquardt iterations
        (:func:`~fauna_nb.capture.pull_lsq.lsq_pull_frame`) continue from
        their result; default never.

    Returns
    -------
    (int, float)
        Sweeps done and the final mean residual in pixels.
    """
    target0 = problem.unproject0(target_px)
    out = torque_kernel(
        problem.rest, problem.parents, problem.axes, problem.subtree_end, angles, root_t,
        problem.pseg, problem.plocal, target0, target_px, weight, problem.cam, problem.adjust,
        problem.infl_ptr, problem.infl_idx, problem.trans_idx, problem.lower, problem.upper,
        int(n_iterations),
        float(tolerance), float(max_step), float(relaxation), problem.world, bool(sagittal),
        bool(symmetric), float(REL_TOLERANCE if rel_tolerance is None else rel_tolerance),
    )
    if not out[1] > polish:
        return out
    # a few Levenberg-Marquardt steps from the sweeps' result finish what coordinate descent
    # approaches slowly (coupled chains); the pose they start from is their only prior
    from .pull_lsq import lsq_pull_frame

    theta = problem.params_of(angles, root_t)
    it2, _ = lsq_pull_frame(problem, angles, root_t, target_px, weight, theta, theta,
                            n_iterations=polish_iterations, damping=1e-3, smoothness=0.0,
                            prior=0.0)
    res = mean_residual(problem.world, problem.pseg, problem.plocal, target_px, weight,
                        problem.cam)
    return out[0] + it2, res
