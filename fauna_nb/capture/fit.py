"""Fit the camera and the model's pose to points clicked on a frame.

Setting a key frame by dragging every joint is slow. Instead the user clicks
where a few landmarks and joints are in the image (the withers, the tail
head, the poll, a carpus, a hock ...) and two least-squares fits do the rest:

* :func:`fit_camera` finds the orthographic camera (scale and offset) that
  best maps the model's points, in its current pose, onto the clicked pixels.
* :func:`fit_pose` moves the model: first the trunk as a rigid body (root
  translation in the image plane and pitch) from the points on the trunk,
  then every appendage (each leg, the neck with the head, the tail) by
  inverse kinematics in the image: the joint angles of the chain from the
  trunk to the named points are solved so that the points' projections land
  on their pixels.

Target names are landmark names (``skeleton.metadata["landmarks"]``, e.g.
``"withers"``, ``"RF_toe"``) or segment names, which stand for the segment's
joint, i.e. the origin of its frame (``"RF_carpus"`` is the carpal joint, the
distal end of the radius). A landmark takes precedence when a name is both.

Conventions are those of :mod:`fauna_nb.capture.camera`: pixels ``(x, y)``
with y down, world metres with Y up and Z toward the camera.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.motion import Pose
from fauna_nb.model.rotations import axis_indices
from fauna_nb.model.skeleton import Skeleton
from fauna_nb.model.validation import check_pose, check_skeleton

from .camera import Camera, OrthographicCamera

__all__ = [
    "HORSE10_SKIN_SLIDE",
    "PROPORTION_GROUPS",
    "FitTarget",
    "FitWarning",
    "KeyframeFit",
    "fit_keyframe",
    "build_pose_library",
    "mirror_pose",
    "starting_poses",
    "fit_camera",
    "fit_pose",
    "resolve_targets",
    "target_residuals",
    "trunk_segments",
]

_AXES = {"x": 0, "y": 1, "z": 2}
_DEFAULT_TRUNK_GROUPS = ("lumbar", "thoracic", "pelvis")
_DEFAULT_FIXED_GROUPS = ("soft",)


@dataclass(frozen=True)
class FitTarget:
    """A named model point and the pixel it should project to.

    Attributes
    ----------
    name : str
        Landmark or segment name.
    segment : int
        Index of the segment the point is fixed to.
    local : ndarray, shape (3,)
        The point in that segment's frame, metres (zeros for a joint).
    pixel : ndarray, shape (2,)
        Clicked position ``(x, y)``, pixels.
    """

    name: str
    segment: int
    local: np.ndarray
    pixel: np.ndarray


# ---------------------------------------------------------------- validation
def _check_camera(camera) -> None:
    if not isinstance(camera, Camera):
        raise TypeError(f"camera must be a fauna_nb Camera, got {type(camera).__name__}")


def resolve_targets(skeleton: Skeleton, targets: Mapping) -> list[FitTarget]:
    """Look up the model point of every named target.

    Parameters
    ----------
    skeleton : Skeleton
    targets : mapping str -> (x, y)
        Landmark or segment names to pixel positions.

    Returns
    -------
    list of FitTarget
        In the mapping's order.

    Raises
    ------
    TypeError
        ``skeleton`` is not a Skeleton, or ``targets`` is not a mapping.
    ValueError
        An unknown name, or a pixel that is not two finite numbers.
    """
    check_skeleton(skeleton)
    if not isinstance(targets, Mapping):
        raise TypeError(f"targets must be a mapping name -> (x, y) pixels, got {type(targets)}")
    landmarks = dict(skeleton.metadata.get("landmarks", {}) or {})
    out = []
    for name, xy in targets.items():
        px = np.asarray(xy, dtype=float)
        if px.shape != (2,) or not np.all(np.isfinite(px)):
            raise ValueError(f"target {name!r} must be finite (x, y) pixels, got {xy!r}")
        if name in landmarks:
            seg, local = landmarks[name]
            out.append(FitTarget(str(name), skeleton.index(seg), np.asarray(local, float), px))
        elif name in skeleton:
            out.append(FitTarget(str(name), skeleton.index(name), np.zeros(3), px))
        else:
            raise ValueError(
                f"{name!r} is neither a landmark nor a segment of {skeleton.name!r}; landmarks: "
                f"{sorted(landmarks)}"
            )
    return out


def _world_points(skeleton: Skeleton, state, tg: Sequence[FitTarget]) -> np.ndarray:
    """World positions ``(n, 3)`` of the targets' model points."""
    world = forward_kinematics(skeleton, state)
    seg = np.array([t.segment for t in tg], dtype=np.intp)
    loc = np.array([t.local for t in tg], dtype=float).reshape(-1, 3)
    return np.einsum("nij,nj->ni", world[seg, :3, :3], loc) + world[seg, :3, 3]


def target_residuals(skeleton: Skeleton, pose: Pose, camera: Camera, targets: Mapping) -> dict:
    """Pixel distance between each target and the projection of its model point.

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose
    camera : Camera
    targets : mapping str -> (x, y)
        Landmark or segment names to pixels.

    Returns
    -------
    dict
        name -> distance in pixels (float).
    """
    check_pose(skeleton, pose)
    _check_camera(camera)
    tg = resolve_targets(skeleton, targets)
    if not tg:
        return {}
    proj = camera.project(_world_points(skeleton, pose, tg))
    px = np.array([t.pixel for t in tg])
    d = np.linalg.norm(proj - px, axis=1)
    return {t.name: float(v) for t, v in zip(tg, d, strict=True)}


