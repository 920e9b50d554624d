"""Name maps from keypoint conventions to the horse model's points, for fitting.

A 2D keypoint set (e.g. the 22 landmarks of Horse-10, Mathis et al. 2021,
used by DeepLabCut's horse models) names points on the animal; fitting needs
the *model* point behind each name: a segment and a position in its frame.
:func:`horse10_points` gives that map for :func:`fauna_nb.model.presets.horse`
(and any skeleton with its segment names), :func:`with_keypoint_landmarks`
adds the points to a skeleton's landmarks so every function that takes
landmark names (:func:`fauna_nb.capture.fit.fit_keyframe`,
:func:`~fauna_nb.capture.fit.fit_pose`, :func:`~fauna_nb.capture.fit.target_residuals`)
takes Horse-10 names too.

Horse-10 names "Near" for the horse's left and "Off" for its right. Points
named without a side (Shoulder, Elbow, Hip, Stifle, ...) are taken on the
side facing the camera, ``camera_side`` (``"R"`` when the horse moves left
to right across the image, see ``docs/conventions.md``).

=====================  ==================================================================
Horse-10 name          model point
=====================  ==================================================================
Nose                   ``nose_tip`` landmark
Eye                    the camera-side eye (``R_eye`` / ``L_eye`` joint)
Nearknee / Offknee     centre of the carpus: 3 cm below the ``LF_carpus`` / ``RF_carpus``
                       joint (the antebrachiocarpal joint) along the cannon
Near/Offfrontfetlock   ``LF_fetlock`` / ``RF_fetlock`` joint (metacarpophalangeal)
Near/Offfrontfoot      the hoof: the middle of its ground surface (midway between toe and
                       heel, 1 cm above the sole)
Shoulder               point of the shoulder (``<side>F_point_of_shoulder``)
Midshoulder            midway between the withers and the point of the shoulder, on the
                       scapula
Elbow                  point of the elbow (olecranon): 7 cm caudal and 6 cm proximal of the
                       ``<side>F_elbow`` joint, on the radius/ulna
Girth                  the ventral outline of the chest 15 cm behind the elbow joint
Wither                 ``withers`` landmark
Near/Offhindhock       centre of the tarsus, 4 cm below the ``LH_hock`` / ``RH_hock`` joint
                       (tarsocrural)
Near/Offhindfetlock    ``LH_fetlock`` / ``RH_fetlock`` joint (metatarsophalangeal)
Near/Offhindfoot       the hind hoof, as the fore
Hip                    point of the hip (``<side>_tuber_coxae``)
Stifle                 front of the stifle (the patella, at the flank): 7 cm cranial of the
                       distal end of the femur
Ischium                point of the buttock (``<side>_tuber_ischii``)
=====================  ==================================================================
"""

from __future__ import annotations

import numpy as np

from ..model.kinematics import forward_kinematics
from ..model.motion import Pose
from ..model.skeleton import Skeleton

__all__ = ["HORSE10_NAMES", "horse10_points", "with_keypoint_landmarks"]

#: The 22 Horse-10 keypoint names (DeepLabCut spelling), head to tail.
HORSE10_NAMES = (
    "Nose", "Eye", "Nearknee", "Nearfrontfetlock", "Nearfrontfoot", "Offknee",
    "Offfrontfetlock", "Offfrontfoot", "Shoulder", "Midshoulder", "Elbow", "Girth",
    "Wither", "Nearhindhock", "Nearhindfetlock", "Nearhindfoot", "Hip", "Stifle",
    "Offhindhock", "Offhindfetlock", "Offhindfoot", "Ischium",
)

_KNEE_BELOW = 0.03  # m, carpus centre below the antebrachiocarpal joint
_FOOT_UP = 0.01  # m, hoof point above the sole
_TARSUS_BELOW = 0.04  # m, tarsus centre below the tarsocrural joint
_OLECRANON = (0.07, 0.06)  # m, caudal and proximal of the elbow joint
_PATELLA = 0.07  # m, cranial of the femur's distal end
_GIRTH_BEHIND = 0.15  # m, girth point behind the elbow joint (behind the olecranon)


def _lm(skeleton: Skeleton) -> dict:
    return dict(skeleton.metadata.get("landmarks", {}) or {})


