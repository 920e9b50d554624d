"""Poses and motions: the animated state of a skeleton.

The state of one frame is a joint rotation per segment (intrinsic Euler
angles in the skeleton's sequence, radians, applied after the rest rotation,
so all zeros is the rest posture) plus a root translation (metres, world
frame, added to the root's rest translation). The root segment's rotation is
the whole body's orientation.

A :class:`Motion` stores many frames as arrays, never as lists of objects:
``rotations`` ``(n_frames, n_segments, 3)`` and ``root_translation``
``(n_frames, 3)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Motion", "Pose"]


def _as_float_array(value, shape: tuple, what: str) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {a.shape}")
    return a


@dataclass(frozen=True, eq=False)
class Pose:
    """The state of a skeleton in one frame.

    Parameters
    ----------
    rotations : array_like, shape (n_segments, 3)
        Joint rotations, radians, skeleton's Euler sequence. Row 0 (the root)
        is the body's orientation.
    root_translation : array_like, shape (3,)
        Root translation, metres, world frame.
    """

    rotations: np.ndarray
    root_translation: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        r = np.array(self.rotations, dtype=float)
        if r.ndim != 2 or r.shape[1] != 3:
            raise ValueError(f"Pose rotations must have shape (n_segments, 3), got {r.shape}")
        object.__setattr__(self, "rotations", r)
        object.__setattr__(
            self,
            "root_translation",
            _as_float_array(self.root_translation, (3,), "root_translation"),
        )

    @classmethod
    def rest(cls, skeleton) -> Pose:
        """The rest posture of ``skeleton`` (all joint rotations zero)."""
        return cls(np.zeros((skeleton.n_segments, 3)), np.zeros(3))

    @property
    def n_segments(self) -> int:
        """Number of segments (rows of ``rotations``)."""
        return self.rotations.shape[0]

    def copy(self) -> Pose:
        """A deep copy (new arrays)."""
        return Pose(self.rotations.copy(), self.root_translation.copy())

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Pose)
            and np.array_equal(self.rotations, other.rotations)
            and np.array_equal(self.root_translation, other.root_translation)
        )


@dataclass(frozen=True, eq=False)
class Motion:
    """Many frames of skeleton state.

    Parameters
    ----------
    rotations : array_like, shape (n_frames, n_segments, 3)
        Joint rotations, radians.
    root_translation : array_like, shape (n_frames, 3)
        Root translations, metres.
    fps : float
        Frames per second (> 0).
    """

    rotations: np.ndarray
    root_translation: np.ndarray
    fps: float = 30.0

    def __post_init__(self):
        r = np.array(self.rotations, dtype=float)
        if r.ndim != 3 or r.shape[2] != 3:
            raise ValueError(
                f"Motion rotations must have shape (n_frames, n_segments, 3), got {r.shape}"
            )
        t = _as_float_array(self.root_translation, (r.shape[0], 3), "Motion root_translation")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"Motion fps must be a positive number, got {self.fps!r}")
        object.__setattr__(self, "rotations", r)
        object.__setattr__(self, "root_translation", t)
        object.__setattr__(self, "fps", float(self.fps))

    @classmethod
    def from_poses(cls, poses, fps: float = 30.0) -> Motion:
        """Stack a sequence of :class:`Pose` into a motion."""
        poses = list(poses)
        if not poses:
            raise ValueError("Motion.from_poses needs at least one pose")
        return cls(
            np.stack([p.rotations for p in poses]),
            np.stack([p.root_translation for p in poses]),
            fps,
        )

    @classmethod
    def rest(cls, skeleton, n_frames: int, fps: float = 30.0) -> Motion:
        """``n_frames`` frames of the rest posture."""
        if n_frames < 1:
            raise ValueError(f"n_frames must be >= 1, got {n_frames}")
        return cls(np.zeros((n_frames, skeleton.n_segments, 3)), np.zeros((n_frames, 3)), fps)

    def to_state(self) -> tuple[dict, dict]:
        """JSON-safe metadata and arrays (the project file's motion part).

        Returns
        -------
        meta : dict
            ``{"kind": "Motion", "version": 1, "fps": float}``
        arrays : dict
            ``rotations`` ``(n_frames, n_segments, 3)`` rad and ``root_translation``
            ``(n_frames, 3)`` m.
        """
        return ({"kind": "Motion", "version": 1, "fps": self.fps},
                {"rotations": self.rotations, "root_translation": self.root_translation})

    @classmethod
    def from_state(cls, meta: dict, arrays) -> Motion:
        """Inverse of :meth:`to_state` (versions are checked by the project file)."""
        return cls(arrays["rotations"], arrays["root_translation"], meta["fps"])

    @property
    def n_frames(self) -> int:
        """Number of frames (axis 0 of ``rotations``)."""
        return self.rotations.shape[0]

    @property
    def n_segments(self) -> int:
        """Number of segments (axis 1 of ``rotations``)."""
        return self.rotations.shape[1]

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds ``(n_frames,)``."""
        return np.arange(self.n_frames) / self.fps

    def __len__(self) -> int:
        return self.n_frames

    def pose(self, frame: int) -> Pose:
        """The pose of one frame (a copy)."""
        if not -self.n_frames <= frame < self.n_frames:
            raise IndexError(f"frame {frame} out of range for a motion of {self.n_frames} frames")
        return Pose(self.rotations[frame].copy(), self.root_translation[frame].copy())

    def with_pose(self, frame: int, pose: Pose) -> Motion:
        """New motion with one frame replaced."""
        if pose.n_segments != self.n_segments:
            raise ValueError(
                f"pose has {pose.n_segments} segments, the motion has {self.n_segments}"
            )
        r = self.rotations.copy()
        t = self.root_translation.copy()
        r[frame] = pose.rotations
        t[frame] = pose.root_translation
        return Motion(r, t, self.fps)

    def slice(self, start: int | None = None, stop: int | None = None) -> Motion:
        """Frames ``start:stop`` as a new motion."""
        s = slice(start, stop)
        return Motion(self.rotations[s].copy(), self.root_translation[s].copy(), self.fps)

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Motion)
            and self.fps == other.fps
            and np.array_equal(self.rotations, other.rotations)
            and np.array_equal(self.root_translation, other.root_translation)
        )