# ---------------------------------------------------------------- camera
def fit_camera(
    skeleton: Skeleton,
    pose: Pose,
    landmarks: Mapping,
    *,
    kind: str = "orthographic",
    return_residuals: bool = False,
):
    """Fit an orthographic camera to clicked landmark or joint positions.

    Solves the linear least-squares problem ``x_i = cx + s X_i``,
    ``y_i = cy - s Y_i`` for the scale ``s`` (pixels per metre) and the
    offset ``(cx, cy)`` (pixels), with ``(X_i, Y_i)`` the world positions of
    the named points in ``pose``. Depth plays no part (orthographic).

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose
        The model's pose in the frame (e.g. the rest pose, or a fitted one).
        Use points whose relative placement the pose gets right, typically
        the trunk's (withers, tail head, points of hip and shoulder).
    landmarks : mapping str -> (x, y)
        At least two landmark or segment names with their pixel positions;
        their world points must not all coincide.
    kind : {"orthographic"}
        Camera model; only the paper's orthographic camera is fitted.
    return_residuals : bool
        Also return the per-point pixel residuals.

    Returns
    -------
    OrthographicCamera or (OrthographicCamera, dict)
        The camera, and with ``return_residuals`` a dict name -> pixels.

    Raises
    ------
    ValueError
        Fewer than two points, degenerate points, an unknown name or kind,
        or a fit with a non-positive scale (the clicks mirror the model:
        check that left and right, or the landmark names, are not swapped).
    """
    check_pose(skeleton, pose)
    if kind != "orthographic":
        raise ValueError(f"kind must be 'orthographic' (the only fitted camera), got {kind!r}")
    tg = resolve_targets(skeleton, landmarks)
    if len(tg) < 2:
        raise ValueError(f"fit_camera needs at least 2 points, got {len(tg)}")
    w = _world_points(skeleton, pose, tg)
    px = np.array([t.pixel for t in tg])
    n = len(tg)
    # unknowns (s, cx, cy): x = cx + s X ; y = cy - s Y
    a = np.zeros((2 * n, 3))
    a[:n, 0] = w[:, 0]
    a[:n, 1] = 1.0
    a[n:, 0] = -w[:, 1]
    a[n:, 2] = 1.0
    b = np.concatenate([px[:, 0], px[:, 1]])
    spread = np.ptp(w[:, :2], axis=0)
    if float(np.max(spread)) < 1e-9:
        raise ValueError("fit_camera needs points at different world positions; all coincide")
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    s, cx, cy = (float(v) for v in sol)
    if not s > 0:
        raise ValueError(
            f"the fitted scale is {s:.3g} pixels per metre (not positive): the clicked points "
            "mirror the model; check the names and that the subject faces +X (to the right)"
        )
    cam = OrthographicCamera(scale=s, cx=cx, cy=cy)
    if return_residuals:
        d = np.linalg.norm(cam.project(w) - px, axis=1)
        return cam, {t.name: float(v) for t, v in zip(tg, d, strict=True)}
    return cam


_fit_camera = fit_camera  # fit_keyframe's argument of the same name shadows it


# ---------------------------------------------------------------- pose
def trunk_segments(skeleton: Skeleton, groups: Sequence[str] | None = None) -> list[str]:
    """Segments moved as one rigid body in the first stage of :func:`fit_pose`.

    Parameters
    ----------
    skeleton : Skeleton
    groups : sequence of str, optional
        Anatomical groups of the trunk. Default: ``lumbar``, ``thoracic`` and
        ``pelvis`` when the skeleton has any of them (the horse), else the
        root's group.

    Returns
    -------
    list of str
        Segment names, always including the root.
    """
    have = {s.group for s in skeleton.segments}
    if groups is None:
        groups = [g for g in _DEFAULT_TRUNK_GROUPS if g in have] or [skeleton.root.group]
    names = [s.name for s in skeleton.segments if s.group in set(groups)]
    if skeleton.root.name not in names:
        names.insert(0, skeleton.root.name)
    return names


def _limit_box(skeleton: Skeleton, i: int, k: int, use_limits: bool) -> tuple[float, float]:
    lim = skeleton.segments[i].limits if use_limits else None
    rng = getattr(lim, "range", None)
    if rng is None:
        return -np.inf, np.inf
    return float(rng.min[k]), float(rng.max[k])


def _lsq(fun, x0, lo, hi):
    from scipy.optimize import least_squares

    x0 = np.asarray(x0, dtype=float)
    margin = 1e-9
    # an axis whose limits are a single value (RangeLimit allows min == max) stays there;
    # least_squares needs strictly lower < upper bounds for the others
    fixed = lo >= hi
    x = np.where(fixed, lo, np.clip(x0, lo + margin, hi - margin))
    if fixed.all():
        return x
    free = ~fixed

    def free_fun(y):
        full = x.copy()
        full[free] = y
        return fun(full)

    res = least_squares(free_fun, x[free], bounds=(lo[free], hi[free]), method="trf",
                        x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=400)
    x[free] = res.x
    return x