def horse10_points(skeleton: Skeleton, *, camera_side: str = "R") -> dict:
    """The model point behind every Horse-10 keypoint name.

    Parameters
    ----------
    skeleton : Skeleton
        The horse preset (or a skeleton with its segment and landmark names).
    camera_side : {"R", "L"}
        The side of the horse facing the camera, for the unsided names.

    Returns
    -------
    dict
        Horse-10 name -> ``[segment, [x, y, z]]`` (local coordinates, metres),
        the format of ``skeleton.metadata["landmarks"]``.

    Raises
    ------
    ValueError
        A bad ``camera_side``, or a skeleton without the horse's names.
    """
    if camera_side not in ("R", "L"):
        raise ValueError(f"camera_side must be 'R' or 'L', got {camera_side!r}")
    lm = _lm(skeleton)
    need = ["nose_tip", "withers", f"{camera_side}_tuber_coxae", f"{camera_side}_tuber_ischii",
            f"{camera_side}F_point_of_shoulder"] + [f"{g}_{p}" for g in ("LF", "RF", "LH", "RH")
                                                    for p in ("toe", "heel")]
    missing = [n for n in need if n not in lm]
    missing += [n for n in (f"{camera_side}_eye", "LF_carpus", "RF_scapula", "LH_hock")
                if n not in skeleton]
    if missing:
        raise ValueError(f"skeleton {skeleton.name!r} lacks the horse's points {missing}: "
                         "horse10_points needs fauna_nb.model.presets.horse names")
    world = forward_kinematics(skeleton, Pose.rest(skeleton))
    s = camera_side
    out: dict[str, list] = {}

    def local(seg: str, p) -> list:
        m = world[skeleton.index(seg)]
        q = m[:3, :3].T @ (np.asarray(p, dtype=float) - m[:3, 3])
        return [seg, [float(v) for v in q]]

    def joint(seg: str) -> list:
        return [seg, [0.0, 0.0, 0.0]]

    out["Nose"] = lm["nose_tip"]
    out["Eye"] = joint(f"{s}_eye")
    out["Wither"] = lm["withers"]
    out["Shoulder"] = lm[f"{s}F_point_of_shoulder"]
    def landmark_world(name: str) -> np.ndarray:
        seg, loc = lm[name]
        m = world[skeleton.index(seg)]
        return m[:3, :3] @ np.asarray(loc, float) + m[:3, 3]

    mid = 0.5 * (landmark_world("withers") + landmark_world(f"{s}F_point_of_shoulder"))
    mid[2] = world[skeleton.index(f"{s}F_scapula"), 2, 3]
    out["Midshoulder"] = local(f"{s}F_scapula", mid)
    # limb segments point down: local +y is caudal, -z proximal
    out["Elbow"] = [f"{s}F_elbow", [0.0, _OLECRANON[0], -_OLECRANON[1]]]
    # girth: the ventral outline of the trunk a little behind the elbow
    elbow = world[skeleton.index(f"{s}F_elbow"), :3, 3]
    thor = [seg for seg in skeleton.segments if seg.group == "thoracic"]
    if thor:
        xs = np.array([world[skeleton.index(t.name), 0, 3] for t in thor])
        t = thor[int(np.argmin(np.abs(xs - (elbow[0] - _GIRTH_BEHIND))))]
        m = world[skeleton.index(t.name)]
        ry = float(t.volume.radius_y) if t.volume is not None else 0.3
        # the lowest point of that vertebra's ellipsoid in the sagittal plane
        down = m[:3, :3].T @ np.array([0.0, -1.0, 0.0])
        down[0] = 0.0
        down /= np.linalg.norm(down)
        p = m[:3, :3] @ (ry * down) + m[:3, 3]
        out["Girth"] = local(t.name, p)
    out["Hip"] = lm[f"{s}_tuber_coxae"]
    fem = skeleton[f"{s}H_hip"]
    out["Stifle"] = [fem.name, [0.0, -_PATELLA, float(fem.length)]]
    out["Ischium"] = lm[f"{s}_tuber_ischii"]
    for side, word in (("L", "Near"), ("R", "Off")):
        out[f"{word}knee"] = [f"{side}F_carpus", [0.0, 0.0, _KNEE_BELOW]]
        out[f"{word}frontfetlock"] = joint(f"{side}F_fetlock")
        out[f"{word}hindhock"] = [f"{side}H_hock", [0.0, 0.0, _TARSUS_BELOW]]
        out[f"{word}hindfetlock"] = joint(f"{side}H_fetlock")
        for leg, part in ((f"{side}F", "front"), (f"{side}H", "hind")):
            seg, toe = lm[f"{leg}_toe"]
            _, heel = lm[f"{leg}_heel"]
            mid = 0.5 * (np.asarray(toe, float) + np.asarray(heel, float))
            m = world[skeleton.index(seg)]
            p = m[:3, :3] @ mid + m[:3, 3] + np.array([0.0, _FOOT_UP, 0.0])
            out[f"{word}{part}foot"] = local(seg, p)
    return {n: out[n] for n in HORSE10_NAMES if n in out}


def with_keypoint_landmarks(skeleton: Skeleton, mapping: str = "horse10", *,
                            camera_side: str = "R") -> Skeleton:
    """A copy of the skeleton whose landmarks also carry a keypoint set's names.

    Parameters
    ----------
    skeleton : Skeleton
    mapping : {"horse10"}
    camera_side : {"R", "L"}

    Returns
    -------
    Skeleton
        Same segments; ``metadata["landmarks"]`` extended (existing names kept).
    """
    if mapping != "horse10":
        raise ValueError(f"mapping must be 'horse10', got {mapping!r}")
    meta = dict(skeleton.metadata)
    lms = _lm(skeleton)
    for name, v in horse10_points(skeleton, camera_side=camera_side).items():
        lms.setdefault(name, v)
    meta["landmarks"] = lms
    return Skeleton(skeleton.segments, name=skeleton.name, euler_sequence=skeleton.euler_sequence,
                    metadata=meta)
