"""The hierarchical skeleton: a tree of segments, each with its own frame.

A :class:`Segment` sits in its parent's frame by a rest translation (metres,
in the parent's frame) and a rest rotation (intrinsic Euler angles, radians,
in the skeleton's Euler sequence). Its local z axis is its longitudinal axis:
the segment runs from its joint (the local origin) to ``length * z``.

A :class:`Skeleton` is an immutable, validated tree of segments stored in
topological order (every parent before its children). Per-segment geometry is
also exposed as arrays (``parents``, ``rest_translations`` ...) for the
vectorised kinematics in :mod:`fauna_nb.model.kinematics`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _jsonsafe as js
from .rotations import DEFAULT_SEQUENCE, matrix_from_euler, validate_sequence

__all__ = ["BoneVolume", "Segment", "Skeleton"]

_VOLUME_SHAPES = ("ellipsoid", "capsule")
#: ``format`` and ``version`` of a skeleton's saved state (the JSON layout of
#: :mod:`fauna_nb.io.json_format`).
STATE_FORMAT = "fauna_nb.skeleton"
STATE_VERSION = 1


@dataclass(frozen=True)
class BoneVolume:
    """A simple solid that approximates the bone and flesh of one segment.

    The solid lies along the segment's long axis (local z), from
    ``start * length`` to ``end * length``.

    Parameters
    ----------
    shape : {"ellipsoid", "capsule"}
        Ellipsoid: centred between ``start`` and ``end``, semi-axes
        ``(radius_x, radius_y, half span)``. Capsule: a cylinder of radius
        ``max(radius_x, radius_y)`` with hemispherical caps on that span.
    radius_x, radius_y : float
        Radii across the long axis along local x and y, metres.
    start, end : float
        Span along the long axis as fractions of the segment length.
    """

    shape: str = "capsule"
    radius_x: float = 0.05
    radius_y: float = 0.05
    start: float = 0.0
    end: float = 1.0

    def __post_init__(self):
        if self.shape not in _VOLUME_SHAPES:
            raise ValueError(
                f"BoneVolume.shape must be one of {_VOLUME_SHAPES}, got {self.shape!r}"
            )
        if not (self.radius_x > 0 and self.radius_y > 0):
            raise ValueError(
                f"BoneVolume radii must be positive, got ({self.radius_x}, {self.radius_y})"
            )
        if not self.end >= self.start:
            raise ValueError(f"BoneVolume needs end >= start, got {self.start}..{self.end}")

    def scaled(self, across: float, along: float | None = None) -> BoneVolume:
        """Copy with radii multiplied by ``across`` (the span follows the length).

        ``along`` never had an effect (the span is a fraction of the length) and
        is deprecated.
        """
        if along is not None:
            import warnings

            warnings.warn("BoneVolume.scaled(along=...) has no effect and is deprecated: the "
                          "span is a fraction of the segment length", DeprecationWarning,
                          stacklevel=2)
        return dataclasses.replace(
            self, radius_x=self.radius_x * across, radius_y=self.radius_y * across
        )


@dataclass(frozen=True)
class Segment:
    """One rigid body segment.

    Parameters
    ----------
    name : str
        Unique name, e.g. ``"LF_fetlock"``.
    parent : str or None
        Name of the parent segment; ``None`` for the root.
    rest_translation : tuple of 3 float
        Position of this segment's joint in the parent's frame, metres.
    rest_rotation : tuple of 3 float
        Orientation of this segment's frame in the parent's frame, intrinsic
        Euler angles in radians (skeleton's sequence).
    length : float
        Length of the long axis (local +z), metres; 0 for point-like segments.
    group : str
        Anatomical group, e.g. ``"cervical"`` or ``"LF"``.
    volume : BoneVolume or None
        Solid used for drawing and occlusion.
    limits : fauna_nb.model.limits.JointLimits or None
        Allowed joint rotations; ``None`` means unlimited.
    """

    name: str
    parent: str | None
    rest_translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rest_rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length: float = 0.0
    group: str = ""
    volume: BoneVolume | None = None
    limits: object | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Segment name must be a non-empty string, got {self.name!r}")
        if self.parent is not None and not isinstance(self.parent, str):
            raise TypeError(f"Segment parent must be a name or None, got {self.parent!r}")
        for attr in ("rest_translation", "rest_rotation"):
            value = np.asarray(getattr(self, attr), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(
                    f"Segment {self.name!r}: {attr} must be 3 finite numbers, got "
                    f"{getattr(self, attr)!r}"
                )
            object.__setattr__(self, attr, tuple(float(v) for v in value))
        if not (np.isfinite(self.length) and self.length >= 0):
            raise ValueError(
                f"Segment {self.name!r}: length must be finite and >= 0, got {self.length!r}"
            )
        object.__setattr__(self, "length", float(self.length))


@dataclass(frozen=True)
class Skeleton:
    """An immutable tree of segments with one root.

    Parameters
    ----------
    segments : sequence of Segment
        Any order; stored in a stable topological order (parents first, and
        siblings in the order given).
    name : str
        Name of the model, e.g. ``"horse"``.
    euler_sequence : str
        Intrinsic Euler sequence of the rest and joint rotations.

    Raises
    ------
    ValueError
        Duplicate names, an unknown parent, no root or several roots, or a cycle.
    """

    segments: tuple[Segment, ...]
    name: str = "skeleton"
    euler_sequence: str = DEFAULT_SEQUENCE
    metadata: dict = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self):
        validate_sequence(self.euler_sequence)
        segs = tuple(self.segments)
        if not segs:
            raise ValueError("a Skeleton needs at least one segment")
        for s in segs:
            if not isinstance(s, Segment):
                raise TypeError(
                    f"Skeleton segments must be Segment objects, got {type(s).__name__}"
                )
        names = [s.name for s in segs]
        seen: set[str] = set()
        dups = sorted({n for n in names if n in seen or seen.add(n)})
        if dups:
            raise ValueError(f"segment names must be unique; repeated: {dups}")
        known = set(names)
        unknown = [
            (s.name, s.parent) for s in segs if s.parent is not None and s.parent not in known
        ]
        if unknown:
            raise ValueError(f"segments name parents that do not exist: {unknown}")
        roots = [s.name for s in segs if s.parent is None]
        if len(roots) != 1:
            raise ValueError(f"a Skeleton needs exactly one root (parent=None), got {roots}")
        children: dict[str, list[Segment]] = {n: [] for n in names}
        for s in segs:
            if s.parent is not None:
                children[s.parent].append(s)
        order: list[Segment] = []
        stack = [next(s for s in segs if s.parent is None)]
        while stack:  # depth-first keeps chains contiguous
            s = stack.pop()
            order.append(s)
            stack.extend(reversed(children[s.name]))
        if len(order) != len(segs):
            lost = sorted(known - {s.name for s in order})
            raise ValueError(f"segments not reachable from the root (a cycle?): {lost}")
        object.__setattr__(self, "segments", tuple(order))

    # ------------------------------------------------------------------ queries
    def __len__(self) -> int:
        return len(self.segments)

    def __iter__(self):
        return iter(self.segments)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __getitem__(self, key: str | int) -> Segment:
        return self.segments[self.index(key)]

    @cached_property
    def _index(self) -> dict[str, int]:
        return {s.name: i for i, s in enumerate(self.segments)}

    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return len(self.segments)

    @property
    def names(self) -> list[str]:
        """Segment names in topological order."""
        return [s.name for s in self.segments]

    @property
    def root(self) -> Segment:
        """The root segment (always index 0)."""
        return self.segments[0]

    def index(self, key: str | int) -> int:
        """Index of a segment given its name (or an index, checked)."""
        if isinstance(key, (int, np.integer)):
            if not 0 <= key < len(self.segments):
                raise IndexError(f"segment index {key} out of range 0..{len(self.segments) - 1}")
            return int(key)
        try:
            return self._index[key]
        except KeyError:
            raise KeyError(
                f"no segment named {key!r} in skeleton {self.name!r}; "
                f"names start {self.names[:5]}..."
            ) from None

    def indices(self, keys: Iterable[str | int]) -> np.ndarray:
        """Indices of several segments, as an int array."""
        return np.array([self.index(k) for k in keys], dtype=np.intp)

    def children(self, key: str | int) -> list[str]:
        """Names of the direct children of a segment."""
        i = self.index(key)
        return [self.segments[j].name for j in np.flatnonzero(self.parents == i)]

    def path_from_root(self, key: str | int) -> list[str]:
        """Names from the root down to (and including) the segment."""
        i = self.index(key)
        path = []
        while i >= 0:
            path.append(self.segments[i].name)
            i = int(self.parents[i])
        return path[::-1]

    def distal(self, key: str | int, include_self: bool = False) -> list[str]:
        """Names of all segments below a segment, in topological order."""
        i = self.index(key)
        mask = self.descendant_mask(i)
        if not include_self:
            mask[i] = False
        return [self.segments[j].name for j in np.flatnonzero(mask)]

    def descendant_mask(self, key: str | int) -> np.ndarray:
        """Boolean mask ``(n_segments,)``, True for the segment and everything below it."""
        i = self.index(key)
        mask = np.zeros(self.n_segments, dtype=bool)
        mask[i] = True
        for j in range(i + 1, self.n_segments):  # topological order: parents come first
            p = self.parents[j]
            if p >= 0 and mask[p]:
                mask[j] = True
        return mask

    def group(self, group: str) -> list[str]:
        """Names of the segments of an anatomical group."""
        return [s.name for s in self.segments if s.group == group]

    # ------------------------------------------------------------------ arrays
    def _segment_array(self, attr: str) -> np.ndarray:
        """Read-only float array of one field over the segments, ``(n_segments, ...)``."""
        a = np.array([getattr(s, attr) for s in self.segments], dtype=float)
        a.setflags(write=False)
        return a

    @cached_property
    def parents(self) -> np.ndarray:
        """Parent index per segment ``(n_segments,)``; -1 for the root."""
        p = np.array([-1 if s.parent is None else self._index[s.parent] for s in self.segments])
        p.setflags(write=False)
        return p

    @cached_property
    def depths(self) -> np.ndarray:
        """Depth of each segment in the tree ``(n_segments,)``; 0 for the root."""
        d = np.zeros(self.n_segments, dtype=np.intp)
        for j in range(1, self.n_segments):
            d[j] = d[self.parents[j]] + 1
        d.setflags(write=False)
        return d

    @cached_property
    def rest_translations(self) -> np.ndarray:
        """Rest translations ``(n_segments, 3)``, metres, in the parent frames."""
        return self._segment_array("rest_translation")

    @cached_property
    def rest_rotations(self) -> np.ndarray:
        """Rest Euler angles ``(n_segments, 3)``, radians."""
        return self._segment_array("rest_rotation")

    @cached_property
    def rest_matrices(self) -> np.ndarray:
        """Rest transforms of each segment in its parent's frame ``(n_segments, 4, 4)``."""
        m = np.tile(np.eye(4), (self.n_segments, 1, 1))
        m[:, :3, :3] = matrix_from_euler(self.rest_rotations, self.euler_sequence)
        m[:, :3, 3] = self.rest_translations
        m.setflags(write=False)
        return m

    @cached_property
    def lengths(self) -> np.ndarray:
        """Segment lengths ``(n_segments,)``, metres."""
        return self._segment_array("length")

    # ------------------------------------------------------------------ editing
    def replace_segments(self, segments: Sequence[Segment], **changes) -> Skeleton:
        """New skeleton with the given segments (and other fields changed)."""
        return dataclasses.replace(self, segments=tuple(segments), **changes)

    def with_segment(self, name: str, **changes) -> Skeleton:
        """New skeleton with one segment's fields changed, e.g. ``length=0.3``."""
        i = self.index(name)
        segs = list(self.segments)
        segs[i] = dataclasses.replace(segs[i], **changes)
        return self.replace_segments(segs)

    # ------------------------------------------------------------------ saving
    def to_state(self) -> tuple[dict, dict]:
        """The skeleton as a JSON-safe dict and (no) arrays: the save protocol.

        Returns
        -------
        meta : dict
            ``{"format": "fauna_nb.skeleton", "version": 1, "name", "euler_sequence",
            "metadata", "segments": [...]}`` (layout in :mod:`fauna_nb.io.json_format`;
            metadata tagged, joint limits by class).
        arrays : dict
            Empty: every number is in ``meta``, exactly (float ``repr``).

        Raises
        ------
        TypeError
            Metadata or joint limits that cannot be saved.
        """
        segments = []
        for s in self.segments:
            v = s.volume
            volume = None if v is None else {
                "shape": v.shape,
                "radius_x": float(v.radius_x),
                "radius_y": float(v.radius_y),
                "start": float(v.start),
                "end": float(v.end),
            }
            segments.append({
                "name": s.name,
                "parent": s.parent,
                "rest_translation": list(s.rest_translation),
                "rest_rotation": list(s.rest_rotation),
                "length": s.length,
                "group": s.group,
                "volume": volume,
                "limits": js.limits_to_dict(s.limits, s.name),
            })
        meta = {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "name": self.name,
            "euler_sequence": self.euler_sequence,
            "metadata": js.encode(self.metadata, "skeleton metadata"),
            "segments": segments,
        }
        return meta, {}

    @classmethod
    def from_state(cls, meta, arrays=None, *, limit_classes=None) -> Skeleton:
        """Inverse of :meth:`to_state` (its version is checked by whoever read the file).

        Parameters
        ----------
        meta : dict
            From :meth:`to_state` (or a ``fauna_nb.skeleton`` JSON document).
        arrays : dict, optional
            Unused (a skeleton keeps no arrays); taken for the protocol.
        limit_classes : mapping, optional
            Extra joint-limit classes by qualified or plain class name (for
            limits defined outside fauna_nb).

        Raises
        ------
        TypeError
            ``meta`` is not a dict.
        ValueError
            Another format, missing keys, wrong shapes, or an invalid skeleton
            (the model's own validation).
        """
        if not isinstance(meta, Mapping):
            raise TypeError(f"expected a dict for {STATE_FORMAT!r}, got {type(meta).__name__}")
        if meta.get("format") != STATE_FORMAT:
            raise ValueError(f"expected format {STATE_FORMAT!r}, got {meta.get('format')!r}")
        raw = js.require(meta, "segments", "skeleton")
        if not isinstance(raw, list) or not raw:
            raise ValueError("skeleton: 'segments' must be a non-empty list")
        segments = [_segment_from_state(k, sd, limit_classes) for k, sd in enumerate(raw)]
        metadata = js.decode(meta.get("metadata", {}))
        if not isinstance(metadata, dict):
            raise ValueError(
                f"skeleton: metadata must be an object, got {type(metadata).__name__}")
        name = meta.get("name", "skeleton")
        if not isinstance(name, str):
            raise ValueError(f"skeleton: name must be a string, got {name!r:.60}")
        return cls(
            tuple(segments),
            name=name,
            euler_sequence=str(js.require(meta, "euler_sequence", "skeleton")),
            metadata=metadata,
        )


def _segment_from_state(k: int, sd, limit_classes) -> Segment:
    """Segment ``k`` of a skeleton's saved state."""
    what = f"skeleton segment {k}"
    if not isinstance(sd, Mapping):
        raise ValueError(f"{what}: expected an object, got {type(sd).__name__}")
    name = js.require(sd, "name", what)
    what = f"skeleton segment {k} ({name!r})"
    vol = sd.get("volume")
    if vol is not None:
        if not isinstance(vol, Mapping):
            raise ValueError(f"{what}: volume must be null or an object")
        try:
            vol = BoneVolume(**vol)
        except TypeError as exc:
            raise ValueError(f"{what}: bad volume {vol!r} ({exc})") from None

    def vector(key):
        return tuple(js.float_array(js.require(sd, key, what), (3,), f"{what} {key}"))

    return Segment(
        name=name,
        parent=js.require(sd, "parent", what),
        rest_translation=vector("rest_translation"),
        rest_rotation=vector("rest_rotation"),
        length=js.scalar(js.require(sd, "length", what), f"{what} length"),
        group=js.string(sd.get("group", ""), f"{what} group"),
        volume=vol,
        limits=js.limits_from_dict(sd.get("limits"), name, limit_classes),
    )