def fit_pose(
    skeleton: Skeleton,
    pose: Pose,
    camera: Camera,
    targets: Mapping,
    *,
    limits: bool = True,
    axes: str = "x",
    trunk: Sequence[str] | None = None,
    fixed_groups: Sequence[str] = _DEFAULT_FIXED_GROUPS,
    prior: float = 2.0,
    return_residuals: bool = False,
):
    """Pose the model so that named points project onto clicked pixels.

    Two stages, both least squares on pixel distances:

    1. **Trunk.** The targets on the trunk segments (:func:`trunk_segments`)
       set the root translation in the image plane (X, Y; depth is kept) and,
       with two or more of them, the root's first Euler angle (pitch for the
       horse). With one trunk target only the translation is fitted, with
       none the trunk is left where it is.
    2. **Appendages.** The other targets are grouped by the first segment
       below the trunk on their path (one group per leg, the neck with the
       head, the tail). In each group the ``axes`` Euler angles of the
       segments between the trunk and the targets are solved (inverse
       kinematics in the image) so that all the group's points land on their
       pixels; the points keep the depth the chain gives them. A weak prior
       ``prior * (theta - theta_start)`` (pixels per radian) keeps an
       under-determined chain (the seven neck vertebrae pulled by a poll and
       a nose) close to its starting shape and spreads the bend over its
       joints. Segments of ``fixed_groups`` (the eyes, ears and nose) are
       never moved: a ``nose_tip`` target moves the head and neck.

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose
        Starting pose (e.g. the rest pose, or the previous key frame).
    camera : Camera
        World-to-pixel map (e.g. from :func:`fit_camera`).
    targets : mapping str -> (x, y)
        Landmark or segment names to pixel positions.
    limits : bool
        Keep the joint angles within the segments' limits: box bounds during
        the solve, then each moved joint is projected onto its full limits
        (reach cones included).
    axes : str
        Euler components solved in the appendages, any of ``"x"``, ``"y"``,
        ``"z"``; the default ``"x"`` is flexion (the sagittal plane, the one a
        side view shows).
    trunk : sequence of str, optional
        Segments of the rigid trunk; default :func:`trunk_segments`.
    fixed_groups : sequence of str
        Anatomical groups never moved by the appendage stage.
    prior : float
        Weight of the pull toward the starting angles, pixels per radian (>= 0).
    return_residuals : bool
        Also return the remaining pixel distance of every target.

    Returns
    -------
    Pose or (Pose, dict)
        The fitted pose, and with ``return_residuals`` a dict name -> pixels.

    Raises
    ------
    TypeError, ValueError
        Bad skeleton, pose, camera, targets or settings.
    """
    check_pose(skeleton, pose)
    _check_camera(camera)
    if not isinstance(axes, str) or not axes or any(c not in _AXES for c in axes.lower()):
        raise ValueError(f"axes must be a non-empty string of 'x', 'y', 'z', got {axes!r}")
    comps = sorted({_AXES[c] for c in axes.lower()})
    if not (np.isfinite(prior) and prior >= 0):
        raise ValueError(f"prior must be a finite number >= 0 (pixels per radian), got {prior!r}")
    if not isinstance(limits, bool):
        raise TypeError(f"limits must be True or False, got {limits!r}")
    tg = resolve_targets(skeleton, targets)
    trunk_names = trunk_segments(skeleton) if trunk is None else list(trunk)
    trunk_idx = set(int(i) for i in skeleton.indices(trunk_names))
    if 0 not in trunk_idx:
        raise ValueError(f"trunk must contain the root {skeleton.root.name!r}")
    fixed = {i for i, s in enumerate(skeleton.segments) if s.group in set(fixed_groups)}
    rot = np.array(pose.rotations, dtype=float)
    trans = np.array(pose.root_translation, dtype=float)

    # ---- stage 1: the trunk as a rigid body
    trunk_tg = [t for t in tg if t.segment in trunk_idx]
    if trunk_tg:
        px = np.array([t.pixel for t in trunk_tg])
        free_pitch = len(trunk_tg) >= 2
        x0 = [trans[0], trans[1]] + ([rot[0, 0]] if free_pitch else [])
        lo = np.array([-np.inf, -np.inf] + ([-np.inf] if free_pitch else []))
        hi = -lo

        def trunk_res(x):
            t = trans.copy()
            t[:2] = x[:2]
            r = rot.copy()
            if free_pitch:
                r[0, 0] = x[2]
            return (camera.project(_world_points(skeleton, (r, t), trunk_tg)) - px).ravel()

        x = _lsq(trunk_res, x0, lo, hi)
        trans[:2] = x[:2]
        if free_pitch:
            rot[0, 0] = x[2]

    # ---- stage 2: the appendages, one group per first segment below the trunk
    for _, segs_arr, group in _appendage_groups(skeleton, tg, trunk_idx, fixed):
        segs = [int(i) for i in segs_arr]
        params = [(i, k) for i in segs for k in comps]
        theta0 = np.array([rot[i, k] for i, k in params])
        box = [_limit_box(skeleton, i, k, limits) for i, k in params]
        lo = np.array([b[0] for b in box])
        hi = np.array([b[1] for b in box])
        px = np.array([t.pixel for t in group])
        seg_rows = np.array([i for i, _ in params], dtype=np.intp)
        seg_cols = np.array([k for _, k in params], dtype=np.intp)

        def group_res(x, group=group, px=px, theta0=theta0, rows=seg_rows, cols=seg_cols):
            r = rot.copy()
            r[rows, cols] = x
            d = camera.project(_world_points(skeleton, (r, trans), group)) - px
            return np.concatenate([d.ravel(), prior * (x - theta0)])

        x = _lsq(group_res, theta0, lo, hi)
        rot[seg_rows, seg_cols] = x
        if limits:
            for i in segs:
                lim = skeleton.segments[i].limits
                if lim is not None and not getattr(lim, "is_free", False):
                    rot[i] = lim.project(rot[i], skeleton.euler_sequence)
    out = Pose(rot, trans)
    if return_residuals:
        return out, target_residuals(skeleton, out, camera, targets)
    return out


# ================================================================ key-frame fit (multi-start)
#: Supersegments whose lengths :func:`fit_keyframe` may fit (``proportions=True``), by
#: anatomical group and segment-name suffix; left and right share a factor.
PROPORTION_GROUPS = {
    "body": ("thoracic", "lumbar"),
    "neck": ("cervical",),
    "head": ("head",),
    "arm": ("F_scapula", "F_shoulder"),
    "foreleg": ("F_elbow", "F_carpus"),
    "thigh": ("H_hip", "H_stifle"),
    "hind_cannon": ("H_hock",),
    "digit": ("_fetlock", "_pastern", "_coffin"),
}

# prior stiffness (pixels per radian) by segment suffix: the distal digit joints bend only
# where the image demands it (a foot landmark alone cannot tell pastern from coffin)
_DISTAL_PRIOR = {"_pastern": 30.0, "_coffin": 20.0}


_N_SCREENED = 6  # starts per appendage refined after screening by their raw residual
_BEND_PRIOR = 30.0  # pixels per radian of whole-back bend
_SKIN_MAX = 0.15  # m, largest skin slide of a skin marker

#: Horse-10 landmarks that are skin (or outline) points over moving bone, with the standard
#: deviation (m) of their slide against the bone for ``fit_keyframe(skin=True)``. Skin over
#: the proximal limbs slides by several centimetres, up to about 10 cm, against the joint
#: centres beneath it during locomotion (van Weeren, van den Bogert & Barneveld 1990,
#: Equine Vet. J. Suppl. 9; 1992, J. Equine Vet. Sci. 12); distal to the carpus and the
#: tarsus it barely moves, so the knees, hocks, fetlocks and hooves have no slide. The
#: chest's and the flank's outline points (Girth, Stifle) are placed where the outline
#: is, not on a bone point.
HORSE10_SKIN_SLIDE = {"Shoulder": 0.04, "Midshoulder": 0.04, "Elbow": 0.04, "Girth": 0.04,
                      "Wither": 0.03, "Hip": 0.03, "Stifle": 0.04, "Ischium": 0.03}


class FitWarning(UserWarning):
    """A key-frame fit left landmarks further from their clicks than the threshold."""


@dataclass(frozen=True)
class KeyframeFit:
    """Result of :func:`fit_keyframe`.

    Attributes
    ----------
    pose : Pose
    camera : OrthographicCamera
    skeleton : Skeleton
        The skeleton the pose belongs to (with fitted proportions when asked).
    residuals : dict
        Landmark name -> pixel distance after the fit.
    mean_px, max_px : float
        Mean and largest residual, pixels.
    start : str
        The starting pose each appendage was taken from (e.g. ``"LF_scapula:
        gallop@0.25, ..."``; ``"~"`` marks mirrored legs).
    proportions : dict
        Group -> length factor (1 when not fitted).
    cost_per_start : dict
        Start name -> summed mean residual of the appendages fitted from it (pixels).
    skin_slide : dict
        Skin marker name -> its slide (3,) in world metres (X, Y; Z 0) in this frame
        (``skin``); ``skeleton``'s landmarks include it.
    """

    pose: Pose
    camera: OrthographicCamera
    skeleton: Skeleton
    residuals: dict
    mean_px: float
    max_px: float
    start: str
    proportions: dict
    cost_per_start: dict
    skin_slide: dict = field(default_factory=dict)


