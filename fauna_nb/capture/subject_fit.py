"""Fit one individual to several annotated frames: proportions and landmark offsets.

A single key frame cannot separate the pose from the animal's build: a
longer forearm and a straighter carpus look alike, and where an annotator
puts "Elbow" or "Girth" on the skin is a matter of habit, not of the model.
Across several frames of the same animal both are constants, so
:func:`fit_subject` solves them once for all the frames, the way a motion
capture session calibrates a subject before tracking it:

1. every frame is fitted by :func:`fauna_nb.capture.fit.fit_keyframe`
   (several starts, camera and pose);
2. the lengths of the supersegments of
   :data:`fauna_nb.capture.fit.PROPORTION_GROUPS` are fitted to all frames
   at once (one factor per group, every frame's camera free; a stiff prior
   keeps them near the preset);
3. each landmark's position on its segment is corrected by a small offset
   shared by all frames where it is labelled (linear least squares with a
   ridge toward the mapping of :mod:`fauna_nb.capture.landmark_maps`);
4. every frame is fitted again from its previous pose on the calibrated
   skeleton; steps 2-4 repeat ``rounds`` times.

A landmark that is never labelled keeps its mapped position: the offsets
cannot invent what no frame shows.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.skeleton import Skeleton
from fauna_nb.model.validation import check_skeleton

from .camera import OrthographicCamera
from .fit import (
    PROPORTION_GROUPS,
    KeyframeFit,
    _offset_landmarks,
    _scaled_skeleton,
    _ScaledFK,
    fit_keyframe,
    resolve_targets,
)

__all__ = ["SubjectFit", "fit_landmark_offsets", "fit_shared_proportions", "fit_subject",
           "with_landmark_offsets"]


@dataclass(frozen=True)
class SubjectFit:
    """Result of :func:`fit_subject`.

    Attributes
    ----------
    skeleton : Skeleton
        The calibrated skeleton (fitted proportions, corrected landmarks).
    fits : list of KeyframeFit
        The final fit of every frame (all on ``skeleton``).
    proportions : dict
        Group -> length factor against the input skeleton.
    offsets : dict
        Landmark name -> offset (3,) in its segment's frame, metres.
    mean_px : float
        Mean landmark residual over all frames, pixels.
    history : list of float
        ``mean_px`` after the first fit and after every round.
    """

    skeleton: Skeleton
    fits: list
    proportions: dict
    offsets: dict
    mean_px: float
    history: list


def _fit_mean(fits: Sequence[KeyframeFit]) -> float:
    return float(np.mean([v for f in fits for v in f.residuals.values()]))


def with_landmark_offsets(skeleton: Skeleton, offsets: Mapping[str, Sequence[float]]) -> Skeleton:
    """A copy of the skeleton with landmark positions moved by local offsets.

    Parameters
    ----------
    skeleton : Skeleton
    offsets : mapping name -> (3,) metres
        Offsets in the landmark's segment frame.

    Returns
    -------
    Skeleton
        Same segments; the named landmarks moved, the others as they were.

    Raises
    ------
    ValueError
        An unknown landmark or an offset that is not three finite numbers.
    """
    check_skeleton(skeleton)
    lms = dict(skeleton.metadata.get("landmarks", {}) or {})
    for name, d in offsets.items():
        if name not in lms:
            raise ValueError(f"{name!r} is not a landmark of {skeleton.name!r}")
        d = np.asarray(d, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise ValueError(f"offset of {name!r} must be three finite numbers, got {d!r}")
    return _offset_landmarks(skeleton, offsets)


def fit_landmark_offsets(skeleton: Skeleton, fits: Sequence, targets: Sequence[Mapping], *,
                         stiffness: float = 60.0, max_offset: float = 0.06,
                         trunk_stiffness: float = 10.0, trunk_max_offset: float = 0.3) -> dict:
    """Per-landmark offsets on their segments that best explain several fitted frames.

    For landmark ``n`` on segment ``s`` the projected point moves by
    ``A_f @ delta`` in frame ``f`` (``A_f`` the orthographic camera's scale
    times the first two rows of the segment's world rotation, y flipped): the
    offsets solve ``sum_f |A_f delta - r_f|^2 + stiffness^2 |delta|^2`` in
    closed form, ``r_f`` the frame's residual vector.

    Parameters
    ----------
    skeleton : Skeleton
    fits : sequence of KeyframeFit or (pose, camera) pairs
        One per frame, on ``skeleton``.
    targets : sequence of mapping name -> (x, y)
        The labels of each frame.
    stiffness : float
        Ridge weight, pixels per metre of offset (> 0): 60 makes a 5 cm offset
        cost as much as a 3 px residual.
    max_offset : float
        Offsets longer than this (metres) are shortened to it.
    trunk_stiffness, trunk_max_offset : float
        The same for landmarks on the trunk (:func:`fauna_nb.capture.fit.trunk_segments`):
        the trunk is one rigid body in the fit, so where the individual's
        withers, girth or points of hip sit on it is free to differ from the
        preset by more than a skin offset on a limb.

    Returns
    -------
    dict
        Landmark name -> offset (3,) metres, for every name labelled in at
        least one frame.
    """
    if len(fits) != len(targets):
        raise ValueError(f"{len(fits)} fits for {len(targets)} target sets")
    if not (np.isfinite(stiffness) and stiffness > 0):
        raise ValueError(f"stiffness must be a positive number, got {stiffness!r}")
    from .fit import trunk_segments

    trunk = set(int(i) for i in skeleton.indices(trunk_segments(skeleton)))
    on_trunk: dict[str, bool] = {}
    lhs: dict[str, np.ndarray] = {}
    rhs: dict[str, np.ndarray] = {}
    for f, t in zip(fits, targets, strict=True):
        pose, cam = (f.pose, f.camera) if isinstance(f, KeyframeFit) else f
        if not isinstance(cam, OrthographicCamera):
            raise ValueError("fit_landmark_offsets needs orthographic cameras")
        tg = resolve_targets(skeleton, t)
        world = forward_kinematics(skeleton, pose)
        for g in tg:
            m = world[g.segment]
            w = m[:3, :3] @ g.local + m[:3, 3]
            r = g.pixel - cam.project(w[None])[0]
            a = cam.scale * np.stack([m[0, :3], -m[1, :3]])
            on_trunk[g.name] = g.segment in trunk
            lhs[g.name] = lhs.get(g.name, np.zeros((3, 3))) + a.T @ a
            rhs[g.name] = rhs.get(g.name, np.zeros(3)) + a.T @ r
    out = {}
    for name, m in lhs.items():
        k, cap = ((trunk_stiffness, trunk_max_offset) if on_trunk[name]
                  else (stiffness, max_offset))
        d = np.linalg.solve(m + k ** 2 * np.eye(3), rhs[name])
        norm = float(np.linalg.norm(d))
        if norm > cap:
            d *= cap / norm
        out[name] = d
    return out


def fit_shared_proportions(skeleton: Skeleton, fits: Sequence, targets: Sequence[Mapping], *,
                           groups: Sequence[str] | None = None, stiffness: float = 40.0,
                           bounds: tuple[float, float] = (0.75, 1.3), camera=None):
    """Supersegment length factors shared by several frames (poses fixed, cameras free).

    Parameters
    ----------
    skeleton : Skeleton
    fits : sequence of KeyframeFit or (pose, camera) pairs
    targets : sequence of mapping name -> (x, y)
    groups : sequence of str, optional
        Groups of :data:`~fauna_nb.capture.fit.PROPORTION_GROUPS` (default all).
    stiffness : float
        Pixels per unit log-factor toward 1, per frame.
    bounds : (float, float)
        Smallest and largest factor.
    camera : OrthographicCamera, optional
        One camera shared by all frames (kept fixed); each frame's root then
        moves in the image plane instead of its camera.

    Returns
    -------
    (dict, list of OrthographicCamera, ndarray (n_frames, 2))
        Group -> factor, every frame's camera and the world (X, Y) shift of
        every frame's root, metres (zero unless ``camera`` is given).
    """
    from scipy.optimize import least_squares

    groups = list(PROPORTION_GROUPS if groups is None else groups)
    bad = [g for g in groups if g not in PROPORTION_GROUPS]
    if bad:
        raise ValueError(f"unknown proportion groups {bad}; known: {list(PROPORTION_GROUPS)}")
    pairs = [(f.pose, f.camera) if isinstance(f, KeyframeFit) else f for f in fits]
    nf, ng = len(pairs), len(groups)
    px = [np.array([g.pixel for g in resolve_targets(skeleton, t)]) for t in targets]
    fks = [_ScaledFK(skeleton, groups, resolve_targets(skeleton, t)) for t in targets]
    cache: dict = {}

    def frame_points(xg):
        key = tuple(np.round(xg, 12))
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[key] = [fk.points(xg, p.rotations, p.root_translation)
                          for fk, (p, _) in zip(fks, pairs, strict=True)]
        return cache[key]

    def fun(x):
        pts = frame_points(x[:ng])
        out = []
        for k in range(nf):
            a, b, c = x[ng + 3 * k], x[ng + 3 * k + 1], x[ng + 3 * k + 2]
            if camera is None:
                s, cx, cy = np.exp(a), b, c
                proj = np.stack([cx + s * pts[k][:, 0], cy - s * pts[k][:, 1]], axis=1)
            else:
                proj = np.stack([camera.cx + camera.scale * (pts[k][:, 0] + b),
                                 camera.cy - camera.scale * (pts[k][:, 1] + c)], axis=1)
            out.append((proj - px[k]).ravel())
        out.append(stiffness * np.sqrt(nf) * x[:ng])
        return np.concatenate(out)

    if camera is None:
        x0 = np.concatenate([np.zeros(ng)] + [[np.log(c.scale), c.cx, c.cy] for _, c in pairs])
    else:
        x0 = np.zeros(ng + 3 * nf)
    lo = np.concatenate([[np.log(bounds[0])] * ng, [-np.inf] * (3 * nf)])
    hi = np.concatenate([[np.log(bounds[1])] * ng, [np.inf] * (3 * nf)])
    res = least_squares(fun, x0, bounds=(lo, hi), method="trf", max_nfev=40)
    x = res.x
    fac = {g: float(np.exp(v)) for g, v in zip(groups, x[:ng], strict=True)}
    if camera is not None:
        shift = x[ng:].reshape(nf, 3)[:, 1:]
        return fac, [camera] * nf, shift
    cams = [OrthographicCamera(scale=float(np.exp(x[ng + 3 * k])), cx=float(x[ng + 3 * k + 1]),
                               cy=float(x[ng + 3 * k + 2])) for k in range(nf)]
    return fac, cams, np.zeros((nf, 2))


def fit_subject(skeleton: Skeleton, targets: Sequence[Mapping], *, rounds: int = 2,
                proportions: bool = True, offsets: bool = True,
                offset_stiffness: float = 60.0, starts: Mapping | None = None,
                fits: Sequence[KeyframeFit] | None = None, camera=None,
                proportion_bounds: tuple[float, float] = (0.75, 1.3),
                proportion_stiffness: float = 40.0, **fit_kw) -> SubjectFit:
    """Calibrate one animal on several labelled frames, then fit each frame on it.

    Parameters
    ----------
    skeleton : Skeleton
        The preset with the keypoint names as landmarks (e.g.
        :func:`fauna_nb.capture.landmark_maps.with_keypoint_landmarks`).
    targets : sequence of mapping name -> (x, y)
        The labels of each frame (at least 3 per frame).
    rounds : int
        Calibration rounds (>= 0; 0 only fits each frame).
    proportions, offsets : bool
        Fit shared supersegment lengths; fit shared landmark offsets.
    offset_stiffness : float
        Pixels per metre of landmark offset (see :func:`fit_landmark_offsets`).
    starts : mapping, optional
        Starting poses for the first fit of every frame (default
        :func:`fauna_nb.capture.fit.starting_poses`).
    fits : sequence of KeyframeFit, optional
        First fits already made on ``skeleton`` (skips step 1). Without them (and
        with ``proportions``) every frame is first fitted with its own proportions
        (``fit_keyframe(proportions=True)``) and the shared factors start from
        their median.
    camera : OrthographicCamera, optional
        One fixed camera for every frame (a static camera, or a pull that
        needs one); default each frame has its own.
    proportion_bounds : (float, float)
        Smallest and largest supersegment length factor against ``skeleton``
        (widen them for another quadruped on the horse's skeleton).
    proportion_stiffness : float
        Pixels per unit log-factor toward 1, per frame (see :func:`fit_shared_proportions`).
    **fit_kw
        Passed to :func:`fauna_nb.capture.fit.fit_keyframe` (``prior``,
        ``limits`` ...).

    Returns
    -------
    SubjectFit
    """
    from fauna_nb.model.motion import Pose

    check_skeleton(skeleton)
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or rounds < 0:
        raise ValueError(f"rounds must be an integer >= 0, got {rounds!r}")
    targets = [dict(t) for t in targets]
    if not targets:
        raise ValueError("fit_subject needs at least one frame of targets")
    if fits is not None and len(fits) != len(targets):
        raise ValueError(f"{len(fits)} fits for {len(targets)} target sets")
    fit_kw = {"warn_px": None, **fit_kw}
    if camera is not None:
        fit_kw.update(camera=camera, fit_camera=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = {g: 1.0 for g in PROPORTION_GROUPS}
        if fits is None and proportions:
            # proportions and pose solved together in every frame (alternating them stalls:
            # a longer bone and a straighter joint trade off); the shared fit starts from
            # the median of the frames' factors
            fits = [fit_keyframe(skeleton, t, starts=starts, proportions=True,
                                 proportion_bounds=proportion_bounds,
                                 proportion_stiffness=proportion_stiffness, **fit_kw)
                    for t in targets]
            first = {g: float(np.median([f.proportions[g] for f in fits]))
                     for g in PROPORTION_GROUPS}
        elif fits is None:
            fits = [fit_keyframe(skeleton, t, starts=starts, **fit_kw) for t in targets]
        fits = list(fits)
        history = [_fit_mean(fits)]
        base = _scaled_skeleton(skeleton, first)
        factors = dict(first)
        total: dict[str, np.ndarray] = {}
        sk = skeleton
        for _ in range(int(rounds)):
            cams = [f.camera for f in fits]
            poses = [f.pose for f in fits]
            if proportions:
                fac, cams, shift = fit_shared_proportions(
                    base, list(zip(poses, cams, strict=True)), targets, camera=camera,
                    bounds=proportion_bounds, stiffness=proportion_stiffness)
                sk = _scaled_skeleton(base, fac)
                factors = {g: first[g] * fac[g] for g in PROPORTION_GROUPS}
                poses = [Pose(np.array(p.rotations), np.array(p.root_translation)
                              + [d[0], d[1], 0.0]) for p, d in zip(poses, shift, strict=True)]
            if offsets:
                d = fit_landmark_offsets(sk, list(zip(poses, cams, strict=True)), targets,
                                         stiffness=offset_stiffness)
                for n, v in d.items():
                    total[n] = total.get(n, np.zeros(3)) + v
                base = with_landmark_offsets(base, d)
                sk = with_landmark_offsets(sk, d)
            kw = dict(fit_kw)
            new = []
            for p, c, t in zip(poses, cams, targets, strict=True):
                kw["camera"] = c
                new.append(fit_keyframe(sk, t, pose=p, starts={}, **kw))
            fits = new
            history.append(_fit_mean(fits))
    return SubjectFit(sk, fits, factors, total, history[-1], history)
