"""Relaxation: move control points along the summed forces until they balance.

Explicit gradient-descent iterations in one numba kernel (parallel over
contours). Each iteration computes every force at the current positions, stops
if the *summed force magnitude* ``sum_i |F_i|`` over the contour is below
``tol``, and otherwise moves each point by ``step * F_i`` clamped to
``max_step`` pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from ._kernels import _any_self_crossing, _relax_batch
from .contour import as_points
from .forces import ForceField, Forces, RestShape, rest_shape

__all__ = ["RelaxResult", "relax", "relax_many"]


@dataclass(frozen=True, eq=False)
class RelaxResult:
    """Outcome of relaxing one or more contours on one frame.

    Attributes
    ----------
    points : list of numpy.ndarray, each (n_i, 2)
        Relaxed control points in pixels.
    iterations : numpy.ndarray, shape (n_contours,), int
        Iterations run (moves made) per contour.
    residual : numpy.ndarray, shape (n_contours,), float
        Summed force magnitude at the final evaluation.
    converged : numpy.ndarray, shape (n_contours,), bool
        ``residual < tol`` (False for an untangled contour).
    untangled : numpy.ndarray, shape (n_contours,), bool
        True where the relaxed contour crossed itself and its start was
        returned instead (``untangle=True``).
    """

    points: list
    iterations: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    untangled: np.ndarray | None = None


def _check_pos(name, value, *, allow_zero=False):
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) or (
            value < 0 if allow_zero else value <= 0):
        raise ValueError(f"{name} must be a {'non-negative' if allow_zero else 'positive'} "
                         f"finite number; got {value!r}")
    return float(value)


def relax_many(contours, field: ForceField, *, forces: Forces | None = None, rests=None,
               occluded=None, ref_hues=None, gravity_points=None, max_iter: int = 200,
               tol: float = 0.05, step: float = 1.0, max_step: float = 1.0,
               untangle: bool = True) -> RelaxResult:
    """Relax several contours on one frame in a single compiled call.

    Parameters
    ----------
    contours : sequence of (points, closed)
        ``points`` array_like (n_i, 2) in pixels, ``closed`` bool.
    field : ForceField
        The frame's precomputed images (:func:`~fauna_nb.contours.forces.prepare_field`),
        with one patch shared by all contours or one patch per contour.
    forces : Forces, optional
        Weights and modes; default ``Forces()``.
    rests : sequence of RestShape or None, optional
        Shapes the internal forces restore (default: each contour's input shape).
    occluded : sequence of bool arrays (n_i,) or None, optional
        Occluded points get no image force.
    ref_hues : sequence of arrays (n_i,) or None, optional
        Reference hues for the hue force (required when ``forces.hue != 0``).
    gravity_points : sequence of (x, y) or None, optional
        Per-contour gravity targets; default ``forces.gravity_point``.
    max_iter : int
        Iteration limit.
    tol : float
        Stop when the summed force magnitude of a contour is below this.
    step : float
        Pixels moved per unit force per iteration.
    max_step : float
        Largest move of a point in one iteration, pixels.
    untangle : bool
        Never return a self-crossing contour: where relaxation made a contour
        that did not cross itself cross itself, its starting points are
        returned instead (marked in ``untangled``, not converged).

    Returns
    -------
    RelaxResult
    """
    forces = Forces() if forces is None else forces
    if not isinstance(forces, Forces):
        raise TypeError(f"forces must be a Forces; got {type(forces).__name__}")
    if not isinstance(field, ForceField):
        raise TypeError(f"field must be a ForceField; got {type(field).__name__}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, Integral) or max_iter < 0:
        raise ValueError(f"max_iter must be an integer >= 0; got {max_iter!r}")
    tol = _check_pos("tol", tol, allow_zero=True)
    step = _check_pos("step", step)
    max_step = _check_pos("max_step", max_step)
    contours = list(contours)
    k = len(contours)
    if k == 0:
        return RelaxResult([], np.zeros(0, int), np.zeros(0), np.zeros(0, bool))
    pts_list, closed = [], np.zeros(k, dtype=np.bool_)
    for j, item in enumerate(contours):
        try:
            pts, cl = item
        except (TypeError, ValueError):
            raise TypeError("contours must be a sequence of (points, closed) pairs") from None
        if not isinstance(cl, (bool, np.bool_)):
            raise TypeError(f"contour {j}: closed must be a bool; got {type(cl).__name__}")
        pts_list.append(as_points(pts, name=f"contour {j} points", min_points=3 if cl else 2))
        closed[j] = cl
    sizes = np.array([len(p) for p in pts_list])
    starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)

    def per_contour(seq, name, fill, dtype):
        out = np.empty(starts[-1], dtype=dtype)
        if seq is None:
            out[:] = fill
            return out
        seq = list(seq)
        if len(seq) != k:
            raise ValueError(f"{name} must have one entry per contour ({k}); got {len(seq)}")
        for j, v in enumerate(seq):
            if v is None:
                out[starts[j]:starts[j + 1]] = fill
                continue
            arr = np.asarray(v)
            if arr.shape != (sizes[j],):
                raise ValueError(f"{name}[{j}] must have shape ({sizes[j]},); got {arr.shape}")
            if dtype is np.bool_ and arr.dtype != bool:
                raise ValueError(f"{name}[{j}] must be bool; got {arr.dtype}")
            out[starts[j]:starts[j + 1]] = arr
        return out

    occ = per_contour(occluded, "occluded", False, np.bool_)
    if forces.hue != 0:
        if ref_hues is None:
            raise ValueError("forces.hue != 0 needs ref_hues (sample them in the user frame)")
        if not field.has_hue:
            raise ValueError("forces.hue != 0 needs a ForceField prepared with a hue image")
    ref = per_contour(ref_hues, "ref_hues", 0.0, np.float64)
    if not np.isfinite(ref).all():
        raise ValueError("ref_hues must be finite")

    rest_len = np.empty(starts[-1])
    rest_cos = np.empty(starts[-1])
    rest_sin = np.empty(starts[-1])
    rest_lbar = np.empty(starts[-1])
    rests = [None] * k if rests is None else list(rests)
    if len(rests) != k:
        raise ValueError(f"rests must have one entry per contour ({k}); got {len(rests)}")
    for j, r in enumerate(rests):
        if r is None:
            r = rest_shape(pts_list[j], closed=bool(closed[j]))
        elif not isinstance(r, RestShape) or r.lengths.shape != (sizes[j],):
            raise ValueError(f"rests[{j}] must be a RestShape for {sizes[j]} points")
        sl = slice(starts[j], starts[j + 1])
        rest_len[sl], rest_cos[sl], rest_sin[sl], rest_lbar[sl] = r.lengths, r.cos, r.sin, r.lbar

    gp = np.zeros((k, 2))
    if gravity_points is not None:
        gpl = list(gravity_points)
        if len(gpl) != k:
            raise ValueError(f"gravity_points must have one entry per contour ({k})")
        for j, g in enumerate(gpl):
            g = forces.gravity_point if g is None else g
            if g is not None:
                gp[j] = np.asarray(g, dtype=np.float64)
    elif forces.gravity_point is not None:
        gp[:] = forces.gravity_point
    if forces.gravity != 0 and forces.gravity_mode == "point" and not np.isfinite(gp).all():
        raise ValueError("gravity points must be finite")

    if field.n_patches == 1:
        contour_patch = np.zeros(k, np.int64)
    elif field.n_patches == k:
        contour_patch = np.arange(k, dtype=np.int64)
    else:
        raise ValueError(f"field has {field.n_patches} patches: give one (shared) or one per "
                         f"contour ({k})")
    pts = np.ascontiguousarray(np.concatenate(pts_list, axis=0))
    F = np.empty_like(pts)
    M = np.empty(len(pts))
    E = np.empty((len(pts), 3))
    out_iter = np.zeros(k, dtype=np.int64)
    out_res = np.zeros(k)
    _relax_batch(pts, starts, closed, rest_len, rest_cos, rest_sin, rest_lbar, ref, occ,
                 field.gx, field.gy, field.hue_c, field.hue_s, field.hue_gx, field.hue_gy,
                 field.patches, contour_patch, forces._weights(),
                 forces._modes(), gp, step, max_step, tol, int(max_iter), F, M, E, out_iter,
                 out_res)
    out_pts = [pts[starts[j]:starts[j + 1]].copy() for j in range(k)]
    conv = out_res < tol
    untangled = np.zeros(k, dtype=bool)
    if untangle:
        for j in range(k):
            if _any_self_crossing(out_pts[j], bool(closed[j])) and not _any_self_crossing(
                    np.ascontiguousarray(pts_list[j], dtype=np.float64), bool(closed[j])):
                out_pts[j] = np.array(pts_list[j], dtype=np.float64)
                untangled[j] = True
    conv &= ~untangled
    return RelaxResult(out_pts, out_iter, out_res, conv, untangled)


def relax(points, field: ForceField, *, closed: bool = False, forces: Forces | None = None,
          rest: RestShape | None = None, occluded=None, ref_hue=None, gravity_point=None,
          max_iter: int = 200, tol: float = 0.05, step: float = 1.0, max_step: float = 1.0,
          untangle: bool = True) -> tuple[np.ndarray, int, float]:
    """Relax one contour on one frame.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Starting control points in pixels.
    field : ForceField
        The frame's precomputed images.
    closed : bool
        Whether the contour is closed.
    forces, max_iter, tol, step, max_step, untangle
        See :func:`relax_many` (by default a self-crossing result is replaced by
        the starting points).
    rest : RestShape, optional
        Shape the internal forces restore; default the starting shape.
    occluded : array_like of bool, shape (n,), optional
    ref_hue : array_like, shape (n,), optional
    gravity_point : (x, y), optional

    Returns
    -------
    points : numpy.ndarray, shape (n, 2)
    iterations : int
    residual : float
        Summed force magnitude at the final evaluation.
    """
    r = relax_many([(points, closed)], field, forces=forces, rests=[rest],
                   occluded=None if occluded is None else [occluded],
                   ref_hues=None if ref_hue is None else [ref_hue],
                   gravity_points=None if gravity_point is None else [gravity_point],
                   max_iter=max_iter, tol=tol, step=step, max_step=max_step,
                   untangle=untangle)
    return r.points[0], int(r.iterations[0]), float(r.residual[0])
