"""Settings of the pull, and their resolution into per-segment arrays.

Per segment the user chooses which adjustments are allowed and which
vertices influence it (paper, section 5.2):

Adjustments (any combination):

* ``"plane"``: rotation about the image-plane normal (virtual torque);
* ``"x"``, ``"y"``, ``"z"``: rotation of the first, second or third Euler
  angle of the joint (the local X, Y, Z axes for the default ``"XYZ"``
  sequence) by virtual torque; angles not adjusted keep their key-frame value;
* ``"out"``: out-of-image-plane rotation about the axis perpendicular to the
  segment's long axis and the image normal (closed form);
* ``"translate"`` (root only): root translation parallel to the image plane.

Influence modes: ``1`` only vertices anchored to the segment (and vertices
anchored exactly at a child's joint, which move rigidly with the segment),
``2`` vertices anchored to the segment's supersegment (at or below the
segment), ``3`` all vertices anchored at or below the segment. ``0`` (the
default, "auto") picks 1 when the segment has own vertices off its joint and
3 otherwise (e.g. only the hoof of a leg has a contour). Mode 1 converges in
a few sweeps when every segment has its own vertices; mode 3 couples each
segment to all distal errors (weighted by squared distance, the far ones
dominate) and converges slowly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fauna_nb.model.skeleton import Skeleton

__all__ = [
    "ADJUST_FLAGS",
    "PullSettings",
    "ResolvedSettings",
    "resolve_settings",
    "segment_chains",
]

#: bit of each adjustment in the per-segment mask
ADJUST_FLAGS = {"plane": 1, "x": 2, "y": 4, "z": 8, "out": 16, "translate": 32}
_WARM = ("keyframe", "previous", "delta", "predict")
_METHODS = ("torque", "lsq")


def _flags(value, what: str) -> int:
    if isinstance(value, str):
        value = (value,)
    bits = 0
    for v in value:
        if v not in ADJUST_FLAGS:
            raise ValueError(
                f"{what}: unknown adjustment {v!r}; choose from {sorted(ADJUST_FLAGS)}"
            )
        bits |= ADJUST_FLAGS[v]
    return bits


@dataclass(frozen=True, kw_only=True)
class PullSettings:
    """Keyword-only settings of :func:`fauna_nb.capture.pull`.

    Parameters
    ----------
    adjust : tuple of str
        Default allowed adjustments of every segment (see module docstring).
    root_adjust : tuple of str
        Allowed adjustments of the root segment.
    segment_adjust : mapping name -> tuple of str
        Per-segment overrides of ``adjust``; an empty tuple freezes a segment.
    influence : {0, 1, 2, 3}
        Default influence mode (0 = auto, see the module docstring).
    segment_influence : mapping name -> int
        Per-segment overrides of ``influence``.
    translate_influence : {1, 2, 3} (0 is read as 1)
        Vertices of the root translation: those anchored to the root (and at
        its children's joints; default), to the root's supersegment, or all.
        Falls back to the next wider choice when one has no vertex. Proximal
        vertices converge faster: distal ones mix in the limbs' rotation errors.
    n_iterations : int
        Torque pull: sweeps (root, then proximal to distal), at most.
    tolerance : float
        Stop when the mean residual changes less than this, pixels.
    max_step : float
        Largest rotation of one adjustment, radians.
    relaxation : float
        Torque pull: every adjustment is multiplied by this factor
        (successive over-relaxation; 1 is the paper's pull, values up to
        about 1.5 converge faster on coupled chains).
    lsq_iterations : int
        Optimisation pull: Levenberg-Marquardt iterations, at most.
    lsq_tolerance : float
        Optimisation pull: stop when an iteration lowers the cost by less than
        this fraction.
    damping : float
        Initial Levenberg-Marquardt damping (relative to the diagonal).
    smoothness : float
        Weight of ``(theta - theta_previous_frame)`` residuals, pixels per radian.
    prior : float
        Weight of ``(theta - theta_keyframe)`` residuals, pixels per radian
        (keeps unobservable angles, e.g. axial twist, at their key values).
    translate_z : bool
        Optimisation pull: also solve the root's depth (only useful with a
        perspective camera).
    enforce_limits : bool
        Clip joint rotations to the segments' limits after every adjustment.
    warm_start : {"keyframe", "previous", "delta"}
        Initial pose of each pulled frame: the key-frame interpolation
        (default; errors cannot accumulate from frame to frame), the
        neighbouring pulled frame (use it when there are no key frames besides
        the anchor frame, e.g. the command line), or the interpolation plus the
        neighbour's correction.
    occlusion : bool
        Detect hidden anchors with the bone volumes; hidden vertices do not pull.
    occlusion_exclude : {"self", "adjacent"}
        Volumes that cannot hide a vertex: its own segment's, or also its
        parent's and children's (which overlap at the joints).
    velocity_gain : float
        ``warm_start="predict"``: fraction of the previous frames' pose velocity
        added to the prediction.
    out_of_plane_weight, in_plane_weight : float
        Optimisation pull: temporal regulariser toward the prediction, pixels per
        radian of world rotation out of / in the image plane (for a subject 400 px
        in size; scaled with it).
    rescue_residual : float
        Torque pull: a frame ending above this mean residual (px) plus its noise level
        (see ``noise_floor``) is also solved by the optimisation pull from the
        prediction; the better one is kept.
    polish : bool
        Torque pull: finish every frame with the optimisation pull from the sweeps'
        end point, so that the result is the regularised optimum (converged to
        ``lsq_tolerance``) rather than wherever the sweeps stopped: a tiny change
        of the input then gives a tiny change of the output.
    branches : bool
        Depth-branch disambiguation after each frame's solve
        (:mod:`fauna_nb.capture.branches`): bones whose depth has the sign opposite
        to the constant-velocity prediction from the two previous pulled frames are
        mirrored and the frame re-solved; kept when it fits as well and is more
        continuous. Needs a previous pulled frame.
    branch_min_depth : float
        Bones whose depth, or predicted depth, is smaller than this many pixels (at the
        camera's scale) are not tested: their branches nearly coincide, and with noisy
        keypoints the sign of a shallow bone's depth is noise.
    noise_floor : float
        Keypoint noise level below which the keypoints count as exact, pixels. The noise
        level ``s`` of a frame is the median, over the pulled frames within
        ``noise_window`` frames of it, of each frame's root-mean-square residual; the
        noise-aware decisions below use ``max(0, s - noise_floor)`` (0 on exact 2D, so
        the behaviour there is that of the settings without them; continuous in ``s``).
    noise_window : int
        Half-width of the window of the noise level, frames.
    noise_weight : float
        Optimisation pull: added to ``out_of_plane_weight`` per
        pixel of noise level (pixels per radian per pixel): noisier keypoints lean more
        on the prediction.
    branch_noise_depth : float
        Branch test: a bone of image length ``L`` px is tested only when its depth and
        predicted depth exceed ``branch_noise_depth * sqrt(L * s)`` px too (the depth of
        a bone near the image plane is known to about ``sqrt(2 L sigma)`` from noisy
        keypoints), and the mirrored branch must fit within ``residual slack`` that
        shrinks with the noise level (a re-solve that fits worse than the noise explains
        is another pose, not the mirror image).
    smooth_passes : int
        Two-sided refinement after the sequential pull: this many sweeps (alternating
        forward and backward) that re-solve every pulled frame by the optimisation pull
        with a regulariser toward the mean pose of its two neighbours, of weight
        ``smooth_weight * s`` (px per radian, for a subject 400 px in size), added to
        the frame's own temporal regulariser. Frames with ``s = 0`` are not re-solved
        (nothing changes on exact 2D).
    smooth_weight : float
        Weight of the two-sided regulariser per pixel of noise level.
    noise_tolerance : float
        Torque pull: ``tolerance`` plus this fraction of the noise level (px): with noisy
        keypoints the sweeps stop once the residual changes by a small part of the noise
        (with ``polish`` the optimisation pull then converges the end point).
    """

    adjust: tuple = ("plane", "out")
    root_adjust: tuple = ("translate", "plane", "out")
    segment_adjust: Mapping = field(default_factory=dict)
    influence: int = 0
    segment_influence: Mapping = field(default_factory=dict)
    translate_influence: int = 1
    lsq_tolerance: float = 1e-7
    n_iterations: int = 30
    tolerance: float = 1e-4
    max_step: float = 0.5
    relaxation: float = 1.0
    lsq_iterations: int = 15
    damping: float = 1e-3
    smoothness: float = 0.0
    prior: float = 0.1
    translate_z: bool = False
    enforce_limits: bool = True
    warm_start: str = "keyframe"
    occlusion: bool = False
    occlusion_exclude: str = "self"
    velocity_gain: float = 1.0
    out_of_plane_weight: float = 0.0
    in_plane_weight: float = 0.0
    rescue_residual: float = float("inf")
    polish: bool = False
    branches: bool = False
    branch_min_depth: float = 3.0
    # noise-aware decisions (off at 0); the noise level is measured above the floor
    noise_floor: float = 0.02
    noise_window: int = 7
    noise_weight: float = 0.0
    branch_noise_depth: float = 0.0
    noise_tolerance: float = 0.0
    # two-sided refinement (off at 0 passes)
    smooth_passes: int = 0
    smooth_weight: float = 0.0

    def __post_init__(self):
        _flags(self.adjust, "adjust")
        _flags(self.root_adjust, "root_adjust")
        for name, v in dict(self.segment_adjust).items():
            _flags(v, f"segment_adjust[{name!r}]")
        modes = [("influence", self.influence), ("translate_influence", self.translate_influence)]
        for name, v in modes + list(dict(self.segment_influence).items()):
            if v not in (0, 1, 2, 3):
                raise ValueError(f"{name}: influence mode must be 0, 1, 2 or 3, got {v!r}")
        if int(self.n_iterations) < 1 or int(self.lsq_iterations) < 1:
            raise ValueError("n_iterations and lsq_iterations must be >= 1")
        if not (np.isfinite(self.relaxation) and 0 < self.relaxation < 2):
            raise ValueError(f"relaxation must lie in (0, 2), got {self.relaxation!r}")
        for name in ("tolerance", "max_step", "damping", "smoothness", "prior", "lsq_tolerance",
                     "velocity_gain", "out_of_plane_weight", "in_plane_weight",
                     "branch_min_depth", "noise_floor", "noise_weight", "branch_noise_depth",
                     "smooth_weight", "noise_tolerance"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if int(self.noise_window) < 0 or int(self.smooth_passes) < 0:
            raise ValueError("noise_window and smooth_passes must be >= 0")
        if self.warm_start not in _WARM:
            raise ValueError(f"warm_start must be one of {_WARM}, got {self.warm_start!r}")
        if self.occlusion_exclude not in ("self", "adjacent"):
            raise ValueError(
                f"occlusion_exclude must be 'self' or 'adjacent', got {self.occlusion_exclude!r}"
            )
        object.__setattr__(self, "adjust", tuple(_as_tuple(self.adjust)))
        object.__setattr__(self, "root_adjust", tuple(_as_tuple(self.root_adjust)))
        object.__setattr__(
            self,
            "segment_adjust",
            {str(k): tuple(_as_tuple(v)) for k, v in dict(self.segment_adjust).items()},
        )
        object.__setattr__(
            self,
            "segment_influence",
            {str(k): int(v) for k, v in dict(self.segment_influence).items()},
        )

    def replace(self, **changes) -> PullSettings:
        """Copy with some settings changed."""
        d = self.to_state()[0]
        d.pop("kind")
        d.pop("version")
        d.update(changes)
        return PullSettings(**d)

    def to_state(self) -> tuple[dict, dict]:
        """JSON-safe metadata and a (empty) dict of arrays; exact round trip."""
        meta = {
            "kind": "PullSettings",
            "version": 1,
            "adjust": list(self.adjust),
            "root_adjust": list(self.root_adjust),
            "segment_adjust": {k: list(v) for k, v in self.segment_adjust.items()},
            "influence": int(self.influence),
            "segment_influence": dict(self.segment_influence),
            "translate_influence": int(self.translate_influence),
            "n_iterations": int(self.n_iterations),
            "tolerance": float(self.tolerance),
            "max_step": float(self.max_step),
            "relaxation": float(self.relaxation),
            "lsq_iterations": int(self.lsq_iterations),
            "lsq_tolerance": float(self.lsq_tolerance),
            "damping": float(self.damping),
            "smoothness": float(self.smoothness),
            "prior": float(self.prior),
            "translate_z": bool(self.translate_z),
            "enforce_limits": bool(self.enforce_limits),
            "warm_start": self.warm_start,
            "occlusion": bool(self.occlusion),
            "occlusion_exclude": self.occlusion_exclude,
            "velocity_gain": float(self.velocity_gain),
            "out_of_plane_weight": float(self.out_of_plane_weight),
            "in_plane_weight": float(self.in_plane_weight),
            "rescue_residual": float(self.rescue_residual),
            "polish": bool(self.polish),
            "branches": bool(self.branches),
            "branch_min_depth": float(self.branch_min_depth),
            "noise_floor": float(self.noise_floor),
            "noise_window": int(self.noise_window),
            "noise_weight": float(self.noise_weight),
            "branch_noise_depth": float(self.branch_noise_depth),
            "smooth_passes": int(self.smooth_passes),
            "smooth_weight": float(self.smooth_weight),
            "noise_tolerance": float(self.noise_tolerance),
        }
        return meta, {}

    @classmethod
    def from_state(cls, meta: dict, arrays: Mapping | None = None) -> PullSettings:
        """Inverse of :meth:`to_state`."""
        if not isinstance(meta, dict) or meta.get("kind") != "PullSettings":
            raise ValueError(f"expected PullSettings state metadata, got {meta!r}")
        d = {k: v for k, v in meta.items() if k not in ("kind", "version")}
        for k in ("adjust", "root_adjust"):
            d[k] = tuple(d[k])
        d["segment_adjust"] = {k: tuple(v) for k, v in d["segment_adjust"].items()}
        return cls(**d)


def _as_tuple(v) -> tuple:
    return (v,) if isinstance(v, str) else tuple(v)


def segment_chains(skeleton: Skeleton) -> np.ndarray:
    """Default supersegments: maximal non-branching chains.

    A chain starts at the root or at a child of a branching segment and
    continues while a segment has exactly one child.

    Returns
    -------
    ndarray of int, shape (n_segments,)
        Chain id of every segment.
    """
    n = skeleton.n_segments
    parents = skeleton.parents
    n_children = np.bincount(parents[parents >= 0], minlength=n)
    chain = np.empty(n, dtype=np.int64)
    next_id = 0
    for i in range(n):
        p = parents[i]
        if p < 0 or n_children[p] != 1:
            chain[i] = next_id
            next_id += 1
        else:
            chain[i] = chain[p]
    return chain


@dataclass(frozen=True)
class ResolvedSettings:
    """Per-segment arrays for the pull kernels.

    Attributes
    ----------
    adjust : ndarray of int64, shape (n_segments,)
        Bit mask of allowed adjustments (:data:`ADJUST_FLAGS`).
    influence : ndarray of int64, shape (n_segments,)
    chain : ndarray of int64, shape (n_segments,)
        Supersegment id per segment.
    lower, upper : ndarray, shape (n_segments, 3)
        Box limits of the joint Euler angles, radians (+-inf when free).
    """

    adjust: np.ndarray
    influence: np.ndarray
    chain: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    translate_influence: int = 1
    lsq_tolerance: float = 1e-7


def _box_limits(limits, seq: str) -> tuple[np.ndarray, np.ndarray] | None:
    """Box limits from a limits object, duck-typed; None when it has none."""
    if limits is None:
        return None
    rng = getattr(limits, "range", None)
    if rng is not None and hasattr(rng, "min") and hasattr(rng, "max"):
        return np.asarray(rng.min, dtype=float), np.asarray(rng.max, dtype=float)
    for lo_name, hi_name in (("lower", "upper"), ("min", "max"), ("low", "high")):
        lo = getattr(limits, lo_name, None)
        hi = getattr(limits, hi_name, None)
        if lo is not None and hi is not None and not callable(lo):
            lo = np.asarray(lo, dtype=float).reshape(-1)
            hi = np.asarray(hi, dtype=float).reshape(-1)
            if lo.shape == (3,) and hi.shape == (3,):
                return lo, hi
    return None


def resolve_settings(
    skeleton: Skeleton,
    settings: PullSettings,
    *,
    supersegments: Mapping[str, Sequence[str]] | Sequence | None = None,
) -> ResolvedSettings:
    """Per-segment arrays of a :class:`PullSettings` for one skeleton.

    Parameters
    ----------
    skeleton : Skeleton
    settings : PullSettings
    supersegments : mapping name -> segment names, or sequence of objects with
        ``segments``, optional
        Supersegments for influence mode 2; default :func:`segment_chains`.
    """
    n = skeleton.n_segments
    adjust = np.full(n, _flags(settings.adjust, "adjust"), dtype=np.int64)
    adjust &= ~ADJUST_FLAGS["translate"]
    adjust[0] = _flags(settings.root_adjust, "root_adjust")
    for name, v in settings.segment_adjust.items():
        i = skeleton.index(name)
        adjust[i] = _flags(v, f"segment_adjust[{name!r}]")
        if i != 0:
            adjust[i] &= ~ADJUST_FLAGS["translate"]
    influence = np.full(n, settings.influence, dtype=np.int64)
    for name, v in settings.segment_influence.items():
        influence[skeleton.index(name)] = v
    if supersegments is None:
        chain = segment_chains(skeleton)
    else:
        chain = np.arange(n, dtype=np.int64) + n  # segments outside any supersegment: alone
        items = supersegments.items() if isinstance(supersegments, Mapping) else [
            (getattr(s, "name", str(k)), s) for k, s in enumerate(supersegments)
        ]
        for k, (_, members) in enumerate(items):
            names = getattr(members, "segments", members)
            chain[skeleton.indices(names)] = k
    lower = np.full((n, 3), -np.inf)
    upper = np.full((n, 3), np.inf)
    if settings.enforce_limits:
        for i, s in enumerate(skeleton.segments):
            box = _box_limits(s.limits, skeleton.euler_sequence)
            if box is not None:
                lower[i], upper[i] = box
    return ResolvedSettings(adjust, influence, chain, lower, upper,
                            int(settings.translate_influence or 1))
