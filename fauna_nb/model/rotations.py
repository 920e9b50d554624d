"""Rotation conversions: Euler angles, rotation matrices, quaternions, slerp.

Conventions (pinned by ``tests/model/test_rotations.py`` and stated in
``docs/conventions.md``):

* Angles are radians.
* Euler sequences are **intrinsic** and written in upper case, e.g. ``"XYZ"``
  means: rotate about the body X axis, then about the *new* Y axis, then about
  the *new* Z axis. The matrix is ``R = Rx(a) @ Ry(b) @ Rz(c)``. The default
  joint sequence of fauna_nb is ``"XYZ"``: flexion (X), then abduction (Y),
  then axial twist about the segment's long axis (Z).
* Rotation matrices act on column vectors: ``v_parent = R @ v_local``.
* Quaternions are scalar-first ``(w, x, y, z)``, unit norm, with ``w >= 0``
  returned by the converters.

Every function is vectorised over leading axes: an input of shape
``(..., 3)`` gives ``(..., 3, 3)`` and so on.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DEFAULT_SEQUENCE",
    "axis_angle_from_matrix",
    "euler_from_matrix",
    "euler_from_quaternion",
    "matrix_from_axis_angle",
    "axis_indices",
    "matrix_from_euler",
    "matrix_from_quaternion",
    "quaternion_from_euler",
    "quaternion_from_matrix",
    "slerp",
    "validate_sequence",
]

DEFAULT_SEQUENCE = "XYZ"
#: the package's one axis map: letter -> component index
AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
_AXIS_INDEX = AXIS_INDEX


def axis_indices(seq: str) -> np.ndarray:
    """The axes of an Euler sequence as component indices: ``"ZXY"`` -> ``[2, 0, 1]`` (int64)."""
    return np.array([AXIS_INDEX[c] for c in validate_sequence(seq)], dtype=np.int64)


def validate_sequence(seq: str) -> str:
    """Check an intrinsic Euler sequence such as ``"XYZ"`` or ``"ZXY"``.

    Parameters
    ----------
    seq : str
        Three upper-case axis letters, no axis repeated twice in a row.

    Returns
    -------
    str
        The sequence, unchanged.
    """
    if not isinstance(seq, str) or len(seq) != 3 or any(c not in _AXIS_INDEX for c in seq):
        raise ValueError(
            f"Euler sequence must be three letters from 'XYZ' (e.g. 'XYZ'), got {seq!r}"
        )
    if seq[0] == seq[1] or seq[1] == seq[2]:
        raise ValueError(f"Euler sequence must not repeat an axis consecutively, got {seq!r}")
    return seq


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    c = np.cos(angle)
    s = np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def matrix_from_euler(angles, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
    """Rotation matrices from intrinsic Euler angles.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        Angles in radians, in the order of ``seq``.
    seq : str
        Intrinsic sequence, e.g. ``"XYZ"`` (default) or ``"ZXY"``.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``R = R_seq[0](a0) @ R_seq[1](a1) @ R_seq[2](a2)``.
    """
    validate_sequence(seq)
    a = np.asarray(angles, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"angles must have shape (..., 3), got {a.shape}")
    if seq == "XYZ":
        return _matrix_from_xyz(a)
    r = _elementary(_AXIS_INDEX[seq[0]], a[..., 0])
    r = r @ _elementary(_AXIS_INDEX[seq[1]], a[..., 1])
    return r @ _elementary(_AXIS_INDEX[seq[2]], a[..., 2])


def _matrix_from_xyz(a: np.ndarray) -> np.ndarray:
    """Closed form of ``Rx(a) @ Ry(b) @ Rz(c)`` (faster than three products)."""
    ca, cb, cc = np.cos(a[..., 0]), np.cos(a[..., 1]), np.cos(a[..., 2])
    sa, sb, sc = np.sin(a[..., 0]), np.sin(a[..., 1]), np.sin(a[..., 2])
    out = np.empty(a.shape[:-1] + (3, 3))
    out[..., 0, 0] = cb * cc
    out[..., 0, 1] = -cb * sc
    out[..., 0, 2] = sb
    out[..., 1, 0] = ca * sc + sa * sb * cc
    out[..., 1, 1] = ca * cc - sa * sb * sc
    out[..., 1, 2] = -sa * cb
    out[..., 2, 0] = sa * sc - ca * sb * cc
    out[..., 2, 1] = sa * cc + ca * sb * sc
    out[..., 2, 2] = ca * cb
    return out


def _check_matrix(R) -> np.ndarray:
    m = np.asarray(R, dtype=float)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrices must have shape (..., 3, 3), got {m.shape}")
    return m


def euler_from_matrix(R, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
    """Intrinsic Euler angles from rotation matrices.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices.
    seq : str
        Intrinsic sequence of three distinct axes (Tait-Bryan), e.g. ``"XYZ"``
        or ``"ZXY"``.

    Returns
    -------
    ndarray, shape (..., 3)
        Angles in radians; the middle angle lies in ``[-pi/2, pi/2]``, the
        others in ``(-pi, pi]``. At gimbal lock (middle angle ``+-pi/2``) the
        third angle is set to zero.
    """
    validate_sequence(seq)
    if len(set(seq)) != 3:
        raise ValueError(
            f"euler_from_matrix supports Tait-Bryan sequences (three distinct axes), got {seq!r}"
        )
    m = _check_matrix(R)
    i, j, k = (_AXIS_INDEX[c] for c in seq)
    # parity: +1 for cyclic (XYZ, YZX, ZXY), -1 for anticyclic
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    sb = np.clip(sign * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sb)
    a = np.arctan2(-sign * m[..., j, k], m[..., k, k])
    c = np.arctan2(-sign * m[..., i, j], m[..., i, i])
    lock = np.abs(sb) > 1.0 - 1e-12
    if np.any(lock):
        # Only a + c (or a - c) is defined; put it all in the first angle.
        a_lock = np.arctan2(sign * m[..., k, j], m[..., j, j])
        a = np.where(lock, a_lock, a)
        c = np.where(lock, 0.0, c)
    return np.stack([a, b, c], axis=-1)


def quaternion_from_matrix(R) -> np.ndarray:
    """Unit quaternions ``(w, x, y, z)`` with ``w >= 0`` from rotation matrices.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 4)
    """
    m = _check_matrix(R)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack(
        [
            1.0 + tr,
            1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
        ],
        axis=-1,
    )
    best = np.argmax(cand, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    # Each branch uses the largest component as divisor, for accuracy.
    w = np.stack(
        [
            cand[..., 0],
            m[..., 2, 1] - m[..., 1, 2],
            m[..., 0, 2] - m[..., 2, 0],
            m[..., 1, 0] - m[..., 0, 1],
        ],
        axis=-1,
    )
    x = np.stack(
        [
            m[..., 2, 1] - m[..., 1, 2],
            cand[..., 1],
            m[..., 1, 0] + m[..., 0, 1],
            m[..., 0, 2] + m[..., 2, 0],
        ],
        axis=-1,
    )
    y = np.stack(
        [
            m[..., 0, 2] - m[..., 2, 0],
            m[..., 1, 0] + m[..., 0, 1],
            cand[..., 2],
            m[..., 2, 1] + m[..., 1, 2],
        ],
        axis=-1,
    )
    z = np.stack(
        [
            m[..., 1, 0] - m[..., 0, 1],
            m[..., 0, 2] + m[..., 2, 0],
            m[..., 2, 1] + m[..., 1, 2],
            cand[..., 3],
        ],
        axis=-1,
    )
    sel = best[..., None]
    q[..., 0] = np.take_along_axis(w, sel, -1)[..., 0]
    q[..., 1] = np.take_along_axis(x, sel, -1)[..., 0]
    q[..., 2] = np.take_along_axis(y, sel, -1)[..., 0]
    q[..., 3] = np.take_along_axis(z, sel, -1)[..., 0]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def matrix_from_quaternion(q) -> np.ndarray:
    """Rotation matrices from quaternions ``(w, x, y, z)`` (normalised first).

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4), got {q.shape}")
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0) or not np.all(np.isfinite(n)):
        raise ValueError("quaternions must be finite and non-zero")
    w, x, y, z = np.moveaxis(q / n, -1, 0)
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def quaternion_from_euler(angles, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
    """Quaternions ``(..., 4)`` from intrinsic Euler angles ``(..., 3)``."""
    return quaternion_from_matrix(matrix_from_euler(angles, seq))


def euler_from_quaternion(q, seq: str = DEFAULT_SEQUENCE) -> np.ndarray:
    """Intrinsic Euler angles ``(..., 3)`` from quaternions ``(..., 4)``."""
    return euler_from_matrix(matrix_from_quaternion(q), seq)


def matrix_from_axis_angle(axis, angle) -> np.ndarray:
    """Rotation matrices from axes and angles (Rodrigues).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes (normalised here; must be non-zero).
    angle : array_like, shape (...)
        Angles in radians, right-hand rule about ``axis``.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    a = np.asarray(axis, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"axis must have shape (..., 3), got {a.shape}")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("rotation axis must be non-zero")
    a = a / n
    t = np.asarray(angle, dtype=float)
    c, s = np.cos(t)[..., None, None], np.sin(t)[..., None, None]
    x, y, z = a[..., 0], a[..., 1], a[..., 2]
    K = np.zeros(np.broadcast_shapes(a.shape[:-1], t.shape) + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -z, y
    K[..., 1, 0], K[..., 1, 2] = z, -x
    K[..., 2, 0], K[..., 2, 1] = -y, x
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def axis_angle_from_matrix(R) -> tuple[np.ndarray, np.ndarray]:
    """Axes ``(..., 3)`` and angles ``(...)`` in ``[0, pi]`` from rotation matrices.

    The identity gives axis ``(0, 0, 1)`` and angle 0.
    """
    q = quaternion_from_matrix(R)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    safe = s > 1e-15
    axis = np.where(safe[..., None], q[..., 1:] / np.where(safe, s, 1.0)[..., None], [0, 0, 1.0])
    return axis, angle


def slerp(q0, q1, t) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        End quaternions ``(w, x, y, z)``; the shorter arc is taken.
    t : array_like, shape (...) or scalar
        Interpolation parameter; 0 gives ``q0`` and 1 gives ``q1``.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    a = np.asarray(q0, dtype=float)
    b = np.asarray(q1, dtype=float)
    if a.shape[-1:] != (4,) or b.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4), got {a.shape} and {b.shape}")
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-9
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, sin_t))
    w1 = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, sin_t))
    out = w0 * a + w1 * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)
