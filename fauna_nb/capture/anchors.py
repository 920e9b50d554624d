"""Anchoring contour vertices to skeleton segments.

In an anchor frame each contour vertex is attached to the nearest point of the
2D projection of a candidate segment's long axis (paper, section 5.1). The
vertex takes that axis point's depth (world Z), is unprojected to the world at
that depth, and is stored in the anchoring segment's local frame. In any later
frame, forward kinematics maps the local point back to the world; the distance
between its projection and the tracked vertex is what the pull minimises.

Background contours can be anchored to the *world* pseudo-segment (segment
index :data:`WORLD`): their local point is the world point itself, so their
image motion is the camera's (see :mod:`fauna_nb.capture.camera_motion`).

Candidate specs (one per vertex, or one for all) are strings:

* ``"all"``: every segment;
* ``"segment:NAME"``: one segment;
* ``"supersegment:NAME"``: the segments of a supersegment (a chain), looked
  up in the ``supersegments`` mapping passed to :func:`anchor_points`;
* ``"segments:A,B,C"``: an explicit list;
* ``"world"``: the world pseudo-segment.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.motion import Motion, Pose
from fauna_nb.model.skeleton import Skeleton

__all__ = ["WORLD", "Anchors", "anchor_points", "anchor_tracks", "candidate_mask", "pixel_array"]

#: Segment index of the world pseudo-segment (background anchors).
WORLD = -1


@dataclass(frozen=True, eq=False)
class Anchors:
    """Anchors of ``n`` contour vertices, as arrays.

    Parameters
    ----------
    segment : ndarray of int, shape (n,)
        Anchoring segment index per vertex; :data:`WORLD` (-1) for background
        vertices anchored to the world pseudo-segment.
    local : ndarray, shape (n, 3)
        Anchor point in the segment's local frame (world frame for
        :data:`WORLD`), metres.
    frame : ndarray of int, shape (n,)
        Anchor frame of each vertex.
    candidates : tuple of str, length n
        The candidate spec used for each vertex (see the module docstring);
        kept so a vertex can be re-anchored in another frame the same way.
    """

    segment: np.ndarray
    local: np.ndarray
    frame: np.ndarray
    candidates: tuple

    def __post_init__(self):
        seg = np.array(self.segment, dtype=np.int64).reshape(-1)
        n = seg.shape[0]
        loc = np.array(self.local, dtype=float)
        if loc.shape != (n, 3) or not np.all(np.isfinite(loc)):
            raise ValueError(f"Anchors.local must be finite with shape ({n}, 3), got {loc.shape}")
        frm = np.array(self.frame, dtype=np.int64).reshape(-1)
        if frm.shape != (n,):
            raise ValueError(f"Anchors.frame must have shape ({n},), got {frm.shape}")
        cand = tuple(str(c) for c in self.candidates)
        if len(cand) != n:
            raise ValueError(f"Anchors.candidates must have {n} entries, got {len(cand)}")
        if np.any(seg < WORLD):
            raise ValueError(f"Anchors.segment must be >= {WORLD}, got min {seg.min()}")
        for a in (seg, loc, frm):
            a.setflags(write=False)
        object.__setattr__(self, "segment", seg)
        object.__setattr__(self, "local", loc)
        object.__setattr__(self, "frame", frm)
        object.__setattr__(self, "candidates", cand)

    @property
    def n_points(self) -> int:
        """Number of anchored vertices."""
        return int(self.segment.shape[0])

    def __len__(self) -> int:
        return self.n_points

    @property
    def is_world(self) -> np.ndarray:
        """Mask ``(n,)`` of vertices anchored to the world pseudo-segment."""
        return self.segment == WORLD

    def concat(self, other: Anchors) -> Anchors:
        """Anchors of this set followed by ``other`` (for tracks concatenated on axis 1)."""
        return Anchors(
            np.concatenate([self.segment, other.segment]),
            np.concatenate([self.local, other.local]),
            np.concatenate([self.frame, other.frame]),
            self.candidates + other.candidates,
        )

    def replace(self, mask, other: Anchors) -> Anchors:
        """Copy where the vertices selected by ``mask`` take their anchors from ``other``.

        ``other`` must have the same number of vertices (e.g. the result of
        re-anchoring all vertices in another frame).
        """
        m = np.asarray(mask, dtype=bool)
        if m.shape != (self.n_points,) or other.n_points != self.n_points:
            raise ValueError(
                f"mask and other must cover {self.n_points} vertices, got {m.shape} and "
                f"{other.n_points}"
            )
        return Anchors(
            np.where(m, other.segment, self.segment),
            np.where(m[:, None], other.local, self.local),
            np.where(m, other.frame, self.frame),
            tuple(
                o if k else s
                for s, o, k in zip(self.candidates, other.candidates, m, strict=True)
            ),
        )

    def world_points(self, world: np.ndarray) -> np.ndarray:
        """World positions of the anchors given FK transforms.

        Parameters
        ----------
        world : ndarray, shape (..., n_segments, 4, 4)
            Output of :func:`fauna_nb.model.forward_kinematics`.

        Returns
        -------
        ndarray, shape (..., n, 3)
        """
        seg = np.where(self.is_world, 0, self.segment)
        m = world[..., seg, :, :]
        p = np.einsum("...nij,nj->...ni", m[..., :3, :3], self.local) + m[..., :3, 3]
        return np.where(self.is_world[:, None], self.local, p)

    # ------------------------------------------------------------ persistence
    def to_state(self) -> tuple[dict, dict]:
        """JSON-safe metadata and a dict of numpy arrays (exact round trip)."""
        meta = {"kind": "Anchors", "version": 1, "candidates": list(self.candidates)}
        arrays = {
            "segment": self.segment.copy(),
            "local": self.local.copy(),
            "frame": self.frame.copy(),
        }
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: Mapping) -> Anchors:
        """Inverse of :meth:`to_state`."""
        if not isinstance(meta, dict) or meta.get("kind") != "Anchors":
            raise ValueError(f"expected Anchors state metadata, got {meta!r}")
        return cls(arrays["segment"], arrays["local"], arrays["frame"], tuple(meta["candidates"]))

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Anchors)
            and np.array_equal(self.segment, other.segment)
            and np.array_equal(self.local, other.local)
            and np.array_equal(self.frame, other.frame)
            and self.candidates == other.candidates
        )


def candidate_mask(
    skeleton: Skeleton, spec: str, supersegments: Mapping[str, Sequence[str]] | None = None
) -> np.ndarray:
    """Boolean mask ``(n_segments,)`` of the segments a candidate spec allows.

    ``"world"`` gives an all-False mask.
    """
    n = skeleton.n_segments
    if not isinstance(spec, str):
        raise TypeError(f"candidate spec must be a string, got {type(spec).__name__}")
    if spec == "all":
        return np.ones(n, dtype=bool)
    if spec == "world":
        return np.zeros(n, dtype=bool)
    kind, _, rest = spec.partition(":")
    mask = np.zeros(n, dtype=bool)
    if kind == "segment" and rest:
        mask[skeleton.index(rest)] = True
    elif kind == "segments" and rest:
        mask[skeleton.indices([s.strip() for s in rest.split(",")])] = True
    elif kind == "supersegment" and rest:
        if supersegments is None or rest not in supersegments:
            known = sorted(supersegments) if supersegments else []
            raise KeyError(f"no supersegment named {rest!r}; known: {known}")
        members = supersegments[rest]
        names = getattr(members, "segments", members)
        mask[skeleton.indices(names)] = True
    else:
        raise ValueError(
            "candidate spec must be 'all', 'world', 'segment:NAME', 'segments:A,B' or "
            f"'supersegment:NAME', got {spec!r}"
        )
    return mask


_SHAPES = {2: "(n, 2)", 3: "(n_frames, n_points, 2)"}


def pixel_array(points, ndim: int = 2, name: str = "points") -> np.ndarray:
    """``points`` as a float array of 2D image points, pixels.

    Parameters
    ----------
    points : array_like, shape (n, 2) or (n_frames, n_points, 2)
    ndim : {2, 3}
        Dimensions expected.
    name : str
        What the error message calls the array.

    Raises
    ------
    ValueError
        When the array does not have ``ndim`` dimensions with a last one of 2.
    """
    arr = np.asarray(points, dtype=float)
    if arr.ndim != ndim or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape {_SHAPES.get(ndim, ndim)} in pixels, "
                         f"got {arr.shape}")
    return arr


def _pose_arrays(skeleton: Skeleton, pose) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(pose, Pose):
        return pose.rotations, pose.root_translation
    if isinstance(pose, tuple) and len(pose) == 2:
        return np.asarray(pose[0], dtype=float), np.asarray(pose[1], dtype=float)
    raise TypeError(f"pose must be a Pose or (rotations, root_translation), got {type(pose)}")


def anchor_points(
    skeleton: Skeleton,
    pose,
    points,
    camera,
    *,
    candidates: str | Sequence[str] = "all",
    supersegments: Mapping[str, Sequence[str]] | None = None,
    frame: int = 0,
) -> Anchors:
    """Anchor 2D vertices to the nearest projected segment axis in one frame.

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose or (rotations, root_translation)
        The model's pose in the anchor frame (aligned with the image).
    points : array_like, shape (n, 2)
        Contour vertices in pixels. NaN rows are anchored to the root at its
        origin and should be ignored (they are absent).
    camera : Camera
        Maps world to pixels (:mod:`fauna_nb.capture.camera`).
    candidates : str or sequence of str
        One candidate spec for all vertices or one per vertex.
    supersegments : mapping, optional
        Name -> segment names (or objects with a ``segments`` attribute), for
        ``"supersegment:NAME"`` specs.
    frame : int
        The anchor frame index recorded in the result.

    Returns
    -------
    Anchors
    """
    pts = pixel_array(points)
    n = pts.shape[0]
    if isinstance(candidates, str):
        specs = (candidates,) * n
    else:
        specs = tuple(candidates)
        if len(specs) != n:
            raise ValueError(f"need one candidate spec per vertex ({n}), got {len(specs)}")
    rot, trans = _pose_arrays(skeleton, pose)
    world = forward_kinematics(skeleton, (rot, trans))
    start = world[:, :3, 3]
    end = start + world[:, :3, 2] * skeleton.lengths[:, None]
    s2 = camera.project(start)
    e2 = camera.project(end)
    d2 = e2 - s2
    len2 = np.einsum("ij,ij->i", d2, d2)

    seg = np.zeros(n, dtype=np.int64)
    local = np.zeros((n, 3))
    masks: dict[str, np.ndarray] = {}
    for j in range(n):
        spec = specs[j]
        if spec not in masks:
            masks[spec] = candidate_mask(skeleton, spec, supersegments)
        if not np.all(np.isfinite(pts[j])):
            seg[j] = WORLD if spec == "world" else 0
            continue
        if spec == "world":
            seg[j] = WORLD
            local[j] = camera.unproject(pts[j], 0.0)
            continue
        cand = np.flatnonzero(masks[spec])
        if cand.size == 0:
            raise ValueError(f"candidate spec {spec!r} selects no segment")
        rel = pts[j] - s2[cand]
        t = np.einsum("ij,ij->i", rel, d2[cand]) / np.where(len2[cand] > 0, len2[cand], 1.0)
        t = np.clip(np.where(len2[cand] > 0, t, 0.0), 0.0, 1.0)
        near2 = s2[cand] + t[:, None] * d2[cand]
        dist = np.linalg.norm(pts[j] - near2, axis=1)
        k = int(np.argmin(dist))
        i = int(cand[k])
        near3 = start[i] + t[k] * (end[i] - start[i])
        w = camera.unproject(pts[j], near3[2])
        seg[j] = i
        local[j] = world[i, :3, :3].T @ (w - start[i])
    return Anchors(seg, local, np.full(n, frame, dtype=np.int64), specs)


def anchor_tracks(
    skeleton: Skeleton,
    motion: Motion,
    tracks,
    camera,
    *,
    anchor_frame=0,
    candidates: str | Sequence[str] = "all",
    supersegments: Mapping[str, Sequence[str]] | None = None,
) -> Anchors:
    """Anchor every vertex of a track array in its anchor frame.

    Parameters
    ----------
    skeleton : Skeleton
    motion : Motion
        Model state per frame (its poses in the anchor frames are used).
    tracks : array_like, shape (n_frames, n, 2)
        Contour vertices per frame in pixels, NaN where absent.
    camera : Camera
    anchor_frame : int or array_like of int, shape (n,)
        One anchor frame for all vertices or one per vertex.
    candidates, supersegments
        As in :func:`anchor_points`.

    Returns
    -------
    Anchors
    """
    tr = pixel_array(tracks, 3, "tracks")
    n_frames, n, _ = tr.shape
    frames = np.broadcast_to(np.asarray(anchor_frame, dtype=np.int64), (n,))
    if np.any(frames < 0) or np.any(frames >= min(n_frames, motion.n_frames)):
        raise ValueError(
            f"anchor frames must lie in 0..{min(n_frames, motion.n_frames) - 1}, "
            f"got {np.unique(frames)}"
        )
    specs = (candidates,) * n if isinstance(candidates, str) else tuple(candidates)
    if len(specs) != n:
        raise ValueError(f"need one candidate spec per vertex ({n}), got {len(specs)}")
    seg = np.zeros(n, dtype=np.int64)
    local = np.zeros((n, 3))
    for f in np.unique(frames):
        sel = np.flatnonzero(frames == f)
        a = anchor_points(
            skeleton,
            motion.pose(int(f)),
            tr[f, sel],
            camera,
            candidates=[specs[j] for j in sel],
            supersegments=supersegments,
            frame=int(f),
        )
        seg[sel] = a.segment
        local[sel] = a.local
    return Anchors(seg, local, frames.copy(), specs)