def _x_box(skeleton: Skeleton, i: int) -> tuple[float, float]:
    """Bounds of a segment's X (flexion) angle from its range or reach cone."""
    lim = skeleton.segments[i].limits
    if lim is None or getattr(lim, "is_free", False):
        return -np.inf, np.inf
    rng = getattr(lim, "range", None)
    lo, hi = -np.inf, np.inf
    if rng is not None:
        lo, hi = float(rng.min[0]), float(rng.max[0])
    cone = getattr(lim, "cone", None)
    if cone is not None:
        poly = np.asarray(cone.polygon, dtype=float)
        th = np.arctan2(-poly[:, 1], poly[:, 2])
        lo, hi = max(lo, float(th.min())), min(hi, float(th.max()))
    return lo, hi


def mirror_pose(skeleton: Skeleton, pose: Pose) -> Pose:
    """The pose with the left and right legs' joint angles swapped.

    A side view cannot tell the near from the far leg of a pair; a fit tries
    both. Segments named ``L<rest>`` and ``R<rest>`` swap (``LF_carpus`` with
    ``RF_carpus``, ``L_eye`` with ``R_eye``).
    """
    rot = np.array(pose.rotations, dtype=float)
    out = rot.copy()
    for i, s in enumerate(skeleton.segments):
        if s.name[:1] == "L" and ("R" + s.name[1:]) in skeleton and s.name[1:2] in ("F", "H",
                                                                                     "_"):
            j = skeleton.index("R" + s.name[1:])
            out[i], out[j] = rot[j], rot[i]
    return Pose(out, np.array(pose.root_translation, dtype=float))


def _library_path():
    # generated from this layer's synthetic gaits, so it ships beside this module
    return Path(__file__).resolve().parent / "gait_poses.json"


def build_pose_library(skeleton: Skeleton | None = None, *,
                       gaits: Sequence[str] = ("walk", "trot", "canter", "gallop"),
                       n_phases: int = 4) -> dict:
    """Sample the synthetic gait library into starting poses (what ``gait_poses.json`` holds).

    Runs :func:`fauna_nb.capture.synthetic.horse_gait` for every gait (tens of
    seconds) and keeps ``n_phases`` evenly spaced phases of the stride.

    Returns
    -------
    dict
        ``"gait@phase"`` -> ``{"rotations": {segment: [x, y, z] degrees}, "root_height": m}``.
    """
    from fauna_nb.model.presets import horse

    from .synthetic import horse_gait

    sk = horse() if skeleton is None else skeleton
    if isinstance(n_phases, bool) or not isinstance(n_phases, (int, np.integer)) or n_phases < 1:
        raise ValueError(f"n_phases must be an integer >= 1, got {n_phases!r}")
    out = {}
    for g in gaits:
        sg = horse_gait(g, n_frames=16 * n_phases, fps=16.0 * n_phases, skeleton=sk)
        f0 = float(sg.params["stride_frequency"])
        m = sg.motion
        for k in range(n_phases):
            ph = k / n_phases
            t = int(round(ph / f0 * m.fps)) % m.n_frames
            rot = np.degrees(m.rotations[t])
            out[f"{g}@{ph:.2f}"] = {
                "rotations": {s.name: [round(float(v), 2) for v in rot[i]]
                              for i, s in enumerate(sk.segments) if np.any(np.abs(rot[i]) > 0.05)},
                "root_height": round(float(m.root_translation[t][1]), 4),
            }
    return out


def starting_poses(skeleton: Skeleton, *, gaits: Sequence[str] | None = None,
                   mirror: bool = True, library: Mapping | None = None) -> dict:
    """Candidate starting poses for :func:`fit_keyframe`: the rest pose and gait phases.

    Parameters
    ----------
    skeleton : Skeleton
        Joint angles are applied by segment name (rest-relative, so they fit
        any scaled horse); skeletons without the horse's names get the rest
        pose only.
    gaits : sequence of str, optional
        Keep only these gaits of the library (default all: walk, trot,
        canter, gallop).
    mirror : bool
        Add every gait pose with the left and right legs swapped (:func:`mirror_pose`).
    library : mapping, optional
        Poses as returned by :func:`build_pose_library`; default the bundled
        ``fauna_nb/capture/gait_poses.json`` (the synthetic library sampled at 4
        phases of each gait's stride).

    Returns
    -------
    dict
        Name (``"rest"``, ``"gallop@0.25"``, ``"~gallop@0.25"`` mirrored) -> Pose.
    """
    import json

    out = {"rest": Pose.rest(skeleton)}
    if library is None:
        with open(_library_path(), encoding="utf-8") as f:
            library = json.load(f)["poses"]
    for name, entry in library.items():
        if gaits is not None and name.split("@")[0] not in gaits:
            continue
        rot = np.zeros((skeleton.n_segments, 3))
        hit = 0
        for seg, ang in entry["rotations"].items():
            if seg in skeleton:
                rot[skeleton.index(seg)] = np.radians(ang)
                hit += 1
        if hit == 0:
            continue
        tr = np.array(Pose.rest(skeleton).root_translation, dtype=float)
        p = Pose(rot, tr)
        out[name] = p
        if mirror:
            out["~" + name] = mirror_pose(skeleton, p)
    return out


def _group_segment_names(skeleton: Skeleton, group: str) -> list[str]:
    """Segments of one :data:`PROPORTION_GROUPS` entry (by anatomical group or name suffix)."""
    keys = PROPORTION_GROUPS[group]
    return [s.name for s in skeleton.segments
            if s.group in keys or any(s.name.endswith(k) for k in keys if k.startswith("_")
                                      or k[:2] in ("F_", "H_"))]


def _scaled_skeleton(skeleton: Skeleton, factors: Mapping[str, float]) -> Skeleton:
    from fauna_nb.model import geometry

    sk = skeleton
    for group, f in factors.items():
        if abs(f - 1.0) < 1e-9:
            continue
        names = _group_segment_names(sk, group)
        if names:
            sk = geometry.scale_supersegment(sk, names, float(f), keep_on_ground=False)
    return sk


