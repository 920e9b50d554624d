"""Joint limits: per-axis Euler ranges and reach cones.

Two kinds of limit restrict the joint rotation ``theta`` of a segment (the
rotation applied after the segment's rest rotation, see
:mod:`fauna_nb.model.kinematics`). Both are expressed relative to the rest
posture, so ``theta = 0`` is the rest posture:

* :class:`RangeLimit` -- minimum and maximum of each Euler angle (radians), in
  the skeleton's intrinsic sequence (default ``"XYZ"``: flexion about local x,
  abduction about y, axial twist about the long axis z). Angles are compared
  modulo ``2 pi`` (each range spans at most one turn).
* :class:`ReachCone` -- a spherical polygon of allowed directions of the
  segment's long axis, plus a range of axial twist. Directions are unit
  vectors in the *joint rest frame*: the parent's frame turned by the
  segment's rest rotation, in which the long axis at rest is ``(0, 0, 1)``.
  (With a zero rest rotation this is the parent's frame.) The rotation is
  split as ``R = S(d) @ Rz(tau)`` (swing-twist decomposition): ``d = R @ e_z``
  is the long-axis direction, ``S(d)`` the smallest rotation taking ``e_z`` to
  ``d`` and ``tau`` the twist about the long axis, in ``(-pi, pi]``.

The polygon must be star-shaped about its centre (by default the normalised
mean of its vertices) and ordered counter-clockwise about it (right-hand rule
about the centre direction, i.e. counter-clockwise seen from outside the
sphere). It is stored as the fan of spherical triangles
``(centre, v_i, v_i+1)``; a direction is inside when it lies in one of them.

Projection (:meth:`JointLimits.project`) returns the nearest allowed rotation:
for a range, each out-of-range angle goes to its nearest bound (on the circle);
for a cone, the direction goes to the nearest point of the polygon (great-circle
distance; the nearest point of a boundary arc or vertex) and the twist to its
nearest bound. Rotations already inside are returned unchanged, so projection
is idempotent. A limit with both a range and a cone alternates the two
projections; if that does not settle, it falls back to the furthest allowed
point on the straight line (in Euler angles) from the rest posture, provided
the rest posture is allowed.

The arithmetic runs in numba kernels. For a whole skeleton use
:class:`LimitTable` (one compiled call projects every joint of a pose, about a
microsecond per joint); :meth:`JointLimits.project` costs a few microseconds
per call, dominated by Python overhead.

Default limits for the horse and human presets are documented in
``docs/joint_limits.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numba
import numpy as np

from .rotations import DEFAULT_SEQUENCE, validate_sequence

__all__ = [
    "JointLimits",
    "LimitTable",
    "RangeLimit",
    "ReachCone",
    "default_horse_limits",
    "default_human_limits",
    "direction_twist_from_euler",
    "with_limits",
]

_TOL = 1e-9
_TWO_PI = 2.0 * math.pi
_AXES = {"X": 0, "Y": 1, "Z": 2}


# ============================================================== numba kernels
@numba.njit(cache=True, nogil=True)
def _euler_to_matrix(a, axes, m):  # pragma: no cover - compiled
    for r in range(3):
        for c in range(3):
            m[r, c] = 1.0 if r == c else 0.0
    for k in range(3):
        ca = math.cos(a[k])
        sa = math.sin(a[k])
        ax = axes[k]
        if ax == 0:
            for r in range(3):
                t1 = m[r, 1]
                t2 = m[r, 2]
                m[r, 1] = t1 * ca + t2 * sa
                m[r, 2] = -t1 * sa + t2 * ca
        elif ax == 1:
            for r in range(3):
                t0 = m[r, 0]
                t2 = m[r, 2]
                m[r, 0] = t0 * ca - t2 * sa
                m[r, 2] = t0 * sa + t2 * ca
        else:
            for r in range(3):
                t0 = m[r, 0]
                t1 = m[r, 1]
                m[r, 0] = t0 * ca + t1 * sa
                m[r, 1] = -t0 * sa + t1 * ca


@numba.njit(cache=True, nogil=True)
def _wrap_near(angle, ref):  # pragma: no cover - compiled
    """``angle`` plus the multiple of 2 pi that brings it closest to ``ref``."""
    return angle + _TWO_PI * np.round((ref - angle) / _TWO_PI)


@numba.njit(cache=True, nogil=True)
def _euler_angles(m, axes):  # pragma: no cover - compiled
    """Intrinsic Tait-Bryan angles ``(a, b, c)`` of ``m`` plus ``sign`` and ``sin b``.

    ``sign`` is +1 for a cyclic sequence (XYZ, YZX, ZXY), else -1. At gimbal
    lock (``|sin b| > 1 - 1e-12``) only ``a + sign sin(b) c`` is determined:
    ``c`` is returned as 0 and ``a`` carries the whole rotation.
    """
    i = axes[0]
    j = axes[1]
    k = axes[2]
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    sb = sign * m[i, k]
    if sb > 1.0:
        sb = 1.0
    elif sb < -1.0:
        sb = -1.0
    b = math.asin(sb)
    if abs(sb) > 1.0 - 1e-12:
        a = math.atan2(sign * m[k, j], m[j, j])
        c = 0.0
    else:
        a = math.atan2(-sign * m[j, k], m[k, k])
        c = math.atan2(-sign * m[i, j], m[i, i])
    return a, b, c, sign, sb


@numba.njit(cache=True, nogil=True)
def _matrix_to_euler_near(m, axes, ref, out):  # pragma: no cover - compiled
    """Tait-Bryan angles of ``m``; of the two solutions, the one nearest ``ref``."""
    a, b, c, _, _ = _euler_angles(m, axes)
    a1 = _wrap_near(a, ref[0])
    b1 = _wrap_near(b, ref[1])
    c1 = _wrap_near(c, ref[2])
    b2r = math.pi - b if b >= 0.0 else -math.pi - b
    a2 = _wrap_near(a + math.pi, ref[0])
    b2 = _wrap_near(b2r, ref[1])
    c2 = _wrap_near(c + math.pi, ref[2])
    d1 = (a1 - ref[0]) ** 2 + (b1 - ref[1]) ** 2 + (c1 - ref[2]) ** 2
    d2 = (a2 - ref[0]) ** 2 + (b2 - ref[1]) ** 2 + (c2 - ref[2]) ** 2
    if d2 < d1:
        out[0] = a2
        out[1] = b2
        out[2] = c2
    else:
        out[0] = a1
        out[1] = b1
        out[2] = c1


@numba.njit(cache=True, nogil=True)
def _swing(d, s):  # pragma: no cover - compiled
    """Smallest rotation taking e_z to the unit vector ``d`` (pi about x if d = -e_z)."""
    x = d[0]
    y = d[1]
    z = d[2]
    if z < -1.0 + 1e-12:
        for r in range(3):
            for c in range(3):
                s[r, c] = 0.0
        s[0, 0] = 1.0
        s[1, 1] = -1.0
        s[2, 2] = -1.0
        return
    h = 1.0 / (1.0 + z)
    s[0, 0] = 1.0 - x * x * h
    s[0, 1] = -x * y * h
    s[0, 2] = x
    s[1, 0] = -x * y * h
    s[1, 1] = 1.0 - y * y * h
    s[1, 2] = y
    s[2, 0] = -x
    s[2, 1] = -y
    s[2, 2] = z


@numba.njit(cache=True, nogil=True)
def _direction_twist(m, d, s):  # pragma: no cover - compiled
    """Fill ``d`` with the long-axis direction of ``m``; return the twist (radians)."""
    nrm = math.sqrt(m[0, 2] ** 2 + m[1, 2] ** 2 + m[2, 2] ** 2)
    for r in range(3):
        d[r] = m[r, 2] / nrm
    _swing(d, s)
    # T = S^T m is a rotation about z; its first column is (cos tau, sin tau, 0)
    t00 = s[0, 0] * m[0, 0] + s[1, 0] * m[1, 0] + s[2, 0] * m[2, 0]
    t10 = s[0, 1] * m[0, 0] + s[1, 1] * m[1, 0] + s[2, 1] * m[2, 0]
    return math.atan2(t10, t00)


@numba.njit(cache=True, nogil=True)
def _cone_inside(d, radial, edge, k, tol):  # pragma: no cover - compiled
    for i in range(k):
        i1 = (i + 1) % k
        if (
            d[0] * radial[i, 0] + d[1] * radial[i, 1] + d[2] * radial[i, 2] >= -tol
            and d[0] * edge[i, 0] + d[1] * edge[i, 1] + d[2] * edge[i, 2] >= -tol
            and -(d[0] * radial[i1, 0] + d[1] * radial[i1, 1] + d[2] * radial[i1, 2]) >= -tol
        ):
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _cone_nearest(d, verts, edge, k, out):  # pragma: no cover - compiled
    """Nearest point of the polygon boundary to the unit vector ``d``."""
    best = -2.0
    for i in range(k):
        i1 = (i + 1) % k
        # vertex candidate
        dv = d[0] * verts[i, 0] + d[1] * verts[i, 1] + d[2] * verts[i, 2]
        if dv > best:
            best = dv
            for r in range(3):
                out[r] = verts[i, r]
        # interior of the arc: projection of d onto the great circle's plane
        dn = d[0] * edge[i, 0] + d[1] * edge[i, 1] + d[2] * edge[i, 2]
        q0 = d[0] - dn * edge[i, 0]
        q1 = d[1] - dn * edge[i, 1]
        q2 = d[2] - dn * edge[i, 2]
        qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        if qn < 1e-12:
            continue
        q0 /= qn
        q1 /= qn
        q2 /= qn
        # between v_i and v_i+1 along the arc: (v_i x q).n >= 0 and (q x v_i+1).n >= 0
        a0 = verts[i, 1] * q2 - verts[i, 2] * q1
        a1 = verts[i, 2] * q0 - verts[i, 0] * q2
        a2 = verts[i, 0] * q1 - verts[i, 1] * q0
        b0 = q1 * verts[i1, 2] - q2 * verts[i1, 1]
        b1 = q2 * verts[i1, 0] - q0 * verts[i1, 2]
        b2 = q0 * verts[i1, 1] - q1 * verts[i1, 0]
        if (a0 * edge[i, 0] + a1 * edge[i, 1] + a2 * edge[i, 2] >= 0.0) and (
            b0 * edge[i, 0] + b1 * edge[i, 1] + b2 * edge[i, 2] >= 0.0
        ):
            dq = d[0] * q0 + d[1] * q1 + d[2] * q2
            if dq > best:
                best = dq
                out[0] = q0
                out[1] = q1
                out[2] = q2


@numba.njit(cache=True, nogil=True)
def _twist_inside(t, tmin, tmax, tol):  # pragma: no cover - compiled
    return tmin - tol <= t <= tmax + tol


@numba.njit(cache=True, nogil=True)
def _twist_clamp(t, tmin, tmax):  # pragma: no cover - compiled
    if tmin <= t <= tmax:
        return t
    dmin = (tmin - t) % _TWO_PI
    dmax = (t - tmax) % _TWO_PI
    return tmin if dmin <= dmax else tmax


@numba.njit(cache=True, nogil=True)
def _range_wrapped(a, lo, hi):  # pragma: no cover - compiled
    if math.isinf(lo) or math.isinf(hi):
        return a
    centre = 0.5 * (lo + hi)
    return centre + ((a - centre + math.pi) % _TWO_PI) - math.pi


@numba.njit(cache=True, nogil=True)
def _range_inside(x, rmin, rmax, tol):  # pragma: no cover - compiled
    for k in range(3):
        w = _range_wrapped(x[k], rmin[k], rmax[k])
        if w < rmin[k] - tol or w > rmax[k] + tol:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _range_project(x, rmin, rmax, tol, out):  # pragma: no cover - compiled
    for k in range(3):
        lo = rmin[k]
        hi = rmax[k]
        w = _range_wrapped(x[k], lo, hi)
        if lo - tol <= w <= hi + tol:
            out[k] = x[k]
        elif math.isinf(lo) or math.isinf(hi):
            out[k] = lo if w < lo else hi
        elif w > hi:
            out[k] = hi if (w - hi) <= (lo + _TWO_PI - w) else lo
        else:
            out[k] = lo if (lo - w) <= (w + _TWO_PI - hi) else hi


@numba.njit(cache=True, nogil=True)
def _cone_ok(x, axes, verts, radial, edge, k, tmin, tmax, tol, m, d, s):  # pragma: no cover
    _euler_to_matrix(x, axes, m)
    tw = _direction_twist(m, d, s)
    return _cone_inside(d, radial, edge, k, tol) and _twist_inside(tw, tmin, tmax, tol)


@numba.njit(cache=True, nogil=True)
def _cone_project(x, axes, verts, radial, edge, k, tmin, tmax, tol, out, m, d, s, dp):
    # pragma: no cover - compiled
    _euler_to_matrix(x, axes, m)
    tw = _direction_twist(m, d, s)
    din = _cone_inside(d, radial, edge, k, tol)
    tin = _twist_inside(tw, tmin, tmax, tol)
    if din and tin:
        for r in range(3):
            out[r] = x[r]
        return
    if din:
        for r in range(3):
            dp[r] = d[r]
    else:
        _cone_nearest(d, verts, edge, k, dp)
    tw2 = _twist_clamp(tw, tmin, tmax) if not tin else tw
    _swing(dp, s)
    ct = math.cos(tw2)
    st = math.sin(tw2)
    # m = S @ Rz(tw2)
    for r in range(3):
        m[r, 0] = s[r, 0] * ct + s[r, 1] * st
        m[r, 1] = -s[r, 0] * st + s[r, 1] * ct
        m[r, 2] = s[r, 2]
    _matrix_to_euler_near(m, axes, x, out)


# Packed per-joint data (see _pack): flags (n, 3) int64 = has_range, has_cone, n_vertices;
# fpar (n, 8) = range min (3), range max (3), twist min, twist max;
# geom (n, kmax, 9) = vertices (3), radial normals (3), edge normals (3).
@numba.njit(cache=True, nogil=True)
def _joint_inside(x, axes, j, flags, fpar, geom, tol, m, d, s):  # pragma: no cover - compiled
    if flags[j, 0] and not _range_inside(x, fpar[j, 0:3], fpar[j, 3:6], tol):
        return False
    if flags[j, 1] and not _cone_ok(x, axes, geom[j, :, 0:3], geom[j, :, 3:6], geom[j, :, 6:9],
                                    flags[j, 2], fpar[j, 6], fpar[j, 7], tol, m, d, s):
        return False
    return True


@numba.njit(cache=True, nogil=True)
def _cone_project_j(x, axes, j, flags, fpar, geom, tol, y, m, d, s, dp):
    # pragma: no cover - compiled
    _cone_project(x, axes, geom[j, :, 0:3], geom[j, :, 3:6], geom[j, :, 6:9], flags[j, 2],
                  fpar[j, 6], fpar[j, 7], tol, y, m, d, s, dp)


@numba.njit(cache=True, nogil=True)
def _project_joint(x, j, axes, flags, fpar, geom, tol, y, m, s, d, dp, zero):
    # pragma: no cover - compiled
    """Project the angles ``x`` of joint ``j`` in place."""
    hr = flags[j, 0]
    hc = flags[j, 1]
    if not hc:
        if hr:
            _range_project(x, fpar[j, 0:3], fpar[j, 3:6], tol, y)
            for r in range(3):
                x[r] = y[r]
        return
    if not hr:
        _cone_project_j(x, axes, j, flags, fpar, geom, tol, y, m, d, s, dp)
        for r in range(3):
            x[r] = y[r]
        return
    # both: alternate projections, then fall back to the segment from the rest posture
    for _ in range(16):
        if _joint_inside(x, axes, j, flags, fpar, geom, tol, m, d, s):
            return
        _cone_project_j(x, axes, j, flags, fpar, geom, tol, y, m, d, s, dp)
        _range_project(y, fpar[j, 0:3], fpar[j, 3:6], tol, x)
    if _joint_inside(x, axes, j, flags, fpar, geom, tol, m, d, s):
        return
    if _joint_inside(zero, axes, j, flags, fpar, geom, tol, m, d, s):
        lo = 0.0
        hi = 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            for r in range(3):
                y[r] = mid * x[r]
            if _joint_inside(y, axes, j, flags, fpar, geom, tol, m, d, s):
                lo = mid
            else:
                hi = mid
        for r in range(3):
            x[r] = lo * x[r]


@numba.njit(cache=True, nogil=True)
def _rows_finite(angles):  # pragma: no cover - compiled
    """Whether every entry of the ``(n, 3)`` array ``angles`` is finite."""
    for row in range(angles.shape[0]):
        for r in range(3):
            if not math.isfinite(angles[row, r]):
                return False
    return True


@numba.njit(cache=True, nogil=True)
def _scratch():  # pragma: no cover - compiled
    """Work arrays of the row kernels: a rotation (3, 3), a swing (3, 3), a direction (3,)."""
    return np.empty((3, 3)), np.empty((3, 3)), np.empty(3)


@numba.njit(cache=True, nogil=True)
def _row_joint(joint, row):  # pragma: no cover - compiled
    """The joint of a row: ``joint[row]``, or 0 when ``joint`` is empty (one joint for all)."""
    return 0 if joint.shape[0] == 0 else joint[row]


@numba.njit(cache=True, nogil=True)
def _project_rows(angles, joint, axes, flags, fpar, geom, tol, out):  # pragma: no cover
    """Project rows of ``angles`` (joint ``joint[row]``, or 0 if ``joint`` is empty).

    Returns False (leaving ``out`` partly written) if an angle is not finite.
    """
    if not _rows_finite(angles):
        return False
    m, s, d = _scratch()
    dp = np.empty(3)
    x = np.empty(3)
    y = np.empty(3)
    zero = np.zeros(3)
    for row in range(angles.shape[0]):
        j = _row_joint(joint, row)
        for r in range(3):
            x[r] = angles[row, r]
        if j >= 0:
            _project_joint(x, j, axes, flags, fpar, geom, tol, y, m, s, d, dp, zero)
        for r in range(3):
            out[row, r] = x[r]
    return True


@numba.njit(cache=True, nogil=True)
def _inside_rows(angles, joint, axes, flags, fpar, geom, tol, out):  # pragma: no cover
    """Inside flags of rows of ``angles``; False return if an angle is not finite."""
    if not _rows_finite(angles):
        return False
    m, s, d = _scratch()
    x = np.empty(3)
    for row in range(angles.shape[0]):
        j = _row_joint(joint, row)
        if j < 0:
            out[row] = True
            continue
        for r in range(3):
            x[r] = angles[row, r]
        out[row] = _joint_inside(x, axes, j, flags, fpar, geom, tol, m, d, s)
    return True


@numba.njit(cache=True, nogil=True)
def _direction_twist_rows(angles, axes, dirs, twists):  # pragma: no cover - compiled
    m, s, d = _scratch()
    for row in range(angles.shape[0]):
        _euler_to_matrix(angles[row], axes, m)
        twists[row] = _direction_twist(m, d, s)
        for r in range(3):
            dirs[row, r] = d[r]


# ============================================================== helpers
def _axes(seq: str) -> np.ndarray:
    validate_sequence(seq)
    return np.array([_AXES[c] for c in seq], dtype=np.int64)


def _tait_bryan(seq: str) -> None:
    if len(set(seq)) != 3:
        raise ValueError(
            f"reach cones need a Tait-Bryan Euler sequence (three distinct axes), got {seq!r}"
        )


def _as_rotations(rotation) -> tuple[np.ndarray, tuple]:
    a = np.asarray(rotation, dtype=float)
    shape = a.shape
    if not shape or shape[-1] != 3:
        raise ValueError(f"rotation must be Euler angles of shape (..., 3), got shape {shape}")
    return _kernel_rows(a.reshape(-1, 3)), shape


def _kernel_rows(a: np.ndarray) -> np.ndarray:
    """C-contiguous, writable float64 (one compiled specialisation of the kernels)."""
    if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=np.float64, order="C")


def _no_joint() -> np.ndarray:
    """Empty joint index: every row belongs to joint 0."""
    return np.empty(0, dtype=np.int64)


_NOT_FINITE = "rotation angles must be finite (no NaN or inf)"


def direction_twist_from_euler(rotation, seq: str = DEFAULT_SEQUENCE):
    """Swing-twist decomposition of joint rotations.

    Parameters
    ----------
    rotation : array_like, shape (..., 3)
        Joint rotations, intrinsic Euler angles in radians.
    seq : str
        Euler sequence.

    Returns
    -------
    direction : ndarray, shape (..., 3)
        Unit long-axis direction ``R @ (0, 0, 1)`` in the joint rest frame.
    twist : ndarray, shape (...)
        Twist about the long axis, radians in ``(-pi, pi]``, with
        ``R = S(direction) @ Rz(twist)``.
    """
    a, shape = _as_rotations(rotation)
    if not np.isfinite(a).all():
        raise ValueError(_NOT_FINITE)
    dirs = np.empty_like(a)
    tw = np.empty(a.shape[0])
    _direction_twist_rows(a, _axes(seq), dirs, tw)
    return dirs.reshape(shape), tw.reshape(shape[:-1])


def _unit_rows(value, what: str) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"{what} must have shape (k, 3), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be finite")
    n = np.linalg.norm(v, axis=1)
    if np.any(n < 1e-12):
        raise ValueError(f"{what} must not contain zero vectors")
    # leave vectors that are already unit untouched, so that normalising is idempotent
    # (exact round trips through to_dict/from_dict)
    n = np.where(np.abs(n - 1.0) <= 1e-15, 1.0, n)
    return v / n[:, None]


# ============================================================== limit classes
class _AsJointLimits:
    """Mixin of the single limits: evaluated through an equivalent :class:`JointLimits`.

    Subclasses (frozen dataclasses) set ``_JOINT_FIELD``, the JointLimits field
    they fill (``"range"`` or ``"cone"``).
    """

    _JOINT_FIELD: ClassVar[str]

    def _joint(self) -> JointLimits:
        # per-instance cache of the equivalent JointLimits (packed kernel arrays)
        lim = self.__dict__.get("_as_joint")
        if lim is None:
            lim = JointLimits(**{self._JOINT_FIELD: self})
            object.__setattr__(self, "_as_joint", lim)
        return lim


@dataclass(frozen=True)
class RangeLimit(_AsJointLimits):
    """Per-axis ranges of the three Euler angles of a joint.

    Parameters
    ----------
    min, max : sequence of 3 float
        Lower and upper bounds (radians) of each Euler angle, in the order of
        the skeleton's sequence (``"XYZ"``: flexion, abduction, twist).
        ``-inf``/``inf`` leave an axis open. A finite range spans at most
        ``2 pi``; angles are compared modulo ``2 pi``.
    """

    _JOINT_FIELD = "range"  # the JointLimits field it fills (see _AsJointLimits)

    min: tuple[float, float, float]
    max: tuple[float, float, float]

    def __post_init__(self):
        lo = np.asarray(self.min, dtype=float)
        hi = np.asarray(self.max, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ValueError(
                f"RangeLimit min and max must be 3 numbers each, got shapes {lo.shape}, {hi.shape}"
            )
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise ValueError("RangeLimit bounds must not be NaN")
        if np.any(lo > hi):
            raise ValueError(f"RangeLimit needs min <= max per axis, got min={lo}, max={hi}")
        finite = np.isfinite(lo) & np.isfinite(hi)
        if np.any((hi - lo)[finite] > _TWO_PI + 1e-12):
            raise ValueError(f"a RangeLimit axis may span at most 2 pi, got min={lo}, max={hi}")
        object.__setattr__(self, "min", tuple(float(v) for v in lo))
        object.__setattr__(self, "max", tuple(float(v) for v in hi))


    @classmethod
    def from_degrees(cls, min_deg, max_deg) -> RangeLimit:
        """Build from bounds in degrees."""
        return cls(tuple(np.radians(min_deg)), tuple(np.radians(max_deg)))

    def contains(self, rotation, seq: str = DEFAULT_SEQUENCE, *, tol: float = _TOL):
        """Whether rotations ``(..., 3)`` are within range; bool or bool array ``(...)``."""
        return self._joint().contains(rotation, seq, tol=tol)

    inside = contains

    def project(self, rotation, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
        """Nearest in-range rotations ``(..., 3)`` (each angle to its nearest bound)."""
        return self._joint().project(rotation, seq)


@dataclass(frozen=True)
class ReachCone(_AsJointLimits):
    """Allowed long-axis directions (a spherical polygon) and a twist range.

    Parameters
    ----------
    polygon : array_like, shape (k, 3)
        ``k >= 3`` directions (normalised here) in the joint rest frame,
        counter-clockwise about ``centre``; the polygon must be star-shaped
        about ``centre`` and each fan triangle ``(centre, v_i, v_i+1)``
        smaller than a hemisphere.
    twist_min, twist_max : float
        Allowed twist about the long axis (swing-twist decomposition),
        radians within ``[-pi, pi]``.
    centre : array_like, shape (3,), optional
        Interior direction the polygon is star-shaped about; defaults to the
        normalised mean of the vertices.

    Raises
    ------
    ValueError
        If the polygon is not counter-clockwise about its centre, does not
        wind exactly once, or a fan triangle is degenerate.
    """

    _JOINT_FIELD = "cone"  # the JointLimits field it fills (see _AsJointLimits)

    polygon: tuple
    twist_min: float = -math.pi
    twist_max: float = math.pi
    centre: tuple | None = None

    def __post_init__(self):
        v = _unit_rows(self.polygon, "ReachCone polygon")
        k = v.shape[0]
        if k < 3:
            raise ValueError(f"a ReachCone polygon needs at least 3 vertices, got {k}")
        if self.centre is None:
            c = v.sum(axis=0)
            if np.linalg.norm(c) < 1e-9:
                raise ValueError("ReachCone polygon vertices average to zero; give a centre")
        else:
            c = np.asarray(self.centre, dtype=float)
            if c.shape != (3,) or not np.all(np.isfinite(c)) or np.linalg.norm(c) < 1e-12:
                raise ValueError(f"ReachCone centre must be a non-zero 3-vector, got {self.centre}")
        c = _unit_rows(c[None], "ReachCone centre")[0]
        tmin, tmax = float(self.twist_min), float(self.twist_max)
        if not (-math.pi - 1e-12 <= tmin <= tmax <= math.pi + 1e-12):
            raise ValueError(
                f"ReachCone twist range must satisfy -pi <= twist_min <= twist_max <= pi, "
                f"got {tmin}..{tmax}"
            )
        if np.any(v @ c < -1.0 + 1e-9):
            raise ValueError("ReachCone vertices must not be antipodal to the centre")
        nxt = np.roll(v, -1, axis=0)
        radial = np.cross(c, v)
        rn = np.linalg.norm(radial, axis=1)
        if np.any(rn < 1e-12):
            raise ValueError("ReachCone vertices must differ from the centre direction")
        radial /= rn[:, None]
        det = np.einsum("ij,ij->i", np.cross(c, v), nxt)
        if np.any(det <= 1e-12):
            bad = np.flatnonzero(det <= 1e-12).tolist()
            raise ValueError(
                "ReachCone polygon must be ordered counter-clockwise about its centre and be "
                f"star-shaped about it; edges starting at vertices {bad} turn the wrong way"
            )
        # sector angles about the centre must add up to one full turn
        u = radial
        ang = np.arctan2(np.einsum("ij,ij->i", np.cross(u, np.roll(u, -1, axis=0)), c[None]),
                         np.einsum("ij,ij->i", u, np.roll(u, -1, axis=0)))
        if abs(ang.sum() - _TWO_PI) > 1e-6:
            raise ValueError(
                "ReachCone polygon must wind once about its centre, winds "
                f"{ang.sum() / _TWO_PI:.3f} times"
            )
        edge = np.cross(v, nxt)
        en = np.linalg.norm(edge, axis=1)
        if np.any(en < 1e-12):
            raise ValueError("ReachCone polygon has repeated or antipodal consecutive vertices")
        edge /= en[:, None]
        object.__setattr__(self, "polygon", tuple(tuple(float(x) for x in row) for row in v))
        object.__setattr__(self, "centre", tuple(float(x) for x in c))
        object.__setattr__(self, "twist_min", tmin)
        object.__setattr__(self, "twist_max", tmax)
        object.__setattr__(self, "_verts", v)
        object.__setattr__(self, "_radial", radial)
        object.__setattr__(self, "_edge", edge)


    @property
    def vertices(self) -> np.ndarray:
        """Polygon vertices as an array ``(k, 3)`` (a copy)."""
        return np.array(self.polygon)

    @classmethod
    def elliptical(cls, x_range, y_range, twist_range=(-math.pi, math.pi), *, n: int = 12,
                   degrees: bool = False) -> ReachCone:
        """Cone through the directions ``Rx(a) @ Ry(b) @ e_z`` on an ellipse of angles.

        Parameters
        ----------
        x_range : (float, float)
            Flexion range ``(min, max)`` about the local x axis.
        y_range : (float, float)
            Abduction range ``(min, max)`` about the (rotated) y axis.
        twist_range : (float, float)
            Allowed twist ``(min, max)``.
        n : int
            Number of polygon vertices (>= 4).
        degrees : bool
            Whether the angles are in degrees (default radians).

        Returns
        -------
        ReachCone
            Vertices at ``a = ca + ha cos(phi)``, ``b = cb + hb sin(phi)``, ordered
            counter-clockwise; centre at ``(ca, cb)``.
        """
        if int(n) != n or n < 4:
            raise ValueError(f"n must be an integer >= 4, got {n!r}")
        conv = np.radians if degrees else np.asarray
        xr = np.asarray(conv(x_range), dtype=float)
        yr = np.asarray(conv(y_range), dtype=float)
        tr = np.asarray(conv(twist_range), dtype=float)
        for name, r in (("x_range", xr), ("y_range", yr), ("twist_range", tr)):
            if r.shape != (2,) or not np.all(np.isfinite(r)) or r[0] > r[1]:
                raise ValueError(f"{name} must be a finite (min, max) pair, got {r}")
        if xr[1] - xr[0] <= 0 or yr[1] - yr[0] <= 0:
            raise ValueError("x_range and y_range must have positive widths")
        phi = np.linspace(0.0, _TWO_PI, int(n), endpoint=False)
        a = xr.mean() + 0.5 * (xr[1] - xr[0]) * np.cos(phi)
        b = yr.mean() + 0.5 * (yr[1] - yr[0]) * np.sin(phi)
        dirs = np.stack([np.sin(b), -np.sin(a) * np.cos(b), np.cos(a) * np.cos(b)], axis=1)
        ca, cb = xr.mean(), yr.mean()
        c = np.array([np.sin(cb), -np.sin(ca) * np.cos(cb), np.cos(ca) * np.cos(cb)])
        if np.dot(np.cross(c, dirs[0]), dirs[1]) < 0:
            dirs = dirs[::-1]
        return cls(dirs, float(tr[0]), float(tr[1]), tuple(c))

    def contains(self, rotation, seq: str = DEFAULT_SEQUENCE, *, tol: float = _TOL):
        """Whether rotations ``(..., 3)`` are inside the cone and twist range."""
        return self._joint().contains(rotation, seq, tol=tol)

    inside = contains

    def contains_direction(self, direction, *, tol: float = _TOL):
        """Whether unit directions ``(..., 3)`` (joint rest frame) lie in the polygon."""
        d = _unit_rows(np.reshape(direction, (-1, 3)), "direction")
        shape = np.shape(direction)[:-1]
        out = np.array([_cone_inside(row, self._radial, self._edge, len(self.polygon), tol)
                        for row in d])
        return out.reshape(shape) if shape else bool(out[0])

    def project(self, rotation, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
        """Nearest rotations ``(..., 3)`` with the direction in the cone and the twist in range."""
        return self._joint().project(rotation, seq)


def _pack(limits_list, seq: str):
    """Arrays for the kernels, ``(axes, flags, fpar, geom)``, from JointLimits-or-None."""
    n = len(limits_list)
    kmax = max([3] + [len(lim.cone.polygon) for lim in limits_list
                      if lim is not None and lim.cone is not None])
    flags = np.zeros((n, 3), dtype=np.int64)
    fpar = np.empty((n, 8))
    fpar[:, 0:3] = -np.inf
    fpar[:, 3:6] = np.inf
    fpar[:, 6] = -math.pi
    fpar[:, 7] = math.pi
    geom = np.zeros((n, kmax, 9))
    for j, lim in enumerate(limits_list):
        if lim is None:
            continue
        if lim.range is not None:
            flags[j, 0] = 1
            fpar[j, 0:3] = lim.range.min
            fpar[j, 3:6] = lim.range.max
        if lim.cone is not None:
            _tait_bryan(seq)
            c = lim.cone
            k = len(c.polygon)
            flags[j, 1] = 1
            flags[j, 2] = k
            geom[j, :k, 0:3] = c._verts
            geom[j, :k, 3:6] = c._radial
            geom[j, :k, 6:9] = c._edge
            fpar[j, 6] = c.twist_min
            fpar[j, 7] = c.twist_max
    return (_axes(seq), flags, fpar, geom)


@dataclass(frozen=True)
class JointLimits:
    """The limits of one joint: an optional Euler range and an optional reach cone.

    Parameters
    ----------
    range : RangeLimit or None
        Per-axis Euler ranges.
    cone : ReachCone or None
        Reach cone with twist range.
    note : str
        Free text, e.g. the anatomical source of the figures (not compared).

    Notes
    -----
    With neither limit the joint is free. See the module docstring for the
    definition of projection.
    """

    range: RangeLimit | None = None
    cone: ReachCone | None = None
    note: str = field(default="", compare=False)

    def __post_init__(self):
        if self.range is not None and not isinstance(self.range, RangeLimit):
            raise TypeError(f"JointLimits.range must be a RangeLimit or None, got "
                            f"{type(self.range).__name__}")
        if self.cone is not None and not isinstance(self.cone, ReachCone):
            raise TypeError(f"JointLimits.cone must be a ReachCone or None, got "
                            f"{type(self.cone).__name__}")
        object.__setattr__(self, "_packed", {})

    def _tables(self, seq: str):
        # per-instance cache of packed arrays, one entry per Euler sequence
        tab = self._packed.get(seq)
        if tab is None:
            tab = _pack([self], seq)
            self._packed[seq] = tab
        return tab

    def to_dict(self) -> dict:
        """A JSON-compatible description (radians); :meth:`from_dict` rebuilds it exactly."""
        rng = None if self.range is None else {"min": list(self.range.min),
                                               "max": list(self.range.max)}
        cone = None
        if self.cone is not None:
            cone = {"polygon": [list(v) for v in self.cone.polygon],
                    "twist_min": self.cone.twist_min, "twist_max": self.cone.twist_max,
                    "centre": list(self.cone.centre)}
        return {"range": rng, "cone": cone, "note": self.note}

    @classmethod
    def from_dict(cls, data: Mapping) -> JointLimits:
        """Rebuild from the output of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise TypeError(f"JointLimits.from_dict needs a mapping, got {type(data).__name__}")
        unknown = set(data) - {"range", "cone", "note"}
        if unknown:
            raise ValueError(f"JointLimits.from_dict: unknown keys {sorted(unknown)}")
        r, c = data.get("range"), data.get("cone")
        rng = None if r is None else RangeLimit(tuple(r["min"]), tuple(r["max"]))
        cone = None if c is None else ReachCone(
            c["polygon"], c["twist_min"], c["twist_max"], c.get("centre"))
        return cls(range=rng, cone=cone, note=str(data.get("note", "")))

    @property
    def is_free(self) -> bool:
        """True when neither a range nor a cone is set."""
        return self.range is None and self.cone is None

    def contains(self, rotation, seq: str = DEFAULT_SEQUENCE, *, tol: float = _TOL):
        """Whether joint rotations are allowed.

        Parameters
        ----------
        rotation : array_like, shape (..., 3)
            Intrinsic Euler angles, radians, in ``seq``.
        seq : str
            Euler sequence (the skeleton's ``euler_sequence``).
        tol : float
            Slack (radians, or dot-product units for the cone) for points on
            the boundary.

        Returns
        -------
        bool or ndarray of bool, shape (...)
        """
        a, shape = _as_rotations(rotation)
        out = np.empty(a.shape[0], dtype=np.bool_)
        if not _inside_rows(a, _no_joint(), *self._tables(seq), float(tol), out):
            raise ValueError(_NOT_FINITE)
        return out.reshape(shape[:-1]) if len(shape) > 1 else bool(out[0])

    inside = contains

    def project(self, rotation, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
        """Nearest allowed joint rotations.

        Parameters
        ----------
        rotation : array_like, shape (..., 3)
            Intrinsic Euler angles, radians, in ``seq``.
        seq : str
            Euler sequence (the skeleton's ``euler_sequence``); must be
            Tait-Bryan when a cone is set.

        Returns
        -------
        ndarray, shape (..., 3)
            Allowed rotations; rows already allowed are returned unchanged.
            Of the two Euler solutions of a projected rotation, the one
            closest to the input is returned.
        """
        a, shape = _as_rotations(rotation)
        out = np.empty_like(a)
        if not _project_rows(a, _no_joint(), *self._tables(seq), _TOL, out):
            raise ValueError(_NOT_FINITE)
        return out.reshape(shape)


@dataclass(frozen=True, eq=False)
class LimitTable:
    """The joint limits of a whole skeleton packed for one compiled call.

    Build with :meth:`from_skeleton`; segments without limits are free.

    Parameters
    ----------
    names : tuple of str
        Segment names, in the skeleton's order.
    seq : str
        Euler sequence.
    arrays : tuple
        Packed kernel arrays (internal).
    """

    names: tuple[str, ...]
    seq: str
    arrays: tuple = field(repr=False)

    def __post_init__(self):
        object.__setattr__(self, "_joints", np.arange(len(self.names), dtype=np.int64))

    @classmethod
    def from_skeleton(cls, skeleton, limits: Mapping | None = None) -> LimitTable:
        """Pack the ``limits`` of every segment (or a mapping name -> JointLimits)."""
        names = tuple(skeleton.names)
        if limits is None:
            lims = [s.limits for s in skeleton.segments]
        else:
            _check_limits_mapping(skeleton, limits, strict=True)
            lims = [limits.get(n) for n in names]
        for n, lim in zip(names, lims, strict=True):
            if lim is not None and not isinstance(lim, JointLimits):
                raise TypeError(f"segment {n!r} has limits of type {type(lim).__name__}, "
                                "expected JointLimits or None")
        return cls(names, skeleton.euler_sequence, _pack(lims, skeleton.euler_sequence))

    @property
    def n_segments(self) -> int:
        """Number of segments (rows of the table)."""
        return len(self.names)

    def _rows(self, rotations):
        a = np.asarray(rotations, dtype=float)
        n = self.n_segments
        if a.ndim < 2 or a.shape[-2:] != (n, 3):
            raise ValueError(f"rotations must have shape (..., {n}, 3), got {a.shape}")
        flat = _kernel_rows(a.reshape(-1, 3))
        reps = flat.shape[0] // n
        joint = self._joints if reps == 1 else np.tile(self._joints, reps)
        return flat, joint, a.shape

    def project(self, rotations) -> np.ndarray:
        """Project every joint of poses ``(..., n_segments, 3)`` onto its limits."""
        flat, joint, shape = self._rows(rotations)
        out = np.empty_like(flat)
        if not _project_rows(flat, joint, *self.arrays, _TOL, out):
            raise ValueError(_NOT_FINITE)
        return out.reshape(shape)

    def project_subset(self, rotations, indices) -> np.ndarray:
        """Project only the joints ``indices`` of one pose ``(n_segments, 3)``; returns a copy."""
        a = np.array(rotations, dtype=float)
        if a.shape != (self.n_segments, 3):
            raise ValueError(f"rotations must have shape ({self.n_segments}, 3), got {a.shape}")
        idx = np.array(indices, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_segments):
            raise ValueError(f"indices must lie in 0..{self.n_segments - 1}, got {indices!r}")
        sub = _kernel_rows(a[idx])
        out = np.empty_like(sub)
        if not _project_rows(sub, idx, *self.arrays, _TOL, out):
            raise ValueError(_NOT_FINITE)
        a[idx] = out
        return a

    def contains(self, rotations, *, tol: float = _TOL) -> np.ndarray:
        """Per-joint allowed flags ``(..., n_segments)`` of poses ``(..., n_segments, 3)``."""
        flat, joint, shape = self._rows(rotations)
        out = np.empty(flat.shape[0], dtype=np.bool_)
        if not _inside_rows(flat, joint, *self.arrays, float(tol), out):
            raise ValueError(_NOT_FINITE)
        return out.reshape(shape[:-1])

    def project_pose(self, pose):
        """A new :class:`~fauna_nb.model.motion.Pose` with every joint projected."""
        from .motion import Pose

        return Pose(self.project(pose.rotations), pose.root_translation.copy())


def _check_limits_mapping(skeleton, limits, *, strict: bool) -> None:
    if not isinstance(limits, Mapping):
        raise TypeError(f"limits must be a mapping of segment name -> JointLimits, got "
                        f"{type(limits).__name__}")
    for k, v in limits.items():
        if v is not None and not isinstance(v, JointLimits):
            raise TypeError(f"limits[{k!r}] must be JointLimits or None, got {type(v).__name__}")
    if strict:
        unknown = sorted(k for k in limits if k not in skeleton)
        if unknown:
            raise ValueError(f"limits name segments not in skeleton {skeleton.name!r}: {unknown}")


def with_limits(skeleton, limits: Mapping, *, strict: bool = True):
    """Attach joint limits to a skeleton's segments.

    Parameters
    ----------
    skeleton : Skeleton
    limits : mapping of str to JointLimits or None
        Limits by segment name; segments not named keep their limits; ``None``
        removes them.
    strict : bool
        Raise ``ValueError`` for names that are not in the skeleton (default);
        with ``False`` such names are ignored.

    Returns
    -------
    Skeleton
        A new skeleton.
    """
    import dataclasses

    _check_limits_mapping(skeleton, limits, strict=strict)
    segs = [
        dataclasses.replace(s, limits=limits[s.name]) if s.name in limits else s
        for s in skeleton.segments
    ]
    return skeleton.replace_segments(segs)


# ============================================================== defaults
def _rng(x, y, z, note: str) -> JointLimits:
    """Range limit from (min, max) degree pairs per axis."""
    return JointLimits(
        range=RangeLimit.from_degrees((x[0], y[0], z[0]), (x[1], y[1], z[1])), note=note
    )


def _cone(x, y, twist, note: str, n: int = 12) -> JointLimits:
    return JointLimits(cone=ReachCone.elliptical(x, y, twist, n=n, degrees=True), note=note)


def default_horse_limits() -> dict[str, JointLimits]:
    """Default joint limits for :func:`fauna_nb.model.presets.horse` (by segment name).

    Angles are relative to the preset's standing-square rest posture, in the
    preset's ``"XYZ"`` sequence (X: sagittal flexion/extension about the
    horse's right-pointing axis, Y: abduction/adduction or lateral bending,
    Z: axial rotation). A positive X rotation turns a segment
    counter-clockwise when seen from the horse's right side (the camera side,
    ``docs/conventions.md``); with the horse
    facing +X (world) that moves the distal end of a leg segment cranially
    and raises the distal end of a neck or head segment. The figures are
    rounded, deliberately generous values of the ranges reported in the
    equine locomotion literature for walk, trot, gallop and jumping, so that
    gallop and jump excursions and the stance hyperextension of the fetlock
    are reachable (sources in ``docs/joint_limits.md``). The root
    (``L1``) is free. Shoulder and hip joints use reach cones.

    Returns
    -------
    dict of str to JointLimits
        A new dictionary on every call.
    """
    lim: dict[str, JointLimits] = {}
    for i in range(2, 7):
        lim[f"L{i}"] = _rng((-4, 4), (-2, 2), (-2, 2), "lumbar intervertebral joint")
    lim["pelvis"] = _rng((-15, 15), (-3, 3), (-3, 3), "lumbosacral joint")
    for i in range(1, 19):
        lim[f"T{i}"] = _rng((-4, 4), (-5, 5), (-4, 4), "thoracic intervertebral joint")
    for i in range(2, 8):
        lim[f"C{i}"] = _rng((-15, 15), (-15, 15), (-10, 10), "cervical intervertebral joint")
    lim["C1"] = _rng((-5, 5), (-5, 5), (-40, 40), "atlanto-axial joint (axial rotation)")
    lim["skull"] = _rng((-45, 45), (-10, 10), (-5, 5), "atlanto-occipital joint")
    lim["jaw"] = _rng((-25, 0), (-5, 5), (-2, 2), "temporomandibular joint (opening = -X)")
    for i in range(1, 19):
        lim[f"Cd{i}"] = _rng((-20, 20), (-20, 20), (-10, 10), "coccygeal joint")
    for side in ("L", "R"):
        lim[f"{side}_eye"] = _rng((-30, 30), (-30, 30), (-5, 5), "eye in orbit")
        lim[f"{side}_ear"] = _rng((-45, 45), (-45, 45), (-90, 90), "ear (pinna)")
    lim["nose"] = _rng((-5, 5), (-5, 5), (-5, 5), "nose (soft tissue)")
    for leg in ("LF", "RF"):
        lim[f"{leg}_scapula"] = _rng((-30, 30), (-8, 8), (-8, 8), "thoracoscapular rotation")
        lim[f"{leg}_shoulder"] = _cone((-45, 45), (-10, 10), (-10, 10),
                                       "scapulohumeral joint; flexion = -X")
        lim[f"{leg}_elbow"] = _rng((-20, 70), (-4, 4), (-4, 4), "elbow; flexion = +X")
        lim[f"{leg}_carpus"] = _rng((-120, 10), (-5, 5), (-5, 5), "carpus; flexion = -X")
    for leg in ("LH", "RH"):
        lim[f"{leg}_hip"] = _cone((-48, 50), (-15, 15), (-10, 10), "coxofemoral joint; "
                                  "flexion = +X")
        lim[f"{leg}_stifle"] = _rng((-75, 40), (-5, 5), (-6, 6), "stifle; flexion = -X")
        lim[f"{leg}_hock"] = _rng((-20, 85), (-3, 3), (-3, 3), "tarsus (hock); flexion = +X")
    for leg in ("LF", "RF", "LH", "RH"):
        lim[f"{leg}_fetlock"] = _rng((-100, 75), (-5, 5), (-5, 5),
                                     "metacarpo/metatarsophalangeal joint; flexion = -X")
        lim[f"{leg}_pastern"] = _rng((-20, 20), (-5, 5), (-5, 5),
                                     "proximal interphalangeal joint; flexion = -X")
        lim[f"{leg}_coffin"] = _rng((-45, 30), (-5, 5), (-5, 5),
                                    "distal interphalangeal joint; flexion = -X")
    return lim


def default_human_limits() -> dict[str, JointLimits]:
    """Default joint limits for :func:`fauna_nb.model.presets.human` (CMU names).

    Angles are relative to the preset's rest posture (the CMU T-pose: legs
    straight down, arms out sideways), in its ``"XYZ"`` sequence with local z
    along each bone. Magnitudes are the clinical active ranges of motion of
    the American Academy of Orthopaedic Surgeons, rounded up. Where the sign
    convention of an axis differs between the left and the right side of the
    CMU frames, or is not pinned by anatomy in the T-pose, the range is made
    symmetric so both sides share one definition; the hips (a reach cone) and
    knees keep their sign (hip flexion is -X, knee flexion +X on both sides).
    The bundled CMU walk lies inside these limits (a test checks it). The root
    ``Hips``, the clavicle joints and the end sites are free.

    Returns
    -------
    dict of str to JointLimits
        A new dictionary on every call.
    """
    lim: dict[str, JointLimits] = {}
    for side in ("Left", "Right"):
        lim[f"{side}UpLeg"] = _cone((-125, 35), (-50, 50), (-50, 50),
                                    "hip: flexion 120 (-X), extension 30, abduction 45, "
                                    "rotation 45 deg", n=16)
        lim[f"{side}Leg"] = _rng((-5, 150), (-5, 5), (-10, 10), "knee: flexion 135-150 (+X)")
        lim[f"{side}Foot"] = _rng((-55, 55), (-40, 40), (-30, 30),
                                  "ankle: plantarflexion 50, dorsiflexion 20, inversion 35 deg")
        lim[f"{side}ToeBase"] = _rng((-45, 45), (-15, 15), (-15, 15), "toes: MTP 40-70 deg")
        lim[f"{side}Arm"] = _rng((-130, 130), (-100, 100), (-100, 100),
                                 "shoulder from the T-pose: flexion 180, abduction 180, "
                                 "rotation 70-90 deg (symmetric)")
        lim[f"{side}ForeArm"] = _rng((-160, 160), (-90, 90), (-160, 160),
                                     "elbow: flexion 150, pronation/supination 80 deg "
                                     "(symmetric; flexion shows on X or Z in the T-pose frames)")
        lim[f"{side}Hand"] = _rng((-80, 80), (-35, 35), (-80, 80),
                                  "wrist: flexion 80, extension 70, deviation 20-30 deg")
    lim["LowerBack"] = _rng((-45, 45), (-30, 30), (-30, 30), "lumbar spine: flexion 80 "
                            "(trunk), extension 25, lateral 35, rotation 45 deg, shared")
    lim["Spine"] = _rng((-30, 30), (-25, 25), (-30, 30), "thoracolumbar spine (share)")
    lim["Spine1"] = _rng((-30, 30), (-25, 25), (-30, 30), "thoracic spine (share)")
    lim["Neck"] = _rng((-45, 45), (-45, 45), (-45, 45), "cervical spine: flexion 45, "
                       "extension 45, lateral 45, rotation 60 deg, shared")
    lim["Neck1"] = _rng((-45, 45), (-45, 45), (-45, 45), "upper cervical spine (share)")
    lim["Head"] = _rng((-45, 45), (-30, 30), (-45, 45), "atlanto-occipital/axial (share)")
    return lim
