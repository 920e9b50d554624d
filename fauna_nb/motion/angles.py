"""Anatomical joint angles, as gait laboratories report them, from a posed skeleton.

The motion table's ``angle`` columns are Euler angles relative to the model's
rest posture: exact, but not what an equine gait scientist (or Kinovea, or a
clinical gait report) calls the fetlock angle. This module computes the
*anatomical* angles from the joint centres, in the animal's own sagittal plane
(the plane of its up and forward directions, whichever way it moves across
the image), for every limb joint:

* ``included``: the angle at the joint between the proximal and the distal
  segment lines (joint centre to joint centre), degrees in ``[0, 360)``,
  measured on the joint's **flexor side** (the side that closes when the joint
  flexes; listed per joint in :data:`HORSE_JOINTS`). A straight joint is 180.
* ``flexion``: ``180 - included``: positive when the joint is flexed, negative
  when it is extended past straight (hyperextension, or the dorsiflexion of the
  fetlock under load).

So the standing horse has a fetlock ``included`` (palmar) angle of about 213
degrees (``flexion`` about -33: the fetlock is dorsiflexed at rest), which
grows to 250-270 at gallop midstance (the pastern nearly horizontal) and drops
well below 180 when the fetlock flexes in the swing. The dorsal angle that some
papers report is ``360 - included`` for the fetlock and digit joints.

For the human model (CMU names) :func:`human_joint_angles` gives the sagittal
angles with OpenSim's coordinate names (gait2392 / Rajagopal models):
``hip_flexion`` (thigh forward of the trunk's down axis positive: the line
from the neck base to the root stands in for the pelvis),
``knee_angle`` (flexion positive, 0 straight) and ``ankle_angle``
(dorsiflexion positive, 0 when the foot line ankle -> toe is perpendicular to
the shank). They are planar projections, not OpenSim's model coordinates; the
foot line here is ankle to toe base, so ``ankle_angle`` is offset by the
foot's pitch from OpenSim's calcaneus frame.

The forward direction is ``up x right`` with ``up`` world +Y and ``right``
the root segment's local x axis in the world (the horse's right, see
``docs/conventions.md``); for the human, right is the vector from the left to
the right hip.
"""

from __future__ import annotations

import numpy as np

from ..model.kinematics import forward_kinematics

__all__ = ["HORSE_JOINTS", "HUMAN_JOINTS", "horse_joint_angles", "human_joint_angles",
           "joint_angles"]

# joint -> (proximal point, joint point, distal point, flexor side); points are segment
# names (their joint centres) with the leg prefix, "end:<seg>" for a segment's distal end.
# The flexor side is "caudal" (the angle opening backward, palmar/plantar for the distal
# limb) or "cranial" (opening forward, dorsal below the carpus/hock).
def _digit(above: str) -> dict:
    """The fetlock, pastern and coffin joints below the carpus or the hock (``above``)."""
    return {
        "fetlock": (above, "fetlock", "pastern", "caudal"),
        "pastern": ("fetlock", "pastern", "coffin", "caudal"),
        "coffin": ("pastern", "coffin", "end:coffin", "caudal"),
    }


_FORE = {
    "shoulder": ("scapula", "shoulder", "elbow", "caudal"),
    "elbow": ("shoulder", "elbow", "carpus", "cranial"),
    "carpus": ("elbow", "carpus", "fetlock", "caudal"),
    **_digit("carpus"),
}
_HIND = {
    "hip": ("tuber_coxae", "hip", "stifle", "cranial"),
    "stifle": ("hip", "stifle", "hock", "caudal"),
    "hock": ("stifle", "hock", "fetlock", "cranial"),
    **_digit("hock"),
}

#: Per joint of each horse leg: (proximal point, joint, distal point, flexor side).
HORSE_JOINTS = {"fore": _FORE, "hind": _HIND}
#: The human angles and their OpenSim coordinate names.
HUMAN_JOINTS = ("hip_flexion", "knee_angle", "ankle_angle")