class _ScaledFK:
    """Forward kinematics with supersegment length factors, without rebuilding the skeleton.

    A factor ``f`` on a segment scales the along-axis (local z) component of
    its children's rest translations and of the landmarks on it, as
    :func:`fauna_nb.model.geometry.scale_supersegment` does.
    """

    def __init__(self, skeleton: Skeleton, groups: Sequence[str], tg: Sequence[FitTarget]):
        self.groups = list(groups)
        n = skeleton.n_segments
        self.member = np.full(n, -1, dtype=np.intp)
        for gi, g in enumerate(self.groups):
            self.member[np.asarray(skeleton.indices(_group_segment_names(skeleton, g)),
                                   dtype=np.intp)] = gi
        self.rest = np.ascontiguousarray(skeleton.rest_matrices, dtype=float)
        self.parents = np.ascontiguousarray(skeleton.parents, dtype=np.int64)
        self.axes = axis_indices(skeleton.euler_sequence)
        self.seg = np.array([t.segment for t in tg], dtype=np.intp)
        self.loc = np.array([t.local for t in tg], dtype=float).reshape(-1, 3)
        self.out = np.empty((1, n, 4, 4))

    def points(self, logf, rot, trans) -> np.ndarray:
        """World positions ``(n_targets, 3)`` with length factors ``exp(logf)``."""
        from fauna_nb.model.kinematics import SkeletonArrays, _fk_kernel

        fseg = np.ones(len(self.member))
        m = self.member >= 0
        fseg[m] = np.exp(np.asarray(logf)[self.member[m]])
        rest = self.rest.copy()
        has = self.parents >= 0
        rest[has, 2, 3] *= fseg[self.parents[has]]
        _fk_kernel(SkeletonArrays(rest, self.parents, self.axes),
                   np.ascontiguousarray(rot, dtype=float)[None],
                   np.ascontiguousarray(trans, dtype=float)[None], self.out)
        w = self.out[0]
        loc = self.loc.copy()
        loc[:, 2] *= fseg[self.seg]
        return np.einsum("nij,nj->ni", w[self.seg, :3, :3], loc) + w[self.seg, :3, 3]


class _Problem:
    """Camera + trunk + appendage angles packed in one parameter vector."""

    def __init__(self, skeleton, tg, trunk_idx, fixed, prior, fit_cam, bend=True, image=None,
                 groups=(), prop_stiffness=40.0, prop_bounds=(0.8, 1.25), skin=None,
                 skin_weight=3.0):
        self.sk = skeleton
        # skin markers: a world (X, Y) slide per target, weight skin_weight px per its sd
        skin = dict(skin or {})
        self.skin_idx = np.array([k for k, t in enumerate(tg) if t.name in skin], dtype=np.intp)
        self.skin_k = np.array([skin_weight / skin[tg[k].name] for k in self.skin_idx])
        self.slides = {}
        # supersegment log-length factors solved with the pose (the individual's build)
        self.scaler = _ScaledFK(skeleton, groups, tg) if groups else None
        self.ng = len(groups)
        self.prop_stiffness = float(prop_stiffness)
        self.prop_bounds = (float(np.log(prop_bounds[0])), float(np.log(prop_bounds[1])))
        self.image = image  # (OutsideTerm, weight) or None
        self.tg = tg
        self.px = np.array([t.pixel for t in tg])
        self.fit_cam = fit_cam
        movable = _movable(skeleton, tg, trunk_idx, fixed)
        # the lumbosacral joint bends the croup against the back (gallop, jump)
        if "pelvis" in skeleton and any(t.segment == skeleton.index("pelvis") or
                                        self._below(t.segment, skeleton.index("pelvis"))
                                        for t in tg):
            movable.add(skeleton.index("pelvis"))
        self.segs = np.array(sorted(movable), dtype=np.intp)
        box = [_x_box(skeleton, int(i)) for i in self.segs]
        self.lo_a = np.array([b[0] for b in box])
        self.hi_a = np.array([b[1] for b in box])
        names = [skeleton.segments[int(i)].name for i in self.segs]
        self.prior = np.array([_DISTAL_PRIOR.get(next((k for k in _DISTAL_PRIOR
                                                        if n.endswith(k)), ""), prior)
                               for n in names])
        # the back bends as a whole: one parameter per spinal group, spread evenly
        self.bends = []
        if bend:
            for g in ("thoracic", "lumbar"):
                idx = np.array([i for i, s in enumerate(skeleton.segments)
                                if s.group == g and i != 0], dtype=np.intp)
                if idx.size:
                    self.bends.append(idx)
        box = [(-np.inf, np.inf)] * len(self.bends)
        for k, idx in enumerate(self.bends):
            los, his = zip(*(_x_box(skeleton, int(i)) for i in idx), strict=True)
            box[k] = (float(np.sum(los)), float(np.sum(his)))
        self.lo_b = np.array([b[0] for b in box])
        self.hi_b = np.array([b[1] for b in box])

    def _below(self, i, anc):
        parents = self.sk.parents
        while i >= 0:
            if i == anc:
                return True
            i = int(parents[i])
        return False

    def pack(self, cam, rot, trans):
        # the camera's scale only: its offset and the root translation would be one gauge
        head = [np.log(cam.scale)] if self.fit_cam else []
        return np.concatenate([head, [trans[0], trans[1], rot[0, 0]], rot[self.segs, 0],
                               np.zeros(len(self.bends)), np.zeros(self.ng),
                               np.zeros(2 * len(self.skin_idx))])

    def bounds(self):
        nc = 1 if self.fit_cam else 0
        ns = 2 * len(self.skin_idx)
        lo = np.concatenate([[-np.inf] * nc, [-np.inf] * 3, self.lo_a, self.lo_b,
                             [self.prop_bounds[0]] * self.ng, [-_SKIN_MAX] * ns])
        hi = np.concatenate([[np.inf] * nc, [np.inf] * 3, self.hi_a, self.hi_b,
                             [self.prop_bounds[1]] * self.ng, [_SKIN_MAX] * ns])
        return lo, hi

    def split(self, x):
        """(bends, log length factors, skin slides (n_skin, 2)) of a parameter vector."""
        tail = len(x) - 2 * len(self.skin_idx)
        nb, ng = len(self.bends), self.ng
        return (x[tail - nb - ng:tail - ng], x[tail - ng:tail],
                np.asarray(x[tail:]).reshape(-1, 2))

    def model_pixels(self, x, cam, rot, trans):
        """Projected model points ``(n_targets, 2)``, skin markers slid."""
        _, logf, slide = self.split(x)
        if self.scaler is not None:
            w = self.scaler.points(logf, rot, trans)
        else:
            w = _world_points(self.sk, (rot, trans), self.tg)
        proj = cam.project(w)
        if len(self.skin_idx):
            proj[self.skin_idx] += cam.scale * slide * [1.0, -1.0]
        return proj

    def unpack(self, x, cam, rot0, trans0):
        k = 0
        if self.fit_cam:
            cam = OrthographicCamera(scale=float(np.exp(x[0])), cx=cam.cx, cy=cam.cy)
            k = 1
        rot = rot0.copy()
        trans = trans0.copy()
        trans[0], trans[1] = x[k], x[k + 1]
        rot[0, 0] = x[k + 2]
        na = len(self.segs)
        rot[self.segs, 0] = x[k + 3:k + 3 + na]
        nb = len(self.bends)
        for b, idx in zip(x[k + 3 + na:k + 3 + na + nb], self.bends, strict=True):
            rot[idx, 0] = rot0[idx, 0] + b / len(idx)
        return cam, rot, trans

    def residual(self, x, cam, rot0, trans0, theta0):
        cam, rot, trans = self.unpack(x, cam, rot0, trans0)
        bend, logf, slide = self.split(x)
        d = self.model_pixels(x, cam, rot, trans) - self.px
        parts = [d.ravel(), self.prior * (rot[self.segs, 0] - theta0), _BEND_PRIOR * bend,
                 self.prop_stiffness * logf, (self.skin_k[:, None] * slide).ravel()]
        if self.image is not None:
            term, weight = self.image
            parts.append(weight * term.residuals(self.sk, (rot, trans), cam))
        return np.concatenate(parts)


