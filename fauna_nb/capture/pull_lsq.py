"""Optimisation pull: Levenberg-Marquardt over the allowed joint angles.

Minimises, per frame::

    E(theta) = sum_j w_j |proj(a_j(theta)) - c_j|^2            (pixels^2)
             + smoothness^2 |theta - theta_previous|^2
             + prior^2 |theta - theta_keyframe|^2

over the free parameters (root translation x, y [, z] and the allowed Euler
angles of each segment), with box joint limits by projection. The Jacobian is
analytic: for an Euler angle ``k`` of segment ``i`` with world axis ``u_ik``
through the joint ``o_i``, ``d a_j / d theta_ik = u_ik x (a_j - o_i)`` for
every anchor at or below ``i``, chained with the camera Jacobian. The normal
equations are accumulated point by point over each anchor's ancestor chain
(sparse), damped as in Levenberg (``mu mean(diag(J^T J)) I``: uniform
damping, which behaves much better than Marquardt's diagonal scaling on the
nearly unobservable axial twists) and solved by Cholesky. After every
accepted step, chord steps reuse the factor with a fresh gradient (computed
by virtual work: force and moment sums up the tree) while the cost decreases.
"""

from __future__ import annotations

import numba
import numpy as np

from ._kernels import (
    anchor_world,
    camera_jacobian,
    elementary,
    fk_range,
    lateral_axis,
    matmul3,
    mirror_pairs,
    pre_joint,
    project,
)

__all__ = ["lsq_pull_frame", "lsq_residuals_and_jacobian", "temporal_blocks"]

#: default absolute stopping gain of :func:`lsq_pull_frame`, px^2 per vertex (0: off)
ABS_TOLERANCE = 0.0


