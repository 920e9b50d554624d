"""Compiled (numba) kernels of the contour forces and the relaxation loop.

All kernels live in this one module so numba's on-disk cache, which is keyed on
the defining file, is invalidated together when any of them changes.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# fast-math without the no-NaN / no-inf assumptions (the border tests rely on comparisons)
_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _weights4(fx, fy):
    """Bilinear weights of the corners (0, 0), (1, 0), (0, 1), (1, 1) at fraction ``(fx, fy)``."""
    return (1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _bilinear2(a, b, pd, x, y):
    """Bilinear samples of two images at pixel coordinates (x, y).

    ``a`` and ``b`` are flat buffers of patches; ``pd`` describes one patch as
    ``(base, h, w, x0, y0)``: it is ``a[base:base + h * w]`` in row-major order
    and its pixel ``[0, 0]`` is the frame's pixel ``[y0, x0]``.
    """
    base = pd[0]
    h = pd[1]
    w = pd[2]
    u = x - 0.5 - pd[3]
    v = y - 0.5 - pd[4]
    if not (u >= 0.0 and v >= 0.0 and u <= w - 1 and v <= h - 1):
        return 0.0, 0.0, False
    i = min(int(v), h - 2)
    j = min(int(u), w - 2)
    w00, w01, w10, w11 = _weights4(u - j, v - i)
    k = base + i * w + j
    ra = w00 * a[k] + w01 * a[k + 1] + w10 * a[k + w] + w11 * a[k + w + 1]
    rb = w00 * b[k] + w01 * b[k + 1] + w10 * b[k + w] + w11 * b[k + w + 1]
    return ra, rb, True


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _edge(p, k):
    """Edge from point ``k`` to the next (wrapping): ``(k2, dx, dy, length)``."""
    k2 = k + 1 if k + 1 < p.shape[0] else 0
    dx = p[k2, 0] - p[k, 0]
    dy = p[k2, 1] - p[k, 1]
    return k2, dx, dy, math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True, fastmath=_FM)
def _acc_length(p, closed, rest_len, relative, w, F):
    n = p.shape[0]
    ne = n if closed else n - 1
    scale = 1.0
    if relative:
        cur = 0.0
        tot = 0.0
        for k in range(ne):
            cur += _edge(p, k)[3]
            tot += rest_len[k]
        if tot > 0:
            scale = cur / tot
    for k in range(ne):
        k2, dx, dy, L = _edge(p, k)
        if L < 1e-12:
            continue
        f = w * (1.0 - rest_len[k] * scale / L)
        F[k, 0] += f * dx
        F[k, 1] += f * dy
        F[k2, 0] -= f * dx
        F[k2, 1] -= f * dy


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _angle_force(a, i, b, e1x, e1y, e2x, e2y, l1, l2, nrm, rest_cos, rest_sin, lbar, w, F):
    """Add the bending force at point ``i`` (neighbours ``a``, ``b``) to ``F``.

    ``e1 = p[i] - p[a]``, ``e2 = p[b] - p[i]``, ``l1``, ``l2`` their squared
    lengths and ``nrm`` the product of their lengths; ``rest_cos``,
    ``rest_sin`` and ``lbar`` are the rest values at ``i``.
    """
    c = (e1x * e2x + e1y * e2y) / nrm
    s = (e1x * e2y - e1y * e2x) / nrm
    # sin(theta - theta0): the restoring torque magnitude
    sd = s * rest_cos - c * rest_sin
    k = 0.25 * w * lbar * lbar * sd
    # d theta / d p_b = perp(e2) / |e2|^2 ; d theta / d p_a = perp(e1) / |e1|^2
    gbx = -e2y / l2
    gby = e2x / l2
    gax = -e1y / l1
    gay = e1x / l1
    F[b, 0] -= k * gbx
    F[b, 1] -= k * gby
    F[a, 0] -= k * gax
    F[a, 1] -= k * gay
    F[i, 0] += k * (gax + gbx)
    F[i, 1] += k * (gay + gby)


@nb.njit(cache=True, fastmath=_FM)
def _acc_angle(p, closed, rest_cos, rest_sin, lbar, w, F):
    n = p.shape[0]
    start = 0 if closed else 1
    stop = n if closed else n - 1
    for i in range(start, stop):
        a = i - 1 if i > 0 else n - 1
        b = i + 1 if i + 1 < n else 0
        e1x = p[i, 0] - p[a, 0]
        e1y = p[i, 1] - p[a, 1]
        e2x = p[b, 0] - p[i, 0]
        e2y = p[b, 1] - p[i, 1]
        l1 = e1x * e1x + e1y * e1y
        l2 = e2x * e2x + e2y * e2y
        if l1 < 1e-12 or l2 < 1e-12:
            continue
        _angle_force(a, i, b, e1x, e1y, e2x, e2y, l1, l2, math.sqrt(l1 * l2), rest_cos[i],
                     rest_sin[i], lbar[i], w, F)


@nb.njit(cache=True, fastmath=_FM)
def _vertex_normal(p, closed, i):
    n = p.shape[0]
    if closed:
        a = i - 1 if i > 0 else n - 1
        b = i + 1 if i + 1 < n else 0
    else:
        a = i - 1 if i > 0 else 0
        b = i + 1 if i + 1 < n else n - 1
    tx = p[b, 0] - p[a, 0]
    ty = p[b, 1] - p[a, 1]
    L = math.sqrt(tx * tx + ty * ty)
    if L < 1e-12:
        return 0.0, 0.0
    return -ty / L, tx / L


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _add_point_edge(p, closed, occ, gx, gy, pd, normal_only, w, F):
    """Add ``w`` times the edge field sampled at each visible point (its normal part if asked)."""
    for i in range(p.shape[0]):
        if occ[i]:
            continue
        fx, fy, ok = _bilinear2(gx, gy, pd, p[i, 0], p[i, 1])
        if not ok:
            continue
        if normal_only:
            nx, ny = _vertex_normal(p, closed, i)
            d = fx * nx + fy * ny
            fx = d * nx
            fy = d * ny
        F[i, 0] += w * fx
        F[i, 1] += w * fy


@nb.njit(cache=True, fastmath=_FM)
def _acc_edge(p, closed, occ, gx, gy, pd, sampling, normal_only, w, F):
    n = p.shape[0]
    if sampling == 0:
        _add_point_edge(p, closed, occ, gx, gy, pd, normal_only, w, F)
        return
    ne = n if closed else n - 1
    for k in range(ne):
        k2 = k + 1 if k + 1 < n else 0
        if occ[k] and occ[k2]:
            continue
        dx = p[k2, 0] - p[k, 0]
        dy = p[k2, 1] - p[k, 1]
        L = math.sqrt(dx * dx + dy * dy)
        ns = max(1, int(L))
        nx = 0.0
        ny = 0.0
        if L > 1e-12:
            nx = -dy / L
            ny = dx / L
        ax = 0.0
        ay = 0.0
        bx = 0.0
        by = 0.0
        for s in range(ns):
            t = (s + 0.5) / ns
            fx, fy, ok = _bilinear2(gx, gy, pd, p[k, 0] + t * dx, p[k, 1] + t * dy)
            if not ok:
                continue
            if normal_only:
                d = fx * nx + fy * ny
                fx = d * nx
                fy = d * ny
            ax += (1.0 - t) * fx
            ay += (1.0 - t) * fy
            bx += t * fx
            by += t * fy
        if not occ[k]:
            F[k, 0] += w * ax / ns
            F[k, 1] += w * ay / ns
        if not occ[k2]:
            F[k2, 0] += w * bx / ns
            F[k2, 1] += w * by / ns


@nb.njit(cache=True, fastmath=_FM)
def _acc_hue(p, occ, hc, hs, hgx, hgy, pd, ref, w, F):
    n = p.shape[0]
    for i in range(n):
        if occ[i]:
            continue
        c, s, ok = _bilinear2(hc, hs, pd, p[i, 0], p[i, 1])
        if not ok:
            continue
        gxv, gyv, _ = _bilinear2(hgx, hgy, pd, p[i, 0], p[i, 1])
        h = math.atan2(s, c) / (2.0 * math.pi)
        d = h - ref[i]
        d -= math.floor(d + 0.5)  # wrap to [-0.5, 0.5)
        F[i, 0] -= w * d * gxv
        F[i, 1] -= w * d * gyv


@nb.njit(cache=True, fastmath=_FM)
def _acc_gravity(p, closed, mode, gpx, gpy, w, F):
    n = p.shape[0]
    if mode == 1:
        for i in range(n):
            dx = gpx - p[i, 0]
            dy = gpy - p[i, 1]
            L = max(math.sqrt(dx * dx + dy * dy), 1.0)
            F[i, 0] += w * dx / L
            F[i, 1] += w * dy / L
        return
    sign = 1.0
    ne = n if closed else n - 1
    if closed:
        area = 0.0
        for k in range(n):
            k2 = k + 1 if k + 1 < n else 0
            area += p[k, 0] * p[k2, 1] - p[k2, 0] * p[k, 1]
        sign = 1.0 if area >= 0 else -1.0
    for k in range(ne):
        k2, dx, dy, L = _edge(p, k)
        if L < 1e-12:
            continue
        fx = -sign * dy / L * 0.5 * w
        fy = sign * dx / L * 0.5 * w
        F[k, 0] += fx
        F[k, 1] += fy
        F[k2, 0] += fx
        F[k2, 1] += fy
    if not closed:  # end points have one edge only: give them the full push
        for k in (0, n - 1):
            kk = 0 if k == 0 else n - 2
            dx = p[kk + 1, 0] - p[kk, 0]
            dy = p[kk + 1, 1] - p[kk, 1]
            L = math.sqrt(dx * dx + dy * dy)
            if L < 1e-12:
                continue
            F[k, 0] += -dy / L * 0.5 * w
            F[k, 1] += dx / L * 0.5 * w


@nb.njit(cache=True, fastmath=_FM)
def _acc_fused(p, closed, rest_len, rest_tot, relative, rest_cos, rest_sin, lbar, occ, gx, gy,
               pd, w_len, w_ang, w_edge, edge_points, normal_only, E, F):
    """Length, angle and (point-sampled) edge forces in one pass over shared edge vectors.

    The same forces as :func:`_acc_length`, :func:`_acc_angle` and
    :func:`_acc_edge` (``sampling == 0``), computing each edge vector and length
    once per iteration (``E[k] = (dx, dy, L)`` of the edge from point k to k + 1).
    ``rest_tot`` is the summed rest length of the contour's edges.
    """
    n = p.shape[0]
    ne = n if closed else n - 1
    cur = 0.0
    for k in range(ne):
        _, dx, dy, L = _edge(p, k)
        E[k, 0] = dx
        E[k, 1] = dy
        E[k, 2] = L
        cur += L
    if w_len != 0.0:
        scale = 1.0
        if relative and rest_tot > 0:
            scale = cur / rest_tot
        for k in range(ne):
            L = E[k, 2]
            if L < 1e-12:
                continue
            k2 = k + 1 if k + 1 < n else 0
            f = w_len * (1.0 - rest_len[k] * scale / L)
            fx = f * E[k, 0]
            fy = f * E[k, 1]
            F[k, 0] += fx
            F[k, 1] += fy
            F[k2, 0] -= fx
            F[k2, 1] -= fy
    if w_ang != 0.0:
        start = 0 if closed else 1
        stop = n if closed else n - 1
        for i in range(start, stop):
            a = i - 1 if i > 0 else n - 1
            b = i + 1 if i + 1 < n else 0
            e1x = E[a, 0]
            e1y = E[a, 1]
            e2x = E[i, 0]
            e2y = E[i, 1]
            l1 = e1x * e1x + e1y * e1y
            l2 = e2x * e2x + e2y * e2y
            if l1 < 1e-12 or l2 < 1e-12:
                continue
            _angle_force(a, i, b, e1x, e1y, e2x, e2y, l1, l2, E[a, 2] * E[i, 2], rest_cos[i],
                         rest_sin[i], lbar[i], w_ang, F)
    if w_edge != 0.0 and edge_points:
        _add_point_edge(p, closed, occ, gx, gy, pd, normal_only, w_edge, F)


@nb.njit(cache=True, parallel=True, fastmath=_FM)
def _relax_batch(pts, starts, closed, rest_len, rest_cos, rest_sin, rest_lbar, ref_hue, occ,
                 gx, gy, hc, hs, hgx, hgy, patches, contour_patch, weights, modes, grav_pts,
                 step, max_step, tol, max_iter, F, M, E, out_iter, out_res):
    n_c = starts.shape[0] - 1
    w_len = weights[0]
    w_ang = weights[1]
    w_edge = weights[2]
    w_hue = weights[3]
    w_grav = weights[4]
    relative = modes[0] == 0
    sampling = modes[1]
    normal_only = modes[2] != 0
    grav_mode = modes[3]
    for c in nb.prange(n_c):
        a = starts[c]
        b = starts[c + 1]
        p = pts[a:b]
        f = F[a:b]
        mag = M[a:b]
        cl = closed[c]
        o = occ[a:b]
        n = b - a
        pd = patches[contour_patch[c]]
        e = E[a:b]
        rl = rest_len[a:b]
        ne = n if cl else n - 1
        rest_tot = 0.0
        for k in range(ne):
            rest_tot += rl[k]
        it = 0
        res = 0.0
        while True:
            for i in range(n):
                f[i, 0] = 0.0
                f[i, 1] = 0.0
            _acc_fused(p, cl, rl, rest_tot, relative, rest_cos[a:b], rest_sin[a:b],
                       rest_lbar[a:b], o, gx, gy, pd, w_len, w_ang, w_edge, sampling == 0,
                       normal_only, e, f)
            if w_edge != 0.0 and sampling != 0:
                _acc_edge(p, cl, o, gx, gy, pd, sampling, normal_only, w_edge, f)
            if w_hue != 0.0:
                _acc_hue(p, o, hc, hs, hgx, hgy, pd, ref_hue[a:b], w_hue, f)
            if w_grav != 0.0:
                _acc_gravity(p, cl, grav_mode, grav_pts[c, 0], grav_pts[c, 1], w_grav, f)
            res = 0.0
            for i in range(n):
                m = math.sqrt(f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1])
                mag[i] = m
                res += m
            if res < tol or it >= max_iter:
                break
            for i in range(n):
                s = step
                d = step * mag[i]
                if d > max_step:
                    s = max_step / mag[i]
                p[i, 0] += s * f[i, 0]
                p[i, 1] += s * f[i, 1]
            it += 1
        out_iter[c] = it
        out_res[c] = res


@nb.njit(cache=True)
def _grey_max(rgb, out):
    """``out[i, j] = max(rgb[i, j, 0:3])`` for a uint8 colour image (any strides)."""
    h = out.shape[0]
    w = out.shape[1]
    for i in range(h):
        for j in range(w):
            r = rgb[i, j, 0]
            g = rgb[i, j, 1]
            b = rgb[i, j, 2]
            m = r if r > g else g
            out[i, j] = m if m > b else b


@nb.njit(cache=True, fastmath=_FM)
def _carry_points(p, idx, q_sub, closed, out):
    """Move the points of one contour with the similarity of the flowed points around them.

    ``idx`` (ascending, starting at 0; ending at ``n - 1`` for an open contour)
    are the flowed points, ``q_sub`` their new positions. The points between
    flowed points ``a`` and ``b`` move by the rotation + uniform scale +
    translation taking ``p[a], p[b]`` to ``q[a], q[b]``; where that is
    degenerate (coincident points) or extreme (scale outside [0.5, 2]) the
    displacement is interpolated linearly instead.
    """
    n = p.shape[0]
    m = idx.shape[0]
    n_seg = m if closed else m - 1
    for s in range(n_seg):
        a = idx[s]
        b = idx[s + 1] if s + 1 < m else idx[0] + n
        s2 = s + 1 if s + 1 < m else 0
        ax = p[a, 0]
        ay = p[a, 1]
        bx = p[b % n, 0]
        by = p[b % n, 1]
        qax = q_sub[s, 0]
        qay = q_sub[s, 1]
        qbx = q_sub[s2, 0]
        qby = q_sub[s2, 1]
        cx = bx - ax
        cy = by - ay
        c2 = cx * cx + cy * cy
        ok = c2 > 1e-18
        rr = 1.0
        ri = 0.0
        if ok:  # ratio = (qb - qa) / (b - a) as complex numbers
            dx = qbx - qax
            dy = qby - qay
            rr = (dx * cx + dy * cy) / c2
            ri = (dy * cx - dx * cy) / c2
            mag2 = rr * rr + ri * ri
            ok = mag2 >= 0.25 and mag2 <= 4.0
        for i in range(a, b):
            k = i % n
            ux = p[k, 0] - ax
            uy = p[k, 1] - ay
            if ok:
                out[k, 0] = qax + rr * ux - ri * uy
                out[k, 1] = qay + ri * ux + rr * uy
            else:
                t = (i - a) / (b - a)
                out[k, 0] = p[k, 0] + (1.0 - t) * (qax - ax) + t * (qbx - bx)
                out[k, 1] = p[k, 1] + (1.0 - t) * (qay - ay) + t * (qby - by)
    if not closed:
        out[n - 1, 0] = q_sub[m - 1, 0]
        out[n - 1, 1] = q_sub[m - 1, 1]


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _bilinear_weights(x0, y0):
    """Integer corner ``(ix, iy)`` below ``(x0, y0)`` and the four bilinear weights."""
    ix = math.floor(x0)
    iy = math.floor(y0)
    w00, w01, w10, w11 = _weights4(x0 - ix, y0 - iy)
    ix = int(ix)
    iy = int(iy)
    return ix, iy, w00, w01, w10, w11


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _bilinear_at(I, y, x, w00, w01, w10, w11, clamp):
    """Bilinear sample of ``I`` with top-left corner ``(x, y)``; edges replicated if ``clamp``."""
    if clamp:
        h, w = I.shape
        ya = min(max(y, 0), h - 1)
        yb = min(max(y + 1, 0), h - 1)
        xa = min(max(x, 0), w - 1)
        xb = min(max(x + 1, 0), w - 1)
        return w00 * I[ya, xa] + w01 * I[ya, xb] + w10 * I[yb, xa] + w11 * I[yb, xb]
    return w00 * I[y, x] + w01 * I[y, x + 1] + w10 * I[y + 1, x] + w11 * I[y + 1, x + 1]


@nb.njit(cache=True, fastmath=_FM)
def _lk_level_setup(I, px, py, r, patch, dIx, dIy):
    """Window of image ``I`` around ``(px, py)`` and its gradient; returns the structure tensor.

    ``I`` is sampled bilinearly on the ``(2r + 3)^2`` grid of unit steps centred
    on the point (pixel centres at integer coordinates, edges replicated), and
    the gradient on the inner ``(2r + 1)^2`` grid by the Scharr stencil
    ``(3, 10, 3) / 32`` per pixel step. Because the grid steps are whole pixels,
    this equals bilinear interpolation of the Scharr derivative images.
    """
    h, w = I.shape
    n = 2 * r + 3
    x0 = px - (r + 1)
    y0 = py - (r + 1)
    ix, iy, w00, w01, w10, w11 = _bilinear_weights(x0, y0)
    clamp = not (ix >= 0 and iy >= 0 and ix + n < w and iy + n < h)
    for a in range(n):
        for b in range(n):
            patch[a, b] = _bilinear_at(I, iy + a, ix + b, w00, w01, w10, w11, clamp)
    a11 = 0.0
    a12 = 0.0
    a22 = 0.0
    m = 2 * r + 1
    for a in range(m):
        for b in range(m):
            # Scharr (3, 10, 3) / 32 per unit step: the gradient in intensity per pixel
            gx = (3.0 * (patch[a, b + 2] - patch[a, b])
                  + 10.0 * (patch[a + 1, b + 2] - patch[a + 1, b])
                  + 3.0 * (patch[a + 2, b + 2] - patch[a + 2, b])) / 32.0
            gy = (3.0 * (patch[a + 2, b] - patch[a, b])
                  + 10.0 * (patch[a + 2, b + 1] - patch[a, b + 1])
                  + 3.0 * (patch[a + 2, b + 2] - patch[a, b + 2])) / 32.0
            dIx[a, b] = gx
            dIy[a, b] = gy
            a11 += gx * gx
            a12 += gx * gy
            a22 += gy * gy
    return a11, a12, a22


@nb.njit(cache=True, fastmath=_FM)
def _lk_mismatch(J, qx, qy, r, patch, dIx, dIy):
    """``sum (J(q + k) - I(p + k)) * grad I(p + k)`` over the window offsets ``k``."""
    h, w = J.shape
    m = 2 * r + 1
    x0 = qx - r
    y0 = qy - r
    ix, iy, w00, w01, w10, w11 = _bilinear_weights(x0, y0)
    clamp = not (ix >= 0 and iy >= 0 and ix + m < w and iy + m < h)
    b1 = 0.0
    b2 = 0.0
    for a in range(m):
        for b in range(m):
            d = _bilinear_at(J, iy + a, ix + b, w00, w01, w10, w11, clamp) - patch[a + 1, b + 1]
            b1 += d * dIx[a, b]
            b2 += d * dIy[a, b]
    return b1, b2


@nb.njit(cache=True, fastmath=_FM)
def _lk_points(A, B, pts, win, max_iter, eps, min_eig, out, status):
    """Pyramidal Lucas-Kanade (Bouguet's scheme) of ``pts`` from pyramid ``A`` to ``B``.

    ``A`` and ``B`` are tuples of 2-D images (level 0 first, each level half the
    size of the one before, as ``cv2.pyrDown`` makes them); ``pts`` are in
    level-0 pixels with pixel centres at integer coordinates. From the top
    level down, each level takes the motion found above (doubled) as its
    start, then runs at most ``max_iter`` Gauss-Newton steps on a
    ``win x win`` window, stopping when a step is shorter than ``eps`` (or
    when it just reverses the previous one, then taking half of it). A point
    is lost (``status`` False) when, at level 0, its window leaves the image
    or its structure tensor's smaller eigenvalue per window pixel is below
    ``min_eig``; at coarser levels such a level is skipped.
    """
    r = win // 2
    n_lev = len(A)
    patch = np.empty((2 * r + 3, 2 * r + 3), np.float32)
    dIx = np.empty((2 * r + 1, 2 * r + 1), np.float32)
    dIy = np.empty((2 * r + 1, 2 * r + 1), np.float32)
    area = float((2 * r + 1) * (2 * r + 1))
    for i in range(pts.shape[0]):
        ok = True
        gx = 0.0
        gy = 0.0
        for lev in range(n_lev - 1, -1, -1):
            I = A[lev]
            J = B[lev]
            h, w = I.shape
            s = 1.0 / (1 << lev)
            px = pts[i, 0] * s
            py = pts[i, 1] * s
            if lev < n_lev - 1:
                gx *= 2.0
                gy *= 2.0
            if px < -r or py < -r or px >= w + r or py >= h + r:
                if lev == 0:
                    ok = False
                continue
            a11, a12, a22 = _lk_level_setup(I, px, py, r, patch, dIx, dIy)
            det = a11 * a22 - a12 * a12
            disc = math.sqrt((a11 - a22) * (a11 - a22) + 4.0 * a12 * a12)
            me = (a22 + a11 - disc) / (2.0 * area)
            if me < min_eig or det < 1e-12:
                if lev == 0:
                    ok = False
                continue
            idet = 1.0 / det
            qx = px + gx
            qy = py + gy
            pdx = 0.0
            pdy = 0.0
            for k in range(max_iter):
                if qx < -r or qy < -r or qx >= w + r or qy >= h + r:
                    if lev == 0:
                        ok = False
                    break
                b1, b2 = _lk_mismatch(J, qx, qy, r, patch, dIx, dIy)
                dx = (a12 * b2 - a22 * b1) * idet
                dy = (a12 * b1 - a11 * b2) * idet
                qx += dx
                qy += dy
                if dx * dx + dy * dy <= eps * eps:
                    break
                if k > 0 and abs(dx + pdx) < 0.01 and abs(dy + pdy) < 0.01:
                    qx -= 0.5 * dx
                    qy -= 0.5 * dy
                    break
                pdx = dx
                pdy = dy
            gx = qx - px
            gy = qy - py
        out[i, 0] = pts[i, 0] + gx
        out[i, 1] = pts[i, 1] + gy
        status[i] = ok


@nb.njit(cache=True)
def _any_self_crossing(p, closed):
    """True if two non-adjacent edges of the polyline ``p`` (n, 2) properly cross."""
    n = p.shape[0]
    m = n if closed else n - 1
    for i in range(m):
        ax, ay = p[i, 0], p[i, 1]
        bx, by = p[(i + 1) % n, 0], p[(i + 1) % n, 1]
        dx1, dy1 = bx - ax, by - ay
        for j in range(i + 2, m):
            if closed and i == 0 and j == m - 1:
                continue
            cx, cy = p[j, 0], p[j, 1]
            ex, ey = p[(j + 1) % n, 0], p[(j + 1) % n, 1]
            s1 = dx1 * (cy - ay) - dy1 * (cx - ax)
            s2 = dx1 * (ey - ay) - dy1 * (ex - ax)
            if s1 * s2 >= 0:
                continue
            dx2, dy2 = ex - cx, ey - cy
            s3 = dx2 * (ay - cy) - dy2 * (ax - cx)
            s4 = dx2 * (by - cy) - dy2 * (bx - cx)
            if s3 * s4 < 0:
                return True
    return False


@nb.njit(cache=True)
def _bilinear_mean(img, pts):
    """Mean of ``img`` (h, w) sampled bilinearly at ``pts`` (n, 2), pixel centres at +0.5."""
    h, w = img.shape
    total = 0.0
    for k in range(pts.shape[0]):
        x = min(max(pts[k, 0] - 0.5, 0.0), w - 1.001)
        y = min(max(pts[k, 1] - 0.5, 0.0), h - 1.001)
        x0, y0 = int(x), int(y)
        fx, fy = x - x0, y - y0
        total += (img[y0, x0] * (1 - fx) * (1 - fy) + img[y0, x0 + 1] * fx * (1 - fy)
                  + img[y0 + 1, x0] * (1 - fx) * fy + img[y0 + 1, x0 + 1] * fx * fy)
    return total / max(pts.shape[0], 1)