def _solve(problem: _Problem, cam, pose: Pose, max_nfev: int):
    from scipy.optimize import least_squares

    rot0 = np.array(pose.rotations, dtype=float)
    trans0 = np.array(pose.root_translation, dtype=float)
    theta0 = rot0[problem.segs, 0].copy()
    # a whole-back bend keeps every joint of its group within its limits from this start
    for k, idx in enumerate(problem.bends):
        box = np.array([_x_box(problem.sk, int(i)) for i in idx])
        n = len(idx)
        problem.lo_b[k] = min(0.0, n * float(np.max(box[:, 0] - rot0[idx, 0])))
        problem.hi_b[k] = max(0.0, n * float(np.min(box[:, 1] - rot0[idx, 0])))
        if problem.hi_b[k] - problem.lo_b[k] < 1e-6:
            problem.lo_b[k], problem.hi_b[k] = -1e-6, 1e-6
    lo, hi = problem.bounds()
    x0 = problem.pack(cam, rot0, trans0)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    x0 = np.clip(x0, lo + 1e-6 * span, hi - 1e-6 * span)
    theta0 = np.clip(theta0, problem.lo_a, problem.hi_a)
    res = least_squares(problem.residual, x0, bounds=(lo, hi), method="trf",
                        args=(cam, rot0, trans0, theta0), max_nfev=max_nfev, xtol=1e-8,
                        ftol=1e-8)
    cam2, rot, trans = problem.unpack(res.x, cam, rot0, trans0)
    _, logf, slide = problem.split(res.x)
    if problem.scaler is not None:
        problem.factors = {g: float(np.exp(v)) for g, v in zip(problem.scaler.groups, logf,
                                                                  strict=True)}
    problem.slides = {problem.tg[k].name: np.array([v[0], v[1], 0.0])
                      for k, v in zip(problem.skin_idx, slide, strict=True)}
    d = np.linalg.norm(problem.model_pixels(res.x, cam2, rot, trans) - problem.px, axis=1)
    return cam2, Pose(rot, trans), float(d.mean())


def _fit_proportions(skeleton, pose, camera, targets, factors, stiffness, bounds):
    from scipy.optimize import least_squares

    groups = list(factors)
    tg0 = resolve_targets(skeleton, targets)
    px = np.array([t.pixel for t in tg0])

    def fun(x):
        f = dict(zip(groups, np.exp(x[3:]), strict=True))
        sk = _scaled_skeleton(skeleton, f)
        cam = OrthographicCamera(scale=float(np.exp(x[0])), cx=float(x[1]), cy=float(x[2]))
        tg = resolve_targets(sk, targets)
        d = cam.project(_world_points(sk, pose, tg)) - px
        return np.concatenate([d.ravel(), stiffness * x[3:]])

    x0 = np.concatenate([[np.log(camera.scale), camera.cx, camera.cy],
                         np.log([factors[g] for g in groups])])
    lo = np.concatenate([[-np.inf] * 3, [np.log(bounds[0])] * len(groups)])
    hi = np.concatenate([[np.inf] * 3, [np.log(bounds[1])] * len(groups)])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    res = least_squares(fun, x0, bounds=(lo, hi), method="trf", max_nfev=60)
    f = dict(zip(groups, (float(v) for v in np.exp(res.x[3:])), strict=True))
    cam = OrthographicCamera(scale=float(np.exp(res.x[0])), cx=float(res.x[1]),
                             cy=float(res.x[2]))
    return f, cam


def _offset_landmarks(skeleton: Skeleton, offsets: Mapping) -> Skeleton:
    """A copy of the skeleton with the named landmarks moved by local offsets (3,), metres."""
    lms = dict(skeleton.metadata.get("landmarks", {}) or {})
    for name, d in offsets.items():
        seg, loc = lms[name]
        lms[name] = [seg, [float(v) for v in np.asarray(loc, float) + np.asarray(d, float)]]
    meta = dict(skeleton.metadata)
    meta["landmarks"] = lms
    return Skeleton(skeleton.segments, name=skeleton.name, euler_sequence=skeleton.euler_sequence,
                    metadata=meta)


def _skin_table(skeleton: Skeleton, tg, skin) -> dict:
    """Skin marker name -> slide sd (m) for the targets that are landmarks."""
    if skin is None or skin is False:
        return {}
    table = HORSE10_SKIN_SLIDE if skin is True else skin
    if not isinstance(table, Mapping):
        raise TypeError(f"skin must be True, None or a mapping name -> sd (m), got {skin!r}")
    lms = skeleton.metadata.get("landmarks", {}) or {}
    out = {}
    for name, sd in table.items():
        if not (np.isfinite(sd) and sd > 0):
            raise ValueError(f"skin sd of {name!r} must be a positive number (m), got {sd!r}")
        if name in lms and any(t.name == name for t in tg):
            out[name] = float(sd)
    return out


def _samples(skeleton):
    from .image_evidence import OutsideTerm

    t = OutsideTerm.from_image(skeleton, np.zeros((2, 2), np.uint8), mask=np.ones((2, 2), bool))
    return t.segments, t.along


def _movable(skeleton, tg, trunk_idx, fixed) -> set:
    """Segments between the trunk and the targets whose angles move them.

    A target on a joint (zero local offset) is not moved by its own segment's rotation.
    """
    parents = skeleton.parents
    movable: set[int] = set()
    for t in tg:
        i = t.segment
        own = np.linalg.norm(t.local) > 1e-12
        while i >= 0 and i not in trunk_idx:
            if (i != t.segment or own) and i not in fixed:
                movable.add(i)
            i = int(parents[i])
    return movable


