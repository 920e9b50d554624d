"""A humanoid compatible with the CMU motion-capture hierarchy.

:func:`human` builds the 31-joint hierarchy of the CMU Graphics Lab BVH
conversions (root ``Hips``; ``LHipJoint``, ``LeftUpLeg``, ``LeftLeg``,
``LeftFoot``, ``LeftToeBase``; ``LowerBack``, ``Spine``, ``Spine1``, ``Neck``,
``Neck1``, ``Head``; ``LeftShoulder``, ``LeftArm``, ``LeftForeArm``,
``LeftHand``, ``LeftFingerBase``, ``LFingers``, ``LThumb`` and the right-side
mirror) plus its seven end sites (``LeftToeBase_end``, ``Head_end`` ...), from
the rest offsets of the bundled file ``cmu_01_01_walk.bvh`` (kept as a table
in ``_cmu_hierarchy.py``, so the model layer reads no file) scaled to a
standing height. Its segment frames and names are exactly those that
:func:`fauna_nb.io.bvh.read_bvh` gives for CMU files, so a motion read from any
CMU BVH file applies to it without retargeting::

    sk = fauna_nb.human(1.75)
    _, walk = fauna_nb.read_bvh(path, scale=sk.metadata["bvh"]["unit_scale"])
    positions = fauna_nb.joint_positions(sk, walk)      # metres

(``scale`` makes the root translation of the file match the size of the
figure; the joint angles do not depend on it.) Joint limits are not set here.
"""

from __future__ import annotations

import copy

import numpy as np

from ..skeleton import BoneVolume, Segment, Skeleton

__all__ = ["human", "HEIGHT_DEFINITION"]

#: How ``height`` is measured on the rest skeleton.
HEIGHT_DEFINITION = (
    "standing height with straight legs: from the sole to the Head end site, i.e. the rise "
    "from the hip joints to Head_end at rest plus thigh and shank lengths, plus an ankle "
    "height of 3.9 % of the height"
)
_ANKLE_FRACTION = 0.039  # ankle (malleolus) height / stature, adult anthropometry

# segment -> (group, capsule radius as a fraction of height); radius 0 means no volume
_PARTS = {
    "Hips": ("pelvis", 0.06),
    "LowerBack": ("spine", 0.075),
    "Spine": ("spine", 0.08),
    "Spine1": ("spine", 0.0),
    "Neck": ("neck", 0.032),
    "Neck1": ("neck", 0.028),
    "Head": ("head", 0.055),
    "Head_end": ("head", 0.0),
}
for _side, _s in (("Left", "L"), ("Right", "R")):
    _PARTS.update(
        {
            f"{_s}HipJoint": (f"{_s}L", 0.05),
            f"{_side}UpLeg": (f"{_s}L", 0.04),
            f"{_side}Leg": (f"{_s}L", 0.03),
            f"{_side}Foot": (f"{_s}L", 0.022),
            f"{_side}ToeBase": (f"{_s}L", 0.016),
            f"{_side}ToeBase_end": (f"{_s}L", 0.0),
            f"{_side}Shoulder": (f"{_s}A", 0.025),
            f"{_side}Arm": (f"{_s}A", 0.03),
            f"{_side}ForeArm": (f"{_s}A", 0.024),
            f"{_side}Hand": (f"{_s}A", 0.0),
            f"{_side}FingerBase": (f"{_s}A", 0.02),
            f"{_s}Fingers": (f"{_s}A", 0.012),
            f"{_s}Fingers_end": (f"{_s}A", 0.0),
            f"{_s}Thumb": (f"{_s}A", 0.01),
            f"{_s}Thumb_end": (f"{_s}A", 0.0),
        }
    )


def _cmu_skeleton() -> Skeleton:
    """The CMU rest hierarchy in file units (the table of ``_cmu_hierarchy``)."""
    from . import _cmu_hierarchy as cmu

    segments = tuple(
        Segment(name=name, parent=parent, rest_translation=t, rest_rotation=r, length=length)
        for name, parent, t, r, length in cmu.SEGMENTS
    )
    return Skeleton(
        segments,
        name="human",
        euler_sequence=cmu.EULER_SEQUENCE,
        metadata={"bvh": copy.deepcopy(cmu.BVH_LAYOUT)},
    )