def _basis(world: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward and up unit vectors per frame, ``(n, 3)`` each."""
    up = np.broadcast_to(np.array([0.0, 1.0, 0.0]), right.shape)
    fwd = np.cross(up, right)
    n = np.linalg.norm(fwd, axis=1, keepdims=True)
    n[n < 1e-12] = 1.0
    return fwd / n, up


def _planar(v: np.ndarray, fwd: np.ndarray, up: np.ndarray) -> np.ndarray:
    return np.stack([np.einsum("ni,ni->n", v, fwd), np.einsum("ni,ni->n", v, up)], axis=1)


def _ccw(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Counter-clockwise angle from a to b in the (forward, up) plane, degrees [0, 360)."""
    ang = np.degrees(np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(a[:, 1], a[:, 0]))
    return np.mod(ang, 360.0)


def _state_world(skeleton, motion_or_pose) -> np.ndarray:
    w = forward_kinematics(skeleton, motion_or_pose)
    return w[None] if w.ndim == 3 else w


def horse_joint_angles(skeleton, motion) -> dict:
    """Anatomical angles of every limb joint of a horse.

    Parameters
    ----------
    skeleton : Skeleton
        The horse preset (segment names ``LF_elbow``, ...; landmarks
        ``L_tuber_coxae`` / ``R_tuber_coxae`` for the hip).
    motion : Motion or Pose

    Returns
    -------
    dict
        ``(segment, "included" | "flexion")`` -> ndarray ``(n_frames,)``,
        degrees; ``segment`` is the segment named for the joint
        (``"LF_fetlock"``).

    Raises
    ------
    ValueError
        The skeleton lacks the horse's limb segments.
    """
    world = _state_world(skeleton, motion)
    lms = dict(skeleton.metadata.get("landmarks", {}) or {})
    right = world[:, 0, :3, 0]
    fwd, up = _basis(world, right)
    out = {}

    def point(leg: str, name: str) -> np.ndarray:
        if name.startswith("end:"):
            seg = skeleton[f"{leg}_{name[4:]}"]
            m = world[:, skeleton.index(seg.name)]
            return m[:, :3, 3] + m[:, :3, 2] * float(seg.length)
        if name == "tuber_coxae":
            seg, local = lms[f"{leg[0]}_tuber_coxae"]
            m = world[:, skeleton.index(seg)]
            return np.einsum("nij,j->ni", m[:, :3, :3], np.asarray(local, float)) + m[:, :3, 3]
        return world[:, skeleton.index(f"{leg}_{name}"), :3, 3]

    missing = [f"{leg}_{j}" for leg, table in (("LF", _FORE), ("LH", _HIND)) for j in table
               if f"{leg}_{j}" not in skeleton]
    if missing:
        raise ValueError(f"skeleton {skeleton.name!r} lacks the horse's limb segments {missing}")
    for leg in ("LF", "RF", "LH", "RH"):
        table = _FORE if leg[1] == "F" else _HIND
        for joint, (prox, mid, dist, side) in table.items():
            if prox == "tuber_coxae" and f"{leg[0]}_tuber_coxae" not in lms:
                continue
            c = point(leg, mid)
            a = _planar(point(leg, prox) - c, fwd, up)
            b = _planar(point(leg, dist) - c, fwd, up)
            caudal = _ccw(a, b)  # ccw from proximal to distal sweeps the caudal side
            inc = caudal if side == "caudal" else 360.0 - caudal
            out[(f"{leg}_{joint}", "included")] = inc
            out[(f"{leg}_{joint}", "flexion")] = 180.0 - inc
    return out


def human_joint_angles(skeleton, motion) -> dict:
    """Sagittal hip, knee and ankle angles of the CMU human with OpenSim's names.

    Parameters
    ----------
    skeleton : Skeleton
        CMU names: the root, ``Neck`` (or ``Spine1``, ...), ``<Side>UpLeg``,
        ``<Side>Leg``, ``<Side>Foot``, ``<Side>ToeBase``.
    motion : Motion or Pose

    Returns
    -------
    dict
        ``(f"{name}_{side}", "angle")`` -> ndarray ``(n_frames,)`` degrees,
        ``name`` in :data:`HUMAN_JOINTS`, ``side`` ``"l"`` or ``"r"`` (OpenSim's
        ``hip_flexion_r``, ``knee_angle_l``, ...).
    """
    need = ["LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg", "LeftFoot", "RightFoot",
            "LeftToeBase", "RightToeBase"]
    missing = [n for n in need if n not in skeleton]
    # the trunk line from the root up (the lumbar joints may sit on the root itself)
    spine = next((n for n in ("Neck", "Spine1", "Spine", "LowerBack") if n in skeleton), None)
    if missing or spine is None:
        raise ValueError(f"skeleton {skeleton.name!r} lacks the CMU names {missing or [spine]}")
    world = _state_world(skeleton, motion)

    def p(name):
        return world[:, skeleton.index(name), :3, 3]

    right = p("RightUpLeg") - p("LeftUpLeg")
    right /= np.maximum(np.linalg.norm(right, axis=1, keepdims=True), 1e-12)
    fwd, up = _basis(world, right)
    pelvis_down = _planar(p(skeleton.root.name) - p(spine), fwd, up)
    out = {}
    for side, s in (("Left", "l"), ("Right", "r")):
        hip, knee, ankle, toe = (p(f"{side}{n}") for n in ("UpLeg", "Leg", "Foot", "ToeBase"))
        thigh = _planar(knee - hip, fwd, up)
        shank = _planar(ankle - knee, fwd, up)
        foot = _planar(toe - ankle, fwd, up)
        out[(f"hip_flexion_{s}", "angle")] = _signed(pelvis_down, thigh)
        out[(f"knee_angle_{s}", "angle")] = -_signed(thigh, shank)
        out[(f"ankle_angle_{s}", "angle")] = 90.0 - _ccw(foot, -shank)
    return out


def _signed(a, b):
    """Signed ccw angle from a to b, degrees in (-180, 180]."""
    d = _ccw(a, b)
    return np.where(d > 180.0, d - 360.0, d)


def joint_angles(skeleton, motion) -> dict:
    """Anatomical angles for a horse or a human skeleton (empty for others).

    Returns
    -------
    dict
        ``(column segment, component)`` -> ndarray ``(n_frames,)``, degrees
        (see :func:`horse_joint_angles`, :func:`human_joint_angles`).
    """
    species = (skeleton.metadata or {}).get("species")
    if species == "horse" or "LF_fetlock" in skeleton:
        return horse_joint_angles(skeleton, motion)
    if "LeftUpLeg" in skeleton and "RightToeBase" in skeleton:
        return human_joint_angles(skeleton, motion)
    return {}
