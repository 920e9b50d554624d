"""Pull the model through a clip: the public entry point :func:`pull`.

Anchored contour vertices pull the skeleton into place frame by frame, either
with the paper's kinematic adjustments (``method="torque"``,
:mod:`fauna_nb.capture.pull_torque`) or by damped least squares
(``method="lsq"``, :mod:`fauna_nb.capture.pull_lsq`). Vertices anchored to
the world pseudo-segment measure the camera's motion, which is removed from
the subject's tracks first (:mod:`fauna_nb.capture.camera_motion`). With
``settings.occlusion`` hidden anchors (:mod:`fauna_nb.capture.occlusion`)
do not pull.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.motion import Motion
from fauna_nb.model.skeleton import Skeleton

from ._kernels import OUT, PLANE, TRANSLATE, XAXIS
from .anchors import Anchors
from .branches import (
    align_to_prediction,
    bone_depths,
    branch_segments,
    choose_branches,
    predicted_depths,
)
from .camera import OrthographicCamera, PerspectiveCamera
from .camera_motion import remove_camera_motion, world_motion_from_tracks
from .occlusion import hidden_anchors
from .pull_lsq import lsq_pull_frame, temporal_blocks
from .pull_settings import PullSettings, resolve_settings
from .pull_torque import torque_pull_frame

__all__ = ["PullResult", "pull", "prepare_problem"]

_METHODS = ("torque", "lsq")


@dataclass(frozen=True, eq=False)
class PullResult:
    """What :func:`pull` returns.

    Attributes
    ----------
    motion : Motion
        Pulled motion (frames not pulled keep the initial motion).
    residuals : ndarray, shape (n_frames,)
        Mean pixel distance between visible vertices and their projected
        anchors, per frame (NaN where no vertex is visible).
    point_residuals : ndarray, shape (n_frames, n_points)
        Pixel distance per vertex (NaN where absent); world-anchored vertices
        are measured against the recovered camera motion.
    hidden : ndarray of bool, shape (n_frames, n_points)
        Vertices found hidden by the occlusion test (all False without it).
    frames : ndarray of int
        The frames that were pulled.
    iterations : ndarray of int, shape (n_frames,)
        Sweeps (torque) or LM iterations (lsq) per frame; 0 where not pulled.
    camera_motion : ndarray, shape (n_frames, 2, 3) or None
        Reference -> frame image similarity of the world, when world anchors exist.
    method : str
    settings : PullSettings
    branch_flips : ndarray of int, shape (n_frames,) or None
        Bones whose depth branch :mod:`fauna_nb.capture.branches` reflected, per frame,
        in the prediction before the solve or after it (with ``settings.branches``).
    """

    motion: Motion
    residuals: np.ndarray
    point_residuals: np.ndarray
    hidden: np.ndarray
    frames: np.ndarray
    iterations: np.ndarray
    camera_motion: np.ndarray | None
    method: str
    settings: PullSettings
    branch_flips: np.ndarray | None = None


def _camera_vector(camera) -> np.ndarray:
    if isinstance(camera, OrthographicCamera):
        return np.array([camera.scale, camera.cx, camera.cy, np.inf])
    if isinstance(camera, PerspectiveCamera):
        return np.array([camera.focal, camera.cx, camera.cy, camera.distance])
    raise TypeError(
        f"camera must be an OrthographicCamera or PerspectiveCamera, got {type(camera).__name__}"
    )


class _Problem:
    """Arrays of one pull problem (skeleton, subject anchors, settings, camera)."""

    def __init__(self, skeleton: Skeleton, anchors: Anchors, camera, resolved, *,
                 translate_z: bool = False):
        n = skeleton.n_segments
        self.skeleton = skeleton
        self.camera = camera
        self.cam = _camera_vector(camera)
        self.rest = np.ascontiguousarray(skeleton.rest_matrices, dtype=float)
        self.parents = np.ascontiguousarray(skeleton.parents, dtype=np.int64)
        axes = {"X": 0, "Y": 1, "Z": 2}
        self.axes = np.array([axes[c] for c in skeleton.euler_sequence], dtype=np.int64)
        if len(set(skeleton.euler_sequence)) != 3:
            raise ValueError(
                f"the pull needs a Tait-Bryan Euler sequence, got {skeleton.euler_sequence!r}"
            )
        sub = np.ones(n, dtype=np.int64)
        for i in range(n - 1, 0, -1):
            sub[self.parents[i]] += sub[i]
        self.subtree_end = np.arange(n, dtype=np.int64) + sub
        self.world = np.empty((n, 4, 4))
        self.subject = np.flatnonzero(~anchors.is_world)
        self.pseg = np.ascontiguousarray(anchors.segment[self.subject], dtype=np.int64)
        self.plocal = np.ascontiguousarray(anchors.local[self.subject], dtype=float)
        self.adjust = np.ascontiguousarray(resolved.adjust, dtype=np.int64)
        self.lower = np.ascontiguousarray(resolved.lower)
        self.upper = np.ascontiguousarray(resolved.upper)
        # "at the joint": closer than a millionth of the largest segment
        eps = 1e-6 * max(float(skeleton.lengths.max()), 1e-9)
        # influence lists (CSR): vertices whose anchors can move with segment i
        ptr = [0]
        idx = []
        at_origin = np.linalg.norm(self.plocal, axis=1) < eps
        for i in range(n):
            below = (self.pseg >= i) & (self.pseg < self.subtree_end[i])
            mode = resolved.influence[i]
            # own vertices, and vertices at a child's joint (rigid with this segment)
            own = (self.pseg == i) | ((self.parents[self.pseg] == i) & at_origin)
            if mode == 0:  # auto: own vertices when any lies off the joint, else all below
                off = np.where(
                    self.pseg == i,
                    ~at_origin,
                    np.linalg.norm(skeleton.rest_translations[self.pseg], axis=1) > eps,
                )
                mode = 1 if np.any(own & off) else 3
                if mode == 3:
                    # driven only by distal vertices, the out-of-plane turn is ill-posed
                    # (their depth follows the distal joints) and makes the sweeps oscillate
                    self.adjust[i] &= ~OUT
            if mode == 1:
                sel = own
            elif mode == 2:
                sel = below & (resolved.chain[self.pseg] == resolved.chain[i])
            else:
                sel = below
            idx.extend(np.flatnonzero(sel).tolist())
            ptr.append(len(idx))
        self.infl_ptr = np.array(ptr, dtype=np.int64)
        self.infl_idx = np.array(idx, dtype=np.int64)
        # vertices of the root translation
        tmode = resolved.translate_influence
        root_own = (self.pseg == 0) | ((self.parents[self.pseg] == 0) & at_origin)
        tsel = root_own
        if tmode >= 2 or not np.any(tsel):
            tsel = resolved.chain[self.pseg] == resolved.chain[0]
        if tmode >= 3 or not np.any(tsel):
            tsel = np.ones(len(self.pseg), dtype=bool)
        self.trans_idx = np.flatnonzero(tsel).astype(np.int64)
        # ---- optimisation parameters
        # a segment is adjustable only if its rotation can move some vertex: one at or
        # below it that is not at its joint (checked in the rest posture)
        rest_world = forward_kinematics(skeleton, (np.zeros((n, 3)), np.zeros(3)))
        pw = np.einsum("nij,nj->ni", rest_world[self.pseg, :3, :3], self.plocal)
        pw += rest_world[self.pseg, :3, 3]
        observable = np.zeros(n, dtype=bool)
        for i in range(n):
            below = (self.pseg >= i) & (self.pseg < self.subtree_end[i])
            off = np.linalg.norm(pw - rest_world[i, :3, 3], axis=1) > eps
            observable[i] = np.any(below & off)
        self.adjust = np.where(observable | (np.arange(n) == 0), self.adjust, 0)
        if not observable[0]:
            self.adjust[0] &= TRANSLATE
        par_seg, par_k = [], []
        if self.adjust[0] & TRANSLATE:
            for k in (0, 1, 2) if translate_z else (0, 1):
                par_seg.append(-1)
                par_k.append(k)
        seg_par = [[] for _ in range(n)]
        for i in range(n):
            f = self.adjust[i]
            if not observable[i]:
                continue
            ks = [k for k in range(3) if f & (XAXIS << k)]
            if f & (PLANE | OUT):
                ks = [0, 1, 2]
            for k in ks:
                seg_par[i].append(len(par_seg))
                par_seg.append(i)
                par_k.append(k)
        self.par_seg = np.array(par_seg, dtype=np.int64)
        self.par_k = np.array(par_k, dtype=np.int64)
        self.is_angle = self.par_seg >= 0
        self.trans_par = np.full(3, -1, dtype=np.int64)
        for c, (s, k) in enumerate(zip(par_seg, par_k, strict=True)):
            if s < 0:
                self.trans_par[k] = c
        self.seg_par_ptr = np.cumsum([0] + [len(p) for p in seg_par]).astype(np.int64)
        self.seg_par_idx = np.array([c for p in seg_par for c in p], dtype=np.int64)
        anc_ptr, anc_idx = [0], []
        for i in range(n):
            j = i
            while j >= 0:
                anc_idx.append(j)
                j = int(self.parents[j])
            anc_ptr.append(len(anc_idx))
        self.anc_ptr = np.array(anc_ptr, dtype=np.int64)
        self.anc_idx = np.array(anc_idx, dtype=np.int64)
        depth = np.diff(self.anc_ptr)
        self.max_cols = int(3 * depth.max() + 3)
        lo = np.full(len(par_seg), -np.inf)
        hi = np.full(len(par_seg), np.inf)
        for c, (s, k) in enumerate(zip(par_seg, par_k, strict=True)):
            if s >= 0:
                lo[c], hi[c] = self.lower[s, k], self.upper[s, k]
        self.par_lo, self.par_hi = lo, hi

    @property
    def n_params(self) -> int:
        return int(self.par_seg.shape[0])

    def params_of(self, angles: np.ndarray, root_t: np.ndarray) -> np.ndarray:
        """Optimisation parameter vector ``(n_params,)`` of a pose."""
        out = np.empty(self.n_params)
        s = self.par_seg
        t = s < 0
        out[t] = root_t[self.par_k[t]]
        out[~t] = angles[s[~t], self.par_k[~t]]
        return out

    def set_params(self, theta: np.ndarray, angles: np.ndarray, root_t: np.ndarray) -> None:
        """Write a parameter vector into a pose (in place)."""
        s = self.par_seg
        t = s < 0
        root_t[self.par_k[t]] = theta[t]
        angles[s[~t], self.par_k[~t]] = theta[~t]

    def unproject0(self, target_px: np.ndarray) -> np.ndarray:
        """Vertices unprojected onto the world plane Z = 0, ``(m, 2)`` metres."""
        f, cx, cy = self.cam[0], self.cam[1], self.cam[2]
        d = self.cam[3]
        k = (1.0 / f) if np.isinf(d) else (d / f)
        out = np.empty((target_px.shape[0], 2))
        out[:, 0] = (target_px[:, 0] - cx) * k
        out[:, 1] = (cy - target_px[:, 1]) * k
        return out


def prepare_problem(
    skeleton: Skeleton,
    anchors: Anchors,
    camera,
    *,
    settings: PullSettings | None = None,
    supersegments: Mapping[str, Sequence[str]] | Sequence | None = None,
) -> _Problem:
    """Arrays for the per-frame pull functions (advanced use and benchmarks).

    See :func:`fauna_nb.capture.pull_torque.torque_pull_frame` and
    :func:`fauna_nb.capture.pull_lsq.lsq_pull_frame`.
    """
    settings = PullSettings() if settings is None else settings
    resolved = resolve_settings(skeleton, settings, supersegments=supersegments)
    return _Problem(skeleton, anchors, camera, resolved, translate_z=settings.translate_z)


def _limit_table(skeleton: Skeleton):
    """A compiled limit table when any segment has limits, else None."""
    if all(s.limits is None for s in skeleton.segments):
        return None
    from fauna_nb.model.limits import LimitTable

    return LimitTable.from_skeleton(skeleton)


def _size_scale(skeleton, motion_init, anchors, sub, camera, frames) -> float:
    """Image size of the subject in the first anchor frame over 400 px (the temporal weights
    are given for a subject 400 px tall, and scale with it)."""
    if len(sub) == 0:
        return 1.0
    a = int(anchors.frame[sub].min())
    world = forward_kinematics(skeleton, motion_init.pose(a))
    q = camera.project(anchors.world_points(world)[sub])
    size = float(np.max(np.ptp(q, axis=0)))
    return size / 400.0 if np.isfinite(size) and size > 0 else 1.0


def _temporal_form(problem, pose, w_out, w_in):
    """Per-segment quadratic forms ``(n_segments, 3, 3)`` of the temporal regulariser at
    ``pose`` (angles, root translation), weights in px per radian; None when both are 0."""
    if w_out <= 0 and w_in <= 0:
        return None
    qblk = np.zeros((problem.rest.shape[0], 3, 3))
    temporal_blocks(problem.rest, problem.parents, problem.axes,
                    np.ascontiguousarray(pose[0], dtype=float),
                    np.ascontiguousarray(pose[1], dtype=float),
                    problem.world, problem.seg_par_ptr, problem.seg_par_idx,
                    problem.par_k, float(w_out), float(w_in), qblk)
    return qblk


def _lsq_frame(problem, skeleton, settings, motion_init, f, prev, angles, root_t, target,
               weight, size_scale, rot, trans, pred=None, extra_weight=0.0, reg=None):
    """One frame of the optimisation pull (in place); returns (iterations, cost).

    ``pred`` (angles, root translation): the frame's prediction, the centre of the temporal
    regulariser with ``warm_start="predict"`` (default: the start pose ``angles, root_t``).
    ``extra_weight`` (px per radian) is added to the out-of-plane temporal weight (the
    noise-aware part); ``reg`` (centre parameters, quadratic forms) replaces the temporal
    regulariser.
    """
    key = problem.params_of(motion_init.rotations[f], motion_init.root_translation[f])
    if pred is None:
        pred = (angles, root_t)
    if reg is not None:
        theta_prev, qblk = reg
    else:
        if settings.warm_start == "predict" and prev >= 0:
            theta_prev = problem.params_of(*pred)  # the prediction
        elif prev >= 0:
            theta_prev = problem.params_of(rot[prev], trans[prev])
        else:
            theta_prev = key
        qblk = _temporal_form(problem, pred, *_temporal_weights(settings, size_scale,
                                                                 extra_weight))
    return lsq_pull_frame(problem, angles, root_t, target, weight, theta_prev, key,
                          n_iterations=settings.lsq_iterations,
                          damping=settings.damping, smoothness=settings.smoothness,
                          prior=settings.prior, tolerance=settings.lsq_tolerance,
                          temporal=qblk)


def _temporal_weights(settings, size_scale, extra_weight=0.0):
    """(out-of-plane, in-plane) temporal weights of a frame, px per radian; the noise-aware
    ``extra_weight`` holds the out-of-plane angles only (the depth of a bone near the
    image plane is what noisy keypoints cannot tell; its in-plane swing they can)."""
    return ((settings.out_of_plane_weight + extra_weight) * size_scale,
            settings.in_plane_weight * size_scale)


def _mean_residual(problem, skeleton, anchors, sub, angles, root_t, target, weight,
                   power=1) -> float:
    """Mean pixel distance of the weighted vertices to their targets (``power=2``: the
    root-mean-square distance)."""
    world = forward_kinematics(skeleton, (angles, root_t))
    q = problem.camera.project(anchors.world_points(world)[sub])
    r = np.linalg.norm(q - target, axis=1) ** power
    m = float((r * weight).sum() / max(weight.sum(), 1e-12))
    return m if power == 1 else m ** (1.0 / power)


def _noise_level(rms: np.ndarray, f: int, half: int, floor: float,
                 current: float | None = None) -> float:
    """Noise level of frame ``f`` above ``floor``, px: the median of the finite per-frame
    RMS residuals within ``half`` frames of it (with ``current`` as frame ``f``'s), minus
    ``floor`` (0 when below it)."""
    v = rms[max(0, f - half):f + half + 1].copy()
    if current is not None:
        v[f - max(0, f - half)] = current
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0
    return max(0.0, float(np.median(v)) - floor)


def _pixels_per_unit(camera) -> float:
    """Image scale at the world origin, pixels per model unit."""
    if isinstance(camera, OrthographicCamera):
        return float(camera.scale)
    return float(camera.focal / camera.distance)


def _wrapped(d: np.ndarray) -> np.ndarray:
    """Angle differences wrapped into ``[-pi, pi)``."""
    return (d + np.pi) % (2.0 * np.pi) - np.pi


def _root_shift(problem, skeleton, anchors, sub, angles, root_t, target, visible, camera):
    """Root translation (world, parallel to the image) that moves the model's root keypoints
    onto their tracks: the median image offset of the root's own vertices (all visible
    vertices when fewer than two of those are visible), unprojected at the root's depth.

    This carries large forward travel (tens of pixels per frame) to the solver's start.
    """
    world = forward_kinematics(skeleton, (angles, root_t))
    pts = anchors.world_points(world)[sub]
    own = np.zeros(len(sub), dtype=bool)
    own[problem.trans_idx] = True
    sel = own & visible
    if sel.sum() < 2:
        sel = visible
    if not np.any(sel):
        return np.zeros(3)
    proj = camera.project(pts[sel])
    d = np.median(target[sel] - proj, axis=0)
    z = float(world[0, 2, 3])
    centre = camera.project(world[0, :3, 3])
    shift = camera.unproject(centre + d, z) - camera.unproject(centre, z)
    shift[2] = 0.0
    return shift


def _solve_frame(problem, skeleton, anchors, sub, settings, method, motion_init, f, prev,
                 angles, root_t, target, weight, size_scale, rot, trans, pred,
                 extra_weight=0.0, noise=0.0, noise_of=None) -> int:
    """Solve one frame in place with ``method`` from the start ``angles, root_t``;
    returns the iterations (sweeps plus LM iterations). ``noise``: the frame's noise level
    (px above the floor), which loosens the sweeps' tolerance by ``noise_tolerance``;
    ``noise_of`` (the frame's RMS residual -> noise level): with it, the polish of the
    torque sweeps weighs the noise level that includes the sweeps' own residual (the
    first frames have no other)."""
    if method != "torque":
        it, _ = _lsq_frame(problem, skeleton, settings, motion_init, f, prev, angles, root_t,
                           target, weight, size_scale, rot, trans, pred, extra_weight)
        return int(it)
    it, res_t = torque_pull_frame(problem, angles, root_t, target, weight,
                                  n_iterations=settings.n_iterations,
                                  tolerance=settings.tolerance
                                  + settings.noise_tolerance * noise,
                                  max_step=settings.max_step,
                                  relaxation=settings.relaxation)
    cost_t = np.inf
    if settings.polish:
        # converge the sweeps' end point to the regularised optimum (a continuous function
        # of the input; the sweeps stop wherever the residual change falls below tolerance)
        it2, cost_t = _lsq_frame(problem, skeleton, settings, motion_init, f, prev, angles,
                                 root_t, target, weight, size_scale, rot, trans, pred,
                                 extra_weight)
        it += it2
        if noise_of is not None and settings.noise_weight > 0:
            # again with the noise level that includes this frame's own converged residual
            # (0 on exact 2D: nothing is re-solved there)
            extra2 = settings.noise_weight * noise_of(_mean_residual(
                problem, skeleton, anchors, sub, angles, root_t, target, weight, power=2))
            if extra2 > 0:
                extra_weight = extra2
                it2, cost_t = _lsq_frame(problem, skeleton, settings, motion_init, f, prev,
                                         angles, root_t, target, weight, size_scale, rot,
                                         trans, pred, extra_weight)
                it += it2
        res_t = _mean_residual(problem, skeleton, anchors, sub, angles, root_t, target, weight)
    if res_t > settings.rescue_residual + noise:
        # stuck (a chain folded into a local minimum): a joint solve from the prediction,
        # kept when it is better (lower regularised cost when polished, else lower residual)
        a2, t2 = pred[0].copy(), pred[1].copy()
        it2, cost2 = _lsq_frame(problem, skeleton, settings, motion_init, f, prev, a2, t2,
                                target, weight, size_scale, rot, trans, pred, extra_weight)
        it += it2
        better = cost2 < cost_t if settings.polish else (
            _mean_residual(problem, skeleton, anchors, sub, a2, t2, target, weight) < res_t)
        if better:
            angles[:] = a2
            root_t[:] = t2
    return int(it)


def _noise_depth(settings, bone_px: np.ndarray, noise: float) -> np.ndarray:
    """Per bone, the depth (px) below which its sign is noise at a noise level (px above
    the floor): ``branch_noise_depth * sqrt(L * noise)`` for a bone ``L`` px long."""
    return settings.branch_noise_depth * np.sqrt(bone_px * noise)


def _branch_slack(settings, noise: float) -> dict:
    """Residual slack of the branch test at a noise level (px above the floor): the
    exact-2D rule (0.05 px + 5 %) shrinks toward "fits as well" as the noise grows, by
    ``1 / (1 + branch_noise_depth * noise)``."""
    k = 1.0 / (1.0 + settings.branch_noise_depth * noise)
    return {"residual_slack": 0.05 * k, "residual_ratio": 1.0 + 0.05 * k}


def _blend_centre(problem, c1, q1, c2, q2):
    """Centre of the sum of two per-segment quadratic regularisers ``(theta - c_k)^T Q_k
    (theta - c_k)``: per segment ``(Q1 + Q2)^-1 (Q1 c1 + Q2 c2)``; parameters of no
    segment (root translation) keep ``c1``. Returns (centre, Q1 + Q2)."""
    if q1 is None:
        return c2, q2
    q = q1 + q2
    c = c1.copy()
    ptr, idx = problem.seg_par_ptr, problem.seg_par_idx
    for i in range(q.shape[0]):
        cols = idx[ptr[i]:ptr[i + 1]]
        n = len(cols)
        if n == 0:
            continue
        A = q[i, :n, :n]
        b = q1[i, :n, :n] @ c1[cols] + q2[i, :n, :n] @ c2[cols]
        try:
            c[cols] = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            c[cols] = c1[cols]
    return c, q


def _refine_two_sided(problem, skeleton, settings, motion_init, rot, trans, frames, rms,
                      kept, size_scale, table) -> np.ndarray:
    """Two-sided refinement of a sequential pull, in place on ``rot``, ``trans``.

    ``settings.smooth_passes`` sweeps, alternately forward and backward over the pulled
    frames, re-solve each frame by the optimisation pull from its current pose, with its
    own temporal regulariser (centred on its prediction) plus one toward the mean of its
    neighbours' poses, of weight ``smooth_weight`` times the frame's noise level (px above
    ``noise_floor``; half at the clip's ends). Frames at noise level 0 are skipped.

    Returns the iterations per frame, ``(n_frames,)``.
    """
    n_frames = rot.shape[0]
    its = np.zeros(n_frames, dtype=np.int64)
    order = np.array(sorted(int(f) for f in frames if int(f) in kept), dtype=np.int64)
    half, floor = int(settings.noise_window), float(settings.noise_floor)
    noise = {int(f): _noise_level(rms, int(f), half, floor) for f in order}
    for p in range(int(settings.smooth_passes)):
        for f in (order if p % 2 == 0 else order[::-1]):
            f = int(f)
            s = noise[f]
            if s <= 0:
                continue
            nb = [g for g in (f - 1, f + 1) if 0 <= g < n_frames]
            da = np.mean([_wrapped(rot[g] - rot[f]) for g in nb], axis=0)
            centre = (rot[f] + da, np.mean([trans[g] for g in nb], axis=0))
            w2 = settings.smooth_weight * s * size_scale * len(nb) / 2.0
            target, weight, pred, extra = kept[f]
            q1 = _temporal_form(problem, pred, *_temporal_weights(settings, size_scale, extra))
            q2 = _temporal_form(problem, centre, w2, w2)
            reg = _blend_centre(problem, problem.params_of(*pred), q1,
                                problem.params_of(*centre), q2)
            angles, root_t = rot[f].copy(), trans[f].copy()
            it, _ = _lsq_frame(problem, skeleton, settings, motion_init, f, -1, angles, root_t,
                               target, weight, size_scale, rot, trans, pred, reg=reg)
            if table is not None:
                angles = table.project(angles[None])[0]
            rot[f], trans[f] = angles, root_t
            its[f] += int(it)
    return its


def _violation(table):
    """Joint-limit violation size of a pose (0 inside), from a limit table."""

    def v(angles):
        return float(np.abs(table.project(angles[None])[0] - angles).sum())

    return v


def pull(
    skeleton: Skeleton,
    motion_init: Motion,
    tracks,
    anchors: Anchors,
    camera,
    *,
    method: str = "torque",
    frames=None,
    settings: PullSettings | None = None,
    supersegments: Mapping[str, Sequence[str]] | Sequence | None = None,
    hidden=None,
) -> PullResult:
    """Pull the skeleton to anchored contour vertices in every frame.

    Parameters
    ----------
    skeleton : Skeleton
    motion_init : Motion
        Initial motion, e.g. key-frame interpolation
        (:func:`fauna_nb.capture.interpolate_keyframes`); its poses in the
        anchor frames must be the ones used for anchoring.
    tracks : array_like, shape (n_frames, n_points, 2)
        Contour vertices (and keypoints) per frame, pixels; NaN where absent.
    anchors : Anchors
        One anchor per vertex (``anchors.n_points == n_points``).
    camera : OrthographicCamera or PerspectiveCamera
    method : {"torque", "lsq"}
        The paper's kinematic pull, or Levenberg-Marquardt.
    frames : array_like of int, optional
        Frames to pull, in the order given. Default: when all vertices share
        one anchor frame, every other frame, outward from it (forward to the
        end, then backward to the start); otherwise every frame in order.
    settings : PullSettings, optional
    supersegments : mapping or sequence, optional
        Supersegments for influence mode 2 (default: non-branching chains).
    hidden : array_like of bool, shape (n_frames, n_points), optional
        Vertices known to be hidden (e.g. from a renderer); they do not pull.

    Returns
    -------
    PullResult
    """
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    settings = PullSettings() if settings is None else settings
    if not isinstance(settings, PullSettings):
        raise TypeError(f"settings must be PullSettings, got {type(settings).__name__}")
    if not isinstance(motion_init, Motion):
        raise TypeError(f"motion_init must be a Motion, got {type(motion_init).__name__}")
    if not isinstance(anchors, Anchors):
        raise TypeError(f"anchors must be Anchors, got {type(anchors).__name__}")
    if motion_init.n_segments != skeleton.n_segments:
        raise ValueError(
            f"motion has {motion_init.n_segments} segments, skeleton {skeleton.n_segments}"
        )
    tr = np.asarray(tracks, dtype=float)
    if tr.ndim != 3 or tr.shape[2] != 2:
        raise ValueError(f"tracks must have shape (n_frames, n_points, 2), got {tr.shape}")
    n_frames, m, _ = tr.shape
    if n_frames != motion_init.n_frames:
        raise ValueError(f"tracks have {n_frames} frames, the motion {motion_init.n_frames}")
    if anchors.n_points != m:
        raise ValueError(f"anchors cover {anchors.n_points} vertices, tracks have {m}")
    if np.any(anchors.segment >= skeleton.n_segments):
        raise ValueError("anchors name segments beyond the skeleton")
    known_hidden = np.zeros((n_frames, m), dtype=bool)
    if hidden is not None:
        known_hidden = np.asarray(hidden, dtype=bool)
        if known_hidden.shape != (n_frames, m):
            raise ValueError(f"hidden must have shape {(n_frames, m)}, got {known_hidden.shape}")
    problem = prepare_problem(skeleton, anchors, camera, settings=settings,
                              supersegments=supersegments)
    sub = problem.subject

    # ---- camera motion from world-anchored vertices
    camera_motion = None
    subject_tracks = tr[:, sub]
    if np.any(anchors.is_world):
        wsel = np.flatnonzero(anchors.is_world)
        ref = camera.project(anchors.local[wsel])
        camera_motion = world_motion_from_tracks(tr[:, wsel], ref)
        subject_tracks = remove_camera_motion(subject_tracks, camera_motion)

    if frames is None:
        sub_frames = np.unique(anchors.frame[sub])
        if sub_frames.size == 1:  # outward from the anchor frame
            a = int(sub_frames[0])
            frames = np.r_[np.arange(a + 1, n_frames), np.arange(a - 1, -1, -1)].astype(np.int64)
        else:
            frames = np.arange(n_frames, dtype=np.int64)
    else:
        frames = np.asarray(frames, dtype=np.int64).reshape(-1)
        if np.any(frames < 0) or np.any(frames >= n_frames):
            raise ValueError(f"frames must lie in 0..{n_frames - 1}")

    rot = motion_init.rotations.copy()
    trans = motion_init.root_translation.copy()
    hidden_out = known_hidden.copy()
    iterations = np.zeros(n_frames, dtype=np.int64)
    done = np.zeros(n_frames, dtype=bool)
    done[np.setdiff1d(np.arange(n_frames), frames)] = True  # not pulled: initial is final
    finite = np.all(np.isfinite(subject_tracks), axis=2)
    table = _limit_table(skeleton) if settings.enforce_limits else None
    size_scale = _size_scale(skeleton, motion_init, anchors, sub, camera, frames)
    branch_segs = branch_segments(skeleton, problem.adjust)
    min_depth = settings.branch_min_depth / _pixels_per_unit(camera)
    flips = np.zeros(n_frames, dtype=np.int64)
    ppu = _pixels_per_unit(camera)
    bone_px = np.asarray(skeleton.lengths, dtype=float) * ppu
    rms = np.full(n_frames, np.nan)  # per-frame RMS residual after the solve, px
    half = int(settings.noise_window)
    floor = float(settings.noise_floor)
    kept = {}  # per frame: (target, weight, prediction, extra weight) for the refinement
    for f in frames:
        f = int(f)
        angles = rot[f].copy()
        root_t = trans[f].copy()
        # the neighbour already solved: the previous frame, or the next when going backward
        prev = f - 1 if f - 1 >= 0 and done[f - 1] else f + 1
        if prev >= n_frames or not done[prev]:
            prev = -1
        w = finite[f] & ~known_hidden[f, sub]
        if settings.warm_start != "keyframe" and prev >= 0:
            if settings.warm_start in ("previous", "predict"):
                angles, root_t = rot[prev].copy(), trans[prev].copy()
            else:
                angles += rot[prev] - motion_init.rotations[prev]
                root_t += trans[prev] - motion_init.root_translation[prev]
            if settings.warm_start == "predict":
                prev2 = 2 * prev - f
                if 0 <= prev2 < n_frames and done[prev2]:
                    angles += settings.velocity_gain * _wrapped(rot[prev] - rot[prev2])
                root_t = root_t + _root_shift(problem, skeleton, anchors, sub, angles, root_t,
                                              subject_tracks[f], w, camera)
        if settings.occlusion:
            world = forward_kinematics(skeleton, (angles, root_t))
            pts = anchors.world_points(world)[sub]
            h = hidden_anchors(skeleton, world, pts, problem.pseg, camera,
                               exclude=settings.occlusion_exclude)
            hidden_out[f, sub] |= h
            w &= ~h
        weight = w.astype(float)
        target = np.where(w[:, None], subject_tracks[f], 0.0)
        pred_depth = None
        if settings.branches and prev >= 0 and len(branch_segs):
            prev2 = 2 * prev - f
            d1 = bone_depths(skeleton, forward_kinematics(skeleton, (rot[prev], trans[prev])))
            d2 = None
            if 0 <= prev2 < n_frames and done[prev2]:
                d2 = bone_depths(skeleton, forward_kinematics(skeleton, (rot[prev2], trans[prev2])))
            pred_depth = predicted_depths(d1, d2)
            # start a bone that is crossing the image plane on the far side (with noisy
            # keypoints: only a bone deeper than its depth's noise; none on exact 2D)
            angles, aligned = align_to_prediction(
                skeleton, angles, root_t, pred_depth, branch_segs,
                min_depth=_noise_depth(settings, bone_px, _noise_level(rms, f, half, floor))
                / ppu)
            flips[f] = len(aligned)
        pred = (angles.copy(), root_t.copy())
        noise0 = _noise_level(rms, f, half, floor)  # from the frames solved so far
        extra = settings.noise_weight * noise0

        def solve(a_, t_, f=f, prev=prev, target=target, weight=weight, pred=pred,
                  extra=extra, noise0=noise0):
            return _solve_frame(problem, skeleton, anchors, sub, settings, method, motion_init,
                                f, prev, a_, t_, target, weight, size_scale, rot, trans, pred,
                                extra, noise0,
                                lambda r, f=f: _noise_level(rms, f, half, floor, current=r))

        it = solve(angles, root_t)
        rms[f] = _mean_residual(problem, skeleton, anchors, sub, angles, root_t, target,
                                weight, power=2) if weight.sum() > 0 else np.nan
        if pred_depth is not None:
            noise = _noise_level(rms, f, half, floor)
            depth_min = np.maximum(min_depth, _noise_depth(settings, bone_px, noise) / ppu)
            angles, root_t, choice = choose_branches(
                skeleton, angles, root_t, pred_depth, branch_segs, solve,
                lambda a_, t_, target=target, weight=weight: _mean_residual(
                    problem, skeleton, anchors, sub, a_, t_, target, weight),
                limit_violation=None if table is None else _violation(table),
                min_depth=depth_min, **_branch_slack(settings, noise))
            it += choice.iterations
            flips[f] += len(choice.flipped)
        if table is not None:  # reach cones (ranges are already clipped in the kernels)
            angles = table.project(angles[None])[0]
        rot[f] = angles
        trans[f] = root_t
        iterations[f] = it
        done[f] = True
        kept[f] = (target, weight, pred, extra)

    if settings.smooth_passes > 0 and settings.smooth_weight > 0:
        iterations += _refine_two_sided(problem, skeleton, settings, motion_init, rot, trans,
                                        frames, rms, kept, size_scale, table)

    motion = Motion(rot, trans, motion_init.fps)
    world = forward_kinematics(skeleton, motion)
    proj = camera.project(anchors.world_points(world))  # (F, m, 2)
    if camera_motion is not None:
        wsel = np.flatnonzero(anchors.is_world)
        A = camera_motion
        proj[:, wsel] = np.einsum("fij,fnj->fni", A[:, :, :2], proj[:, wsel]) + A[:, None, :, 2]
        compare = tr.copy()
        compare[:, sub] = subject_tracks
    else:
        compare = tr
    point_res = np.linalg.norm(proj - compare, axis=2)
    visible = np.all(np.isfinite(compare), axis=2) & ~hidden_out
    visible[:, np.flatnonzero(anchors.is_world)] = False
    masked = np.where(visible, point_res, 0.0)
    count = visible.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        residuals = np.where(count > 0, masked.sum(axis=1) / np.maximum(count, 1), np.nan)
    return PullResult(
        motion=motion,
        residuals=residuals,
        point_residuals=point_res,
        hidden=hidden_out,
        frames=frames,
        iterations=iterations,
        camera_motion=camera_motion,
        method=method,
        settings=settings,
        branch_flips=flips if settings.branches else None,
    )