@numba.njit(cache=True, nogil=True, fastmath=True)
def _cholesky_solve(A, b, L, y, x):  # pragma: no cover - compiled
    """Solve ``A x = b`` for symmetric positive definite ``A``; False if not SPD."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
    _solve_factored(L, b, y, x)
    return True


@numba.njit(cache=True, nogil=True, fastmath=True)
def _solve_factored(L, b, y, x):  # pragma: no cover - compiled
    """Solve ``L L^T x = b`` with the lower Cholesky factor ``L`` (``y``: scratch, overwritten)."""
    n = L.shape[0]
    for r in range(n):
        t = b[r]
        for k in range(r):
            t -= L[r, k] * y[k]
        y[r] = t / L[r, r]
    # L^T x = y by columns of L^T (rows of L: contiguous); y is overwritten
    for r in range(n - 1, -1, -1):
        xr = y[r] / L[r, r]
        x[r] = xr
        for k in range(r):
            y[k] -= L[r, k] * xr


@numba.njit(cache=True, nogil=True)
def _set_params(theta, par_seg, par_k, angles, root_t):  # pragma: no cover - compiled
    for c in range(theta.shape[0]):
        s = par_seg[c]
        if s < 0:
            root_t[par_k[c]] = theta[c]
        else:
            angles[s, par_k[c]] = theta[c]


@numba.njit(cache=True, nogil=True)
def _step_in_box(theta, delta, lo, hi, out):  # pragma: no cover - compiled
    """``out = clip(theta + delta, lo, hi)`` (the step projected onto the box limits)."""
    for c in range(theta.shape[0]):
        v = theta[c] + delta[c]
        if v < lo[c]:
            v = lo[c]
        elif v > hi[c]:
            v = hi[c]
        out[c] = v


@numba.njit(cache=True, nogil=True)
def _axes_origins(rest, parents, axes, angles, root_t, world, U, O):  # pragma: no cover
    P = np.empty((3, 3))
    T = np.empty((3, 3))
    E = np.empty((3, 3))
    o = np.empty(3)
    for i in range(angles.shape[0]):
        pre_joint(rest, parents, root_t, world, i, P, o)
        O[i, 0] = o[0]
        O[i, 1] = o[1]
        O[i, 2] = o[2]
        for r in range(3):
            U[i, 0, r] = P[r, axes[0]]
        elementary(axes[0], angles[i, 0], E)
        matmul3(P, E, T)
        for r in range(3):
            U[i, 1, r] = T[r, axes[1]]
        for r in range(3):
            U[i, 2, r] = world[i, r, axes[2]]


@numba.njit(cache=True, nogil=True)
def _residual(world, pseg, plocal, target_px, cam, j, a, q):  # pragma: no cover - compiled
    """Image residual ``(dx, dy)`` of vertex ``j`` in pixels; its world anchor is written to
    ``a`` (3) and its image to ``q`` (2)."""
    anchor_world(world, pseg[j], plocal[j], a)
    project(cam, a, q)
    return q[0] - target_px[j, 0], q[1] - target_px[j, 1]


@numba.njit(cache=True, nogil=True)
def _cost(rest, parents, axes, angles, root_t, world, pseg, plocal, target_px, weight, cam,
          theta, theta_prev, theta_key, is_angle, smooth, prior):  # pragma: no cover
    n = angles.shape[0]
    fk_range(rest, parents, axes, angles, root_t, world, 0, n)
    a = np.empty(3)
    q = np.empty(2)
    e = 0.0
    for j in range(pseg.shape[0]):
        w = weight[j]
        if w <= 0.0:
            continue
        dx, dy = _residual(world, pseg, plocal, target_px, cam, j, a, q)
        e += w * (dx * dx + dy * dy)
    for c in range(theta.shape[0]):
        if is_angle[c]:
            d1 = theta[c] - theta_prev[c]
            d2 = theta[c] - theta_key[c]
            e += smooth * smooth * d1 * d1 + prior * prior * d2 * d2
    return e


@numba.njit(cache=True, nogil=True)
def _point_jacobian(world, U, O, cam, pseg, plocal, j, anc_ptr, anc_idx, seg_par_ptr,
                    seg_par_idx, par_k, trans_par, cols, J2, a, Jc):  # pragma: no cover
    """Columns and 2-row Jacobian of point ``j``; returns the number of columns.

    ``a`` (3) receives the anchor's world point; ``Jc`` (2, 3) is scratch.
    """
    anchor_world(world, pseg[j], plocal[j], a)
    camera_jacobian(cam, a, Jc)
    L = 0
    for t in range(3):
        c = trans_par[t]
        if c >= 0:
            cols[L] = c
            J2[L, 0] = Jc[0, t]
            J2[L, 1] = Jc[1, t]
            L += 1
    s = pseg[j]
    for aa in range(anc_ptr[s], anc_ptr[s + 1]):
        g = anc_idx[aa]
        rx = a[0] - O[g, 0]
        ry = a[1] - O[g, 1]
        rz = a[2] - O[g, 2]
        for pp in range(seg_par_ptr[g], seg_par_ptr[g + 1]):
            c = seg_par_idx[pp]
            k = par_k[c]
            ux = U[g, k, 0]
            uy = U[g, k, 1]
            uz = U[g, k, 2]
            d0 = uy * rz - uz * ry
            d1 = uz * rx - ux * rz
            d2 = ux * ry - uy * rx
            cols[L] = c
            J2[L, 0] = Jc[0, 0] * d0 + Jc[0, 1] * d1 + Jc[0, 2] * d2
            J2[L, 1] = Jc[1, 0] * d0 + Jc[1, 1] * d1 + Jc[1, 2] * d2
            L += 1
    return L


@numba.njit(cache=True, nogil=True)
def _gradient(world, U, O, cam, pseg, plocal, target_px, weight, parents, par_seg, par_k,
              theta, theta_prev, theta_key, is_angle, smooth, prior, F, Mo, Jc, a, q,
              g):  # pragma: no cover - compiled
    """Half gradient ``J^T r`` of the cost at the current pose (``world``, ``U``, ``O``).

    By virtual work instead of Jacobian rows: with the pixel residual ``r_j``
    pulled back to a world force ``f_j = w_j Jc^T r_j``, the component of
    Euler angle ``k`` of segment ``g`` is ``u_gk . (sum a_j x f_j - o_g x sum
    f_j)`` over the anchors at or below ``g``, and of the root translation
    ``sum f_j``. The force and moment sums are accumulated up the tree
    (``F``, ``Mo``: (n, 3) scratch), ``O(points + segments)``.
    """
    n = F.shape[0]
    F[:, :] = 0.0
    Mo[:, :] = 0.0
    for j in range(pseg.shape[0]):
        w = weight[j]
        if w <= 0.0:
            continue
        dx, dy = _residual(world, pseg, plocal, target_px, cam, j, a, q)
        camera_jacobian(cam, a, Jc)
        rx = w * dx
        ry = w * dy
        fx = Jc[0, 0] * rx + Jc[1, 0] * ry
        fy = Jc[0, 1] * rx + Jc[1, 1] * ry
        fz = Jc[0, 2] * rx + Jc[1, 2] * ry
        s = pseg[j]
        F[s, 0] += fx
        F[s, 1] += fy
        F[s, 2] += fz
        Mo[s, 0] += a[1] * fz - a[2] * fy
        Mo[s, 1] += a[2] * fx - a[0] * fz
        Mo[s, 2] += a[0] * fy - a[1] * fx
    ft0 = 0.0
    ft1 = 0.0
    ft2 = 0.0
    for i in range(n - 1, -1, -1):  # depth-first order: parents before children
        p = parents[i]
        if p >= 0:
            for r in range(3):
                F[p, r] += F[i, r]
                Mo[p, r] += Mo[i, r]
        else:
            ft0 += F[i, 0]
            ft1 += F[i, 1]
            ft2 += F[i, 2]
    s2 = smooth * smooth
    p2 = prior * prior
    for c in range(g.shape[0]):
        sg = par_seg[c]
        k = par_k[c]
        if sg < 0:
            g[c] = ft0 if k == 0 else (ft1 if k == 1 else ft2)
            continue
        m0 = Mo[sg, 0] - (O[sg, 1] * F[sg, 2] - O[sg, 2] * F[sg, 1])
        m1 = Mo[sg, 1] - (O[sg, 2] * F[sg, 0] - O[sg, 0] * F[sg, 2])
        m2 = Mo[sg, 2] - (O[sg, 0] * F[sg, 1] - O[sg, 1] * F[sg, 0])
        v = U[sg, k, 0] * m0 + U[sg, k, 1] * m1 + U[sg, k, 2] * m2
        if is_angle[c]:
            v += s2 * (theta[c] - theta_prev[c]) + p2 * (theta[c] - theta_key[c])
        g[c] = v


@numba.njit(cache=True, nogil=True)
def _reg_terms(theta, theta_prev, qblk, seg_par_ptr, seg_par_idx, g, JtJ,
               order):  # pragma: no cover - compiled
    """Temporal regulariser ``sum_i d_i^T Q_i d_i`` with ``d = theta - theta_prev`` per segment
    (returned); with ``order >= 1`` its half gradient is added to ``g``, with ``order == 2``
    also its Hessian to ``JtJ``."""
    e = 0.0
    n = qblk.shape[0]
    for i in range(n):
        p0 = seg_par_ptr[i]
        L = seg_par_ptr[i + 1] - p0
        for r in range(L):
            cr = seg_par_idx[p0 + r]
            dr = theta[cr] - theta_prev[cr]
            for q in range(L):
                cq = seg_par_idx[p0 + q]
                v = qblk[i, r, q] * (theta[cq] - theta_prev[cq])
                e += dr * v
                if order >= 1:
                    g[cr] += v
                    if order == 2:
                        JtJ[cr, cq] += qblk[i, r, q]
    return e


@numba.njit(cache=True, nogil=True)
def temporal_blocks(rest, parents, axes, angles, root_t, world, seg_par_ptr, seg_par_idx, par_k,
                    w_out, w_in, qblk, lateral=True):  # pragma: no cover - compiled
    """Per-segment quadratic forms of the anisotropic temporal regulariser.

    With ``u_k`` the world axes of a segment's free Euler angles at the given
    (predicted) pose, a change ``d`` of its angles turns it by ``omega = sum_k
    u_k d_k``; the regulariser is ``w_in^2 (omega . n)^2 + w_out^2 (|omega|^2 -
    (omega . n)^2)``: rotations about ``n`` (in the plane normal to it) cost
    less than the others. ``n`` is the body's left-right axis at the given
    pose (:func:`~fauna_nb.capture._kernels.lateral_axis`), the normal of the
    sagittal plane in which the limbs swing, when ``lateral`` and the skeleton
    has mirror-image limbs; else the image normal. In a side view both agree;
    in an oblique view the limbs' swing is not a rotation about the image
    normal, and penalising it as out-of-plane turned legs onto the mirrored
    depth branch. ``qblk[i] = A^T diag(w) A``.
    """
    n = angles.shape[0]
    fk_range(rest, parents, axes, angles, root_t, world, 0, n)
    U = np.empty((n, 3, 3))
    O = np.empty((n, 3))
    _axes_origins(rest, parents, axes, angles, root_t, world, U, O)
    nrm = np.zeros(3)
    nrm[2] = 1.0
    if lateral:
        pairs = np.empty((n, 3), dtype=np.int64)
        lateral_axis(world, pairs, mirror_pairs(rest, parents, pairs), nrm)
    _axis_blocks(U, nrm, seg_par_ptr, seg_par_idx, par_k, w_out * w_out, w_in * w_in, qblk)


@numba.njit(cache=True, nogil=True)
def _axis_blocks(U, nrm, seg_par_ptr, seg_par_idx, par_k, wo, wi, qblk):  # pragma: no cover
    """``qblk[i] = A_i^T (wo (I - n n^T) + wi n n^T) A_i`` with ``A_i`` segment ``i``'s free
    Euler axes ``U[i, k]`` (columns) and ``n`` the unit vector ``nrm``."""
    qblk[:, :, :] = 0.0
    for i in range(qblk.shape[0]):
        p0 = seg_par_ptr[i]
        L = seg_par_ptr[i + 1] - p0
        for r in range(L):
            kr = par_k[seg_par_idx[p0 + r]]
            ur = U[i, kr, 0] * nrm[0] + U[i, kr, 1] * nrm[1] + U[i, kr, 2] * nrm[2]
            for q in range(L):
                kq = par_k[seg_par_idx[p0 + q]]
                uq = U[i, kq, 0] * nrm[0] + U[i, kq, 1] * nrm[1] + U[i, kq, 2] * nrm[2]
                dot = (U[i, kr, 0] * U[i, kq, 0] + U[i, kr, 1] * U[i, kq, 1]
                       + U[i, kr, 2] * U[i, kq, 2])
                qblk[i, r, q] = wo * (dot - ur * uq) + wi * ur * uq


@numba.njit(cache=True, nogil=True)
def _trial_cost(rest, parents, axes, angles, root_t, world, pseg, plocal, target_px, weight, cam,
                theta, delta, lo, hi, trial, par_seg, par_k, theta_prev, theta_key, is_angle,
                smooth, prior, qblk, seg_par_ptr, seg_par_idx, g, JtJ):  # pragma: no cover
    """Cost at ``trial = theta + delta`` (kept in the box), which is also set as the pose."""
    _step_in_box(theta, delta, lo, hi, trial)
    _set_params(trial, par_seg, par_k, angles, root_t)
    e = _cost(rest, parents, axes, angles, root_t, world, pseg, plocal, target_px, weight, cam,
              trial, theta_prev, theta_key, is_angle, smooth, prior)
    return e + _reg_terms(trial, theta_prev, qblk, seg_par_ptr, seg_par_idx, g, JtJ, 0)


@numba.njit(cache=True, nogil=True)
def lsq_kernel(rest, parents, axes, angles, root_t, pseg, plocal, target_px, weight, cam,
               par_seg, par_k, is_angle, seg_par_ptr, seg_par_idx, anc_ptr, anc_idx, trans_par,
               theta_prev, theta_key, smooth, prior, lo, hi, n_iter, damping, tol, world,
               max_cols, n_inner, qblk, abs_tol=0.0):  # pragma: no cover - compiled
    """Levenberg-Marquardt in place; returns (iterations, final cost).

    Stops when an iteration gains less than ``tol * cost + abs_tol * sum(w)``
    (``abs_tol`` in pixels squared per vertex: with noisy keypoints the
    relative gains stay above ``tol`` long after the fit stopped changing).


    After every accepted step up to ``n_inner`` cheap steps reuse the
    iteration's Cholesky factor with a fresh gradient (a chord, or
    simplified-Newton, iteration): the damped steps are short, so the
    factor stays a good model nearby and each such step costs a gradient
    and two triangular solves instead of ``J^T J`` and a factorisation.
    They continue while the cost decreases.
    """
    n = angles.shape[0]
    P = par_seg.shape[0]
    theta = np.empty(P)
    for c in range(P):
        s = par_seg[c]
        theta[c] = root_t[par_k[c]] if s < 0 else angles[s, par_k[c]]
    U = np.empty((n, 3, 3))
    O = np.empty((n, 3))
    JtJ = np.empty((P, P))
    g = np.empty(P)
    A = np.empty((P, P))
    cols = np.empty(max_cols, dtype=np.int64)
    J2 = np.empty((max_cols, 2))
    Jc = np.empty((2, 3))
    F = np.empty((n, 3))
    Mo = np.empty((n, 3))
    a = np.empty(3)
    q = np.empty(2)
    y = np.empty(P)
    q2 = np.empty(P)
    Lc = np.empty((P, P))
    delta = np.empty(P)
    trial = np.empty(P)
    cost = _cost(rest, parents, axes, angles, root_t, world, pseg, plocal, target_px, weight,
                 cam, theta, theta_prev, theta_key, is_angle, smooth, prior)
    cost += _reg_terms(theta, theta_prev, qblk, seg_par_ptr, seg_par_idx, g, JtJ, 0)
    mu = damping
    wsum = 0.0
    for j in range(pseg.shape[0]):
        if weight[j] > 0.0:
            wsum += weight[j]
    gain_floor = abs_tol * wsum
    it = 0
    for it in range(1, n_iter + 1):  # noqa: B007 - returned
        # world is current for theta here
        _axes_origins(rest, parents, axes, angles, root_t, world, U, O)
        JtJ[:, :] = 0.0
        g[:] = 0.0
        for j in range(pseg.shape[0]):
            w = weight[j]
            if w <= 0.0:
                continue
            L = _point_jacobian(world, U, O, cam, pseg, plocal, j, anc_ptr, anc_idx,
                                seg_par_ptr, seg_par_idx, par_k, trans_par, cols, J2, a, Jc)
            project(cam, a, q)
            rx = q[0] - target_px[j, 0]
            ry = q[1] - target_px[j, 1]
            for l1 in range(L):
                c1 = cols[l1]
                g[c1] += w * (J2[l1, 0] * rx + J2[l1, 1] * ry)
                for l2 in range(l1, L):
                    c2 = cols[l2]
                    v = w * (J2[l1, 0] * J2[l2, 0] + J2[l1, 1] * J2[l2, 1])
                    JtJ[c1, c2] += v
        for c1 in range(P):
            for c2 in range(c1 + 1, P):
                v = JtJ[c1, c2] + JtJ[c2, c1]
                JtJ[c1, c2] = v
                JtJ[c2, c1] = v
            if is_angle[c1]:
                s2 = smooth * smooth
                p2 = prior * prior
                JtJ[c1, c1] += s2 + p2
                g[c1] += s2 * (theta[c1] - theta_prev[c1]) + p2 * (theta[c1] - theta_key[c1])
        _reg_terms(theta, theta_prev, qblk, seg_par_ptr, seg_par_idx, g, JtJ, 2)
        dmean = 0.0
        for c1 in range(P):
            dmean += JtJ[c1, c1]
        dmean /= max(P, 1)
        accepted = False
        new_cost = cost
        for _ in range(12):
            for c1 in range(P):
                for c2 in range(c1 + 1):
                    A[c1, c2] = JtJ[c1, c2]
                A[c1, c1] += mu * dmean + 1e-12
            for c in range(P):
                y[c] = -g[c]
            if not _cholesky_solve(A, y, Lc, q2, delta):
                mu *= 4.0
                continue
            new_cost = _trial_cost(rest, parents, axes, angles, root_t, world, pseg, plocal,
                                   target_px, weight, cam, theta, delta, lo, hi, trial, par_seg,
                                   par_k, theta_prev, theta_key, is_angle, smooth, prior, qblk,
                                   seg_par_ptr, seg_par_idx, g, JtJ)
            if new_cost < cost:
                accepted = True
                mu = max(mu / 3.0, 1e-9)
                break
            mu *= 4.0
        if not accepted:
            _set_params(theta, par_seg, par_k, angles, root_t)
            fk_range(rest, parents, axes, angles, root_t, world, 0, n)
            break
        gain = cost - new_cost
        theta[:] = trial
        cost = new_cost
        # chord steps with the same factor (world is current for theta)
        for _ in range(n_inner):
            if gain <= tol * cost + gain_floor or cost < 1e-12:
                break
            _axes_origins(rest, parents, axes, angles, root_t, world, U, O)
            _gradient(world, U, O, cam, pseg, plocal, target_px, weight, parents, par_seg, par_k,
                      theta, theta_prev, theta_key, is_angle, smooth, prior, F, Mo, Jc, a, q, g)
            _reg_terms(theta, theta_prev, qblk, seg_par_ptr, seg_par_idx, g, JtJ, 1)
            for c in range(P):
                y[c] = -g[c]
            _solve_factored(Lc, y, q2, delta)
            new_cost = _trial_cost(rest, parents, axes, angles, root_t, world, pseg, plocal,
                                   target_px, weight, cam, theta, delta, lo, hi, trial, par_seg,
                                   par_k, theta_prev, theta_key, is_angle, smooth, prior, qblk,
                                   seg_par_ptr, seg_par_idx, g, JtJ)
            if new_cost >= cost:
                _set_params(theta, par_seg, par_k, angles, root_t)
                fk_range(rest, parents, axes, angles, root_t, world, 0, n)
                break
            gain += cost - new_cost
            theta[:] = trial
            cost = new_cost
        if gain <= tol * cost + gain_floor or cost < 1e-12:
            break
    return it, cost


@numba.njit(cache=True, nogil=True)
def _dense_kernel(rest, parents, axes, angles, root_t, pseg, plocal, target_px, weight, cam,
                  par_seg, par_k, is_angle, seg_par_ptr, seg_par_idx, anc_ptr, anc_idx,
                  trans_par, theta_prev, theta_key, smooth, prior, world, max_cols, res,
                  jac):  # pragma: no cover - compiled
    n = angles.shape[0]
    P = par_seg.shape[0]
    m = pseg.shape[0]
    fk_range(rest, parents, axes, angles, root_t, world, 0, n)
    U = np.empty((n, 3, 3))
    O = np.empty((n, 3))
    _axes_origins(rest, parents, axes, angles, root_t, world, U, O)
    cols = np.empty(max_cols, dtype=np.int64)
    J2 = np.empty((max_cols, 2))
    Jc = np.empty((2, 3))
    a = np.empty(3)
    q = np.empty(2)
    res[:] = 0.0
    jac[:, :] = 0.0
    for j in range(m):
        w = weight[j]
        if w <= 0.0:
            continue
        sw = np.sqrt(w)
        L = _point_jacobian(world, U, O, cam, pseg, plocal, j, anc_ptr, anc_idx, seg_par_ptr,
                            seg_par_idx, par_k, trans_par, cols, J2, a, Jc)
        project(cam, a, q)
        res[2 * j] = sw * (q[0] - target_px[j, 0])
        res[2 * j + 1] = sw * (q[1] - target_px[j, 1])
        for l1 in range(L):
            jac[2 * j, cols[l1]] += sw * J2[l1, 0]
            jac[2 * j + 1, cols[l1]] += sw * J2[l1, 1]
    row = 2 * m
    for c in range(P):
        s = par_seg[c]
        th = root_t[par_k[c]] if s < 0 else angles[s, par_k[c]]
        if is_angle[c]:
            res[row] = smooth * (th - theta_prev[c])
            jac[row, c] = smooth
            res[row + 1] = prior * (th - theta_key[c])
            jac[row + 1, c] = prior
        row += 2


def _args(problem):
    return (
        problem.par_seg, problem.par_k, problem.is_angle, problem.seg_par_ptr,
        problem.seg_par_idx, problem.anc_ptr, problem.anc_idx, problem.trans_par,
    )


def lsq_pull_frame(problem, angles, root_t, target_px, weight, theta_prev, theta_key, *,
                   n_iterations, damping, smoothness, prior, tolerance=1e-7, inner_steps=10,
                   temporal=None, abs_tolerance=ABS_TOLERANCE):
    """Pull one frame by Levenberg-Marquardt (in place on ``angles``, ``root_t``).

    Parameters
    ----------
    problem : fauna_nb.capture.pull_driver._Problem
    angles : ndarray, shape (n_segments, 3)
        Initial joint rotations (radians); overwritten with the result.
    root_t : ndarray, shape (3,)
        Initial root translation (metres); overwritten.
    target_px : ndarray, shape (m, 2)
        Contour vertices, pixels.
    weight : ndarray, shape (m,)
        Per-vertex weight; 0 for absent or hidden vertices.
    theta_prev, theta_key : ndarray, shape (n_params,)
        Parameter values of the previous pulled frame and of the key-frame
        interpolation (see ``problem.params_of``).
    n_iterations : int
        Levenberg-Marquardt iterations (Jacobian and factorisation), at most.
    damping : float
        Initial damping, relative to the mean diagonal of ``J^T J``.
    smoothness, prior : float
        Weights of the regularisation residuals (see the module docstring).
    tolerance : float
        Stop when an iteration lowers the cost by less than this fraction.
    inner_steps : int
        Chord steps (reusing the iteration's factor) after each accepted step,
        at most; 0 gives plain Levenberg-Marquardt.
    temporal : ndarray, shape (n_segments, 3, 3), optional
        Per-segment quadratic forms of the temporal regulariser about
        ``theta_prev`` (:func:`temporal_blocks`); default none.
    abs_tolerance : float
        Also stop when an iteration lowers the mean squared pixel residual
        per vertex by less than this (pixels squared).

    Returns
    -------
    (int, float)
        Iterations done and final cost (pixels^2 plus regularisation).
    """
    return lsq_kernel(
        problem.rest, problem.parents, problem.axes, angles, root_t, problem.pseg,
        problem.plocal, target_px, weight, problem.cam, *_args(problem), theta_prev, theta_key,
        float(smoothness), float(prior), problem.par_lo, problem.par_hi, int(n_iterations),
        float(damping), float(tolerance), problem.world, problem.max_cols, int(inner_steps),
        np.zeros((problem.rest.shape[0], 3, 3)) if temporal is None else temporal,
        float(abs_tolerance),
    )


def lsq_residuals_and_jacobian(problem, angles, root_t, target_px, weight, theta_prev,
                               theta_key, *, smoothness, prior):
    """Residual vector and dense Jacobian of the optimisation pull's problem.

    The same objective as :func:`lsq_pull_frame` (``E = |res|^2``), for
    comparison with general solvers such as ``scipy.optimize.least_squares``.

    Returns
    -------
    res : ndarray, shape (2 m + 2 n_params,)
    jac : ndarray, shape (2 m + 2 n_params, n_params)
    """
    m = problem.pseg.shape[0]
    P = problem.par_seg.shape[0]
    res = np.empty(2 * m + 2 * P)
    jac = np.empty((2 * m + 2 * P, P))
    _dense_kernel(
        problem.rest, problem.parents, problem.axes, angles, root_t, problem.pseg,
        problem.plocal, target_px, weight, problem.cam, *_args(problem), theta_prev, theta_key,
        float(smoothness), float(prior), problem.world, problem.max_cols, res, jac,
    )
    return res, jac