def _rest_world(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """World rest positions ``(n, 3)`` and orientations ``(n, 3, 3)``."""
    n = skeleton.n_segments
    pos = np.zeros((n, 3))
    rot = np.zeros((n, 3, 3))
    rest = skeleton.rest_matrices
    for i, p in enumerate(skeleton.parents):
        if p < 0:
            rot[i], pos[i] = rest[i, :3, :3], rest[i, :3, 3]
        else:
            rot[i] = rot[p] @ rest[i, :3, :3]
            pos[i] = pos[p] + rot[p] @ rest[i, :3, 3]
    return pos, rot


def human(height: float = 1.75) -> Skeleton:
    """A humanoid skeleton with the CMU BVH hierarchy, scaled to a height.

    Parameters
    ----------
    height : float
        Standing height in metres (see :data:`HEIGHT_DEFINITION`); default 1.75.

    Returns
    -------
    Skeleton
        38 segments (31 joints and 7 end sites) in CMU file order, named as
        :func:`fauna_nb.io.bvh.read_bvh` names them; local z along each bone,
        x lateral for legs, spine and head (the flexion axis), Euler sequence
        ``"XYZ"``. The rest posture is the CMU T pose (arms out, legs slightly
        apart), with the root at the origin and Y up. Groups: ``"pelvis"``,
        ``"spine"``, ``"neck"``, ``"head"``, ``"LL"``, ``"RL"``, ``"LA"``,
        ``"RA"``. Capsule bone volumes scale with the height. ``metadata``:

        * ``species`` ``"human"``, ``height`` (m), ``height_definition``,
          ``source``;
        * ``bvh``: the CMU layout of :func:`fauna_nb.io.bvh.read_bvh` (channel
          orders, alignments, offsets in CMU units) with ``unit_scale`` =
          metres per CMU file unit for this height, so
          :func:`fauna_nb.io.bvh.write_bvh` writes a CMU-style file;
        * ``landmarks``: ``{name: {"segment": str, "point": [x, y, z]}}``
          points in segment frames (metres) for gait and drawing:
          ``LeftHeel``, ``LeftToe``, ``LeftAnkle``, ``LeftKnee``, ``LeftHip``,
          ``LeftShoulder``, ``LeftElbow``, ``LeftWrist``, the ``Right``
          counterparts, ``Pelvis``, ``Neck`` and ``HeadTop``.

    Raises
    ------
    ValueError
        If ``height`` is not a positive finite number.
    """
    h = float(height)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"height must be a positive number of metres, got {height!r}")
    base = _cmu_skeleton()
    pos, _ = _rest_world(base)
    idx = base.index
    hip_y = 0.5 * (pos[idx("LeftUpLeg"), 1] + pos[idx("RightUpLeg"), 1])
    leg = 0.5 * (
        base.lengths[idx("LeftUpLeg")]
        + base.lengths[idx("LeftLeg")]
        + base.lengths[idx("RightUpLeg")]
        + base.lengths[idx("RightLeg")]
    )
    units = (pos[idx("Head_end"), 1] - hip_y + leg) / (1.0 - _ANKLE_FRACTION)
    f = h / units  # metres per CMU file unit

    missing = sorted(set(base.names) ^ set(_PARTS))
    if missing:  # pragma: no cover - guards against a changed data file
        raise RuntimeError(f"CMU hierarchy differs from the human preset table: {missing}")
    segments = []
    for s in base.segments:
        group, r = _PARTS[s.name]
        segments.append(
            Segment(
                name=s.name,
                parent=s.parent,
                rest_translation=tuple(f * np.asarray(s.rest_translation)),
                rest_rotation=s.rest_rotation,
                length=f * s.length,
                group=group,
                volume=BoneVolume("capsule", r * h, r * h) if r > 0 else None,
                limits=None,
            )
        )
    bvh_meta = copy.deepcopy(base.metadata["bvh"])
    bvh_meta["unit_scale"] = f
    sk = Skeleton(tuple(segments), name="human", euler_sequence=base.euler_sequence)
    _, rot = _rest_world(sk)

    def local(seg: str, world_offset) -> list[float]:
        return [float(v) for v in rot[sk.index(seg)].T @ np.asarray(world_offset, dtype=float)]

    landmarks = {
        "Pelvis": {"segment": "Hips", "point": [0.0, 0.0, 0.0]},
        "Neck": {"segment": "Neck", "point": [0.0, 0.0, 0.0]},
        "HeadTop": {"segment": "Head_end", "point": [0.0, 0.0, 0.0]},
    }
    for side in ("Left", "Right"):
        toe = sk[f"{side}ToeBase"]
        landmarks.update(
            {
                # heel: below the ankle at sole level, a little behind it (world -Z at rest)
                f"{side}Heel": {
                    "segment": f"{side}Foot",
                    "point": local(f"{side}Foot", [0.0, -_ANKLE_FRACTION * h, -0.03 * h]),
                },
                f"{side}Toe": {"segment": toe.name, "point": [0.0, 0.0, toe.length]},
                f"{side}Ankle": {"segment": f"{side}Foot", "point": [0.0, 0.0, 0.0]},
                f"{side}Knee": {"segment": f"{side}Leg", "point": [0.0, 0.0, 0.0]},
                f"{side}Hip": {"segment": f"{side}UpLeg", "point": [0.0, 0.0, 0.0]},
                f"{side}Shoulder": {"segment": f"{side}Arm", "point": [0.0, 0.0, 0.0]},
                f"{side}Elbow": {"segment": f"{side}ForeArm", "point": [0.0, 0.0, 0.0]},
                f"{side}Wrist": {"segment": f"{side}Hand", "point": [0.0, 0.0, 0.0]},
            }
        )
    metadata = {
        "species": "human",
        "height": h,
        "height_definition": HEIGHT_DEFINITION,
        "source": "rest offsets of the CMU mocap hierarchy (mocap.cs.cmu.edu, subject 01)",
        "bvh": bvh_meta,
        "landmarks": landmarks,
    }
    return Skeleton(sk.segments, name="human", euler_sequence=sk.euler_sequence, metadata=metadata)