def _appendage_groups(skeleton, tg, trunk_idx, fixed):
    """(first segment below the trunk, movable segment indices, targets) per appendage."""
    parents = skeleton.parents
    groups: dict[int, list] = {}
    for t in tg:
        if t.segment in trunk_idx:
            continue
        i = t.segment
        path = []
        while i >= 0 and i not in trunk_idx:
            path.append(i)
            i = int(parents[i])
        groups.setdefault(path[-1], []).append(t)
    out = []
    for first, gtg in groups.items():
        movable = _movable(skeleton, gtg, trunk_idx, fixed)
        if movable:
            out.append((first, np.array(sorted(movable), dtype=np.intp), gtg))
    return out


def _group_solve(skeleton, rot, trans, camera, gtg, segs, prior, max_nfev=60):
    """Flexion angles of one appendage's segments fitted to its targets (``rot`` is the start).

    Returns the angles and the mean pixel residual.
    """
    from scipy.optimize import least_squares

    px = np.array([t.pixel for t in gtg])
    box = [_x_box(skeleton, int(i)) for i in segs]
    lo = np.array([b[0] for b in box])
    hi = np.array([b[1] for b in box])
    theta0 = np.clip(rot[segs, 0], lo, hi)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    x0 = np.clip(theta0, lo + 1e-6 * span, hi - 1e-6 * span)
    names = [skeleton.segments[int(i)].name for i in segs]
    w = np.array([_DISTAL_PRIOR.get(next((k for k in _DISTAL_PRIOR if n.endswith(k)), ""), prior)
                  for n in names])
    r = rot.copy()

    def fun(x):
        r[segs, 0] = x
        d = camera.project(_world_points(skeleton, (r, trans), gtg)) - px
        return np.concatenate([d.ravel(), w * (x - theta0)])

    res = least_squares(fun, x0, bounds=(lo, hi), method="trf", max_nfev=max_nfev)
    r[segs, 0] = res.x
    d = np.linalg.norm(camera.project(_world_points(skeleton, (r, trans), gtg)) - px, axis=1)
    return res.x, float(d.mean())


def fit_keyframe(
    skeleton: Skeleton,
    targets: Mapping,
    *,
    camera: Camera | None = None,
    pose: Pose | None = None,
    starts: Mapping | None = None,
    fit_camera: bool = True,
    proportions: bool | Sequence[str] = False,
    limits: bool = True,
    prior: float = 3.0,
    proportion_stiffness: float = 40.0,
    proportion_bounds: tuple[float, float] = (0.8, 1.25),
    warn_px: float | None = 5.0,
    image=None,
    image_weight: float = 0.3,
    ground_y: int | None = None,
    skin: bool | Mapping | None = None,
    skin_weight: float = 3.0,
) -> KeyframeFit:
    """Fit the camera, the pose (and optionally the proportions) to clicked landmarks.

    Unlike :func:`fit_pose` (trunk first, then each appendage from the given
    pose), every unknown is solved in one bounded least-squares problem: the
    orthographic camera (scale, offset), the trunk (root translation in the
    image plane, pitch, the lumbosacral bend) and the flexion (X) angles of
    every joint between the trunk and a target, from several starting poses:
    the rest pose and phases of the synthetic gait library
    (:func:`starting_poses`, with the legs mirrored because a side view cannot
    tell the near leg from the far one). Given the trunk the appendages are
    independent, so each leg, the neck and the tail takes the start whose
    angles fit its own landmarks best; then everything is solved together.
    With ``proportions`` the lengths of the
    supersegments of :data:`PROPORTION_GROUPS` (body, neck, head, arm,
    forearm+cannon, thigh+gaskin, hind cannon, digit; left and right alike)
    are then fitted to the same landmarks (a stiff prior keeps them near the
    preset, within ``proportion_bounds``), and the pose is fitted again: the
    individual horse.

    Joint angles stay within the limits' flexion bounds (``limits=True``); a
    weak prior ``prior * (theta - theta_start)`` (pixels per radian) keeps
    joints no target constrains near the start, so withheld joints land where
    the gait library puts them.

    Parameters
    ----------
    skeleton : Skeleton
    targets : mapping str -> (x, y)
        Landmark or segment names (e.g. Horse-10 names after
        :func:`fauna_nb.capture.landmark_maps.with_keypoint_landmarks`) to
        pixels; at least 3.
    camera : Camera, optional
        Starting (or, with ``fit_camera=False``, fixed) camera; default
        fitted to the targets from each start.
    pose : Pose, optional
        An extra start (e.g. the previous key frame), named ``"given"``.
    starts : mapping name -> Pose, optional
        Starting poses; default :func:`starting_poses`.
    fit_camera : bool
    proportions : bool or sequence of str
        Fit the lengths of all (True) or the named :data:`PROPORTION_GROUPS`.
    limits : bool
        Bound the flexion angles by the joint limits.
    prior : float
        Pixels per radian toward the starting angles (>= 0).
    proportion_stiffness : float
        Pixels per unit log-length-factor toward the preset.
    proportion_bounds : (float, float)
        Smallest and largest length factor.
    warn_px : float or None
        Warn (:class:`FitWarning`) naming the landmarks left further than this
        many pixels from their clicks; None never warns.
    image : ndarray, optional
        The frame (dark animal on a light background). Adds the image
        evidence of :class:`fauna_nb.capture.image_evidence.OutsideTerm` to
        the joint solve: sample points on the limb, neck and head bone axes
        are pulled into the animal's silhouette.
    image_weight : float
        Weight of that term (per pixel outside, against a landmark pixel).
    ground_y : int, optional
        Image rows from this one down are background for the silhouette.
    skin : True or mapping name -> sd (m), optional
        Skin markers: landmarks whose labelled point may slide in the image plane
        against the bone point (skin over the proximal limbs, outline points),
        solved per frame with a prior of ``skin_weight`` pixels per standard
        deviation; True uses :data:`HORSE10_SKIN_SLIDE`. The returned skeleton's
        landmarks include the slides (``KeyframeFit.skin_slide``).
    skin_weight : float
        Pixels of residual that a slide of one standard deviation costs (> 0).

    Returns
    -------
    KeyframeFit

    Raises
    ------
    TypeError, ValueError
        Bad skeleton, targets or settings; fewer than 3 targets; no camera
        with ``fit_camera=False``.
    """
    import warnings

    check_skeleton(skeleton)
    tg = resolve_targets(skeleton, targets)
    if len(tg) < 3:
        raise ValueError(f"fit_keyframe needs at least 3 targets, got {len(tg)}")
    if not (np.isfinite(prior) and prior >= 0):
        raise ValueError(f"prior must be a finite number >= 0, got {prior!r}")
    if not (np.isfinite(skin_weight) and skin_weight > 0):
        raise ValueError(f"skin_weight must be a positive number, got {skin_weight!r}")
    skin_sd = _skin_table(skeleton, tg, skin)
    sk_kw = {"skin": skin_sd, "skin_weight": float(skin_weight)}
    if camera is not None:
        _check_camera(camera)
        if not isinstance(camera, OrthographicCamera):
            raise ValueError("fit_keyframe fits an orthographic camera; got "
                             f"{type(camera).__name__}")
    elif not fit_camera:
        raise ValueError("fit_camera=False needs a camera")
    if proportions is True:
        groups = list(PROPORTION_GROUPS)
    elif proportions is False or proportions is None:
        groups = []
    else:
        groups = list(proportions)
        bad = [g for g in groups if g not in PROPORTION_GROUPS]
        if bad:
            raise ValueError(f"unknown proportion groups {bad}; known: {list(PROPORTION_GROUPS)}")
    sk0 = skeleton
    if not limits:
        import dataclasses

        sk0 = skeleton.replace_segments([dataclasses.replace(s, limits=None)
                                         for s in skeleton.segments])
    cand = dict(starting_poses(sk0) if starts is None else starts)
    if pose is not None:
        check_pose(sk0, pose)
        cand = {"given": pose, **cand}
    if not cand:
        raise ValueError("no starting pose")
    rigid = set(int(i) for i in sk0.indices(trunk_segments(sk0)))
    trunk_names = {t.name: targets[t.name] for t in tg if t.segment in rigid}
    # the pelvis bends at the lumbosacral joint in the global solve
    trunk_idx = rigid - ({sk0.index("pelvis")} if "pelvis" in sk0 else set())
    fixed = {i for i, s in enumerate(sk0.segments) if s.group in set(_DEFAULT_FIXED_GROUPS)}

    # ---- 1. camera and rigid trunk, from the first start (the rest pose or the given one)
    first = next(iter(cand.values()))
    cam = camera
    p = first
    if cam is None:
        pts = trunk_names if len(trunk_names) >= 2 else dict(targets)
        cam = _fit_camera(sk0, p, pts)
    for _ in range(3 if (fit_camera and len(trunk_names) >= 2) else 1):
        if trunk_names:
            p = fit_pose(sk0, p, cam, trunk_names, limits=limits)
        if fit_camera and len(trunk_names) >= 2:
            cam = _fit_camera(sk0, p, trunk_names)
    # ---- 2. every appendage from its best start (legs are independent given the trunk)
    rot = np.array(p.rotations, dtype=float)
    trans = np.array(p.root_translation, dtype=float)
    chosen = {}
    costs = {}
    for first_seg, gsegs, gtg in _appendage_groups(sk0, tg, rigid, fixed):
        best = None
        gpx = np.array([t.pixel for t in gtg])
        screen = {}
        for name, q in cand.items():
            r = rot.copy()
            r[gsegs] = np.asarray(q.rotations)[gsegs]
            d = cam.project(_world_points(sk0, (r, trans), gtg)) - gpx
            screen[name] = float(np.linalg.norm(d, axis=1).mean())
        for name in sorted(screen, key=screen.get)[:_N_SCREENED]:
            r = rot.copy()
            r[gsegs] = np.asarray(cand[name].rotations)[gsegs]
            x, c = _group_solve(sk0, r, trans, cam, gtg, gsegs, prior)
            costs[name] = costs.get(name, 0.0) + c
            if best is None or c < best[0]:
                best = (c, name, r[gsegs].copy(), x)
        rot[gsegs] = best[2]
        rot[gsegs, 0] = best[3]
        chosen[sk0.segments[first_seg].name] = best[1]
    p = Pose(rot, trans)
    # ---- 3. everything at once (camera, trunk, back, appendages) from there
    img_term = None
    if image is not None:
        from .image_evidence import OutsideTerm

        if not (np.isfinite(image_weight) and image_weight >= 0):
            raise ValueError(f"image_weight must be a finite number >= 0, got {image_weight!r}")
        img_term = (OutsideTerm.from_image(sk0, image, ground_y=ground_y), float(image_weight))
    last = _Problem(sk0, tg, trunk_idx, fixed, prior, fit_camera, image=img_term, **sk_kw)
    cam, p, _ = _solve(last, cam, p, 300)
    win = ", ".join(f"{k}: {v}" for k, v in chosen.items()) or "rest"
    sk = sk0
    factors = {g: 1.0 for g in PROPORTION_GROUPS}
    if groups:
        # proportions and pose in one solve (alternating them stalls: a longer bone and a
        # straighter joint trade off), then once more on the scaled skeleton with the image
        prob = _Problem(sk0, tg, trunk_idx, fixed, prior, fit_camera, groups=groups,
                        prop_stiffness=proportion_stiffness, prop_bounds=proportion_bounds,
                        **sk_kw)
        cam, p, _ = _solve(prob, cam, p, 600)
        last = prob
        fac = prob.factors
        sk = _scaled_skeleton(sk0, fac)
        if img_term is not None:
            from .image_evidence import OutsideTerm

            img_term = (OutsideTerm(img_term[0].distance, *_samples(sk)), img_term[1])
            last = _Problem(sk, resolve_targets(sk, targets), trunk_idx, fixed, prior,
                            fit_camera, image=img_term, **sk_kw)
            cam, p, _ = _solve(last, cam, p, 400)
        factors.update(fac)
    if limits:
        table = [s.limits for s in sk.segments]
        rot = np.array(p.rotations)
        for i, lim in enumerate(table):
            if lim is not None and not getattr(lim, "is_free", False):
                rot[i] = lim.project(rot[i], sk.euler_sequence)
        p = Pose(rot, np.array(p.root_translation))
    if not limits:
        sk = skeleton if not groups else _scaled_skeleton(skeleton, {g: factors[g]
                                                                     for g in groups})
    slides = dict(last.slides)
    if slides:
        # the skin markers' slides as landmark offsets on their segments in this pose
        world = forward_kinematics(sk, p)
        lms = sk.metadata["landmarks"]
        sk = _offset_landmarks(sk, {n: world[sk.index(lms[n][0]), :3, :3].T @ v
                                    for n, v in slides.items()})
    res = target_residuals(sk, p, cam, targets)
    vals = np.array(list(res.values()))
    out = KeyframeFit(p, cam, sk, res, float(vals.mean()), float(vals.max()), win, factors,
                      costs, slides)
    if warn_px is not None:
        bad = {n: round(v, 1) for n, v in res.items() if v > warn_px}
        if bad:
            warnings.warn(f"fit_keyframe: {len(bad)} of {len(res)} landmarks are more than "
                          f"{warn_px:g} px from their clicks: {bad} (mean {out.mean_px:.1f} px). "
                          "Check the clicks (left/right legs swapped?), or fit proportions.",
                          FitWarning, stacklevel=2)
    return out
