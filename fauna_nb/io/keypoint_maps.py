"""Name maps from learned keypoint sets to the segments of the horse model.

Two keypoint sets are covered:

* **Horse-10** (Mathis et al., "Pretraining boosts out-of-domain robustness
  for pose estimation", WACV 2021): 22 landmarks of side-view horses.
  ``Near`` is the horse's left side, ``Off`` its right (the horseman's terms).
* **SuperAnimal-Quadruped** (Ye et al., Nature Communications 2024), the 39
  bodyparts of DeepLabCut's model zoo (``superanimal_quadruped.yaml``; the
  spelling ``thai`` for "thigh" is DeepLabCut's). ``left``/``right`` are the
  animal's.

The targets are segments of :func:`fauna_nb.model.presets.horse` (each
segment is named for the joint at its proximal end; see that module). Which
point of a segment a keypoint sits on is part of the map
(:class:`KeypointTarget`):

* a keypoint **at a joint** anchors to the *distal end* (``"tip"``) of the
  segment proximal to that joint: the carpus ("knee") is the tip of
  ``LF_elbow`` (the radius), the fetlock the tip of ``LF_carpus`` (the
  cannon), the hock the tip of ``LH_stifle`` (the tibia), the stifle the tip
  of ``LH_hip`` (the femur), the elbow the tip of ``LF_shoulder`` (the
  humerus). The keypoint then constrains the bone that ends there, and the
  nearest point of that bone's axis (what :func:`fauna_nb.capture.anchor_points`
  anchors to) is that end;
* a hoof ("foot", "paw") is the tip of ``*_coffin`` (the ground contact);
* a point on the body surface, off any bone axis, names a landmark of the
  horse's ``metadata["landmarks"]`` where there is one (``withers``,
  ``tuber coxae`` for Horse-10's Hip, ``tuber ischii`` for Ischium, the point
  of shoulder, the nose tip, the tail head, the sacrum), else ``"body"`` (a
  point rigidly attached to that segment; the anchor keeps its offset from
  the axis): the girth, the belly, the throat, the sides of the trunk;
* eyes and ear bases are the ``"joint"`` (origin) of ``L_eye``/``R_eye`` and
  ``L_ear``/``R_ear``; ear tips are their tips; ``"mid"`` is half-way along.

Horse-10 names without a side (Eye, Shoulder, Midshoulder, Elbow, Girth, Hip,
Stifle, Ischium) go to the near (left) side; in a side view both sides
project within a few centimetres of each other. Override any entry with
``--map PART=SEGMENT`` (the CLI) or by editing the returned dict.
SuperAnimal's four antler points have no counterpart on a horse (``None``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "HORSE10",
    "HORSE10_KEYPOINTS",
    "PRESETS",
    "SUPERANIMAL_QUADRUPED",
    "SUPERANIMAL_QUADRUPED_KEYPOINTS",
    "KeypointTarget",
    "keypoint_map",
    "keypoint_points",
    "segment_map",
]

_AT = ("joint", "tip", "mid", "landmark", "body")


@dataclass(frozen=True)
class KeypointTarget:
    """Where a keypoint sits on the model.

    Parameters
    ----------
    segment : str
        Segment of the horse model the keypoint moves with.
    at : {"joint", "tip", "mid", "landmark", "body"}
        ``"joint"``: the segment's origin (its proximal joint); ``"tip"``:
        its distal end, ``length`` along local z; ``"mid"``: half-way;
        ``"landmark"``: the named landmark (on this segment); ``"body"``: a
        point of the body rigidly attached to the segment, off its axis (the
        anchor frame fixes the offset).
    landmark : str, optional
        Landmark name when ``at == "landmark"``.
    """

    segment: str
    at: str
    landmark: str | None = None

    def __post_init__(self):
        if self.at not in _AT:
            raise ValueError(f"at must be one of {_AT}, got {self.at!r}")
        if (self.at == "landmark") != (self.landmark is not None):
            raise ValueError("a landmark name goes with at='landmark' (and only then)")


def _t(segment: str, at: str, landmark: str | None = None) -> KeypointTarget:
    return KeypointTarget(segment, at, landmark)


#: The 22 Horse-10 keypoints, in the dataset's order.
HORSE10_KEYPOINTS = (
    "Nose", "Eye", "Nearknee", "Nearfrontfetlock", "Nearfrontfoot", "Offknee",
    "Offfrontfetlock", "Offfrontfoot", "Shoulder", "Midshoulder", "Elbow", "Girth", "Wither",
    "Nearhindhock", "Nearhindfetlock", "Nearhindfoot", "Hip", "Stifle", "Offhindhock",
    "Offhindfetlock", "Offhindfoot", "Ischium",
)

#: The 39 SuperAnimal-Quadruped bodyparts, in DeepLabCut's order.
SUPERANIMAL_QUADRUPED_KEYPOINTS = (
    "nose", "upper_jaw", "lower_jaw", "mouth_end_right", "mouth_end_left", "right_eye",
    "right_earbase", "right_earend", "right_antler_base", "right_antler_end", "left_eye",
    "left_earbase", "left_earend", "left_antler_base", "left_antler_end", "neck_base",
    "neck_end", "throat_base", "throat_end", "back_base", "back_end", "back_middle",
    "tail_base", "tail_end", "front_left_thai", "front_left_knee", "front_left_paw",
    "front_right_thai", "front_right_knee", "front_right_paw", "back_left_paw",
    "back_left_thai", "back_right_thai", "back_left_knee", "back_right_knee", "back_right_paw",
    "belly_bottom", "body_middle_right", "body_middle_left",
)


def _horse10() -> dict[str, KeypointTarget]:
    m = {
        "Nose": _t("nose", "landmark", "nose_tip"),
        "Eye": _t("L_eye", "joint"),
        "Shoulder": _t("LF_shoulder", "landmark", "LF_point_of_shoulder"),
        "Midshoulder": _t("LF_scapula", "mid"),
        "Elbow": _t("LF_shoulder", "tip"),
        "Girth": _t("T8", "body"),
        "Wither": _t("T6", "landmark", "withers"),
        "Hip": _t("pelvis", "landmark", "L_tuber_coxae"),
        "Stifle": _t("LH_hip", "tip"),
        "Ischium": _t("pelvis", "landmark", "L_tuber_ischii"),
    }
    for side, s in (("Near", "L"), ("Off", "R")):
        m[f"{side}knee"] = _t(f"{s}F_elbow", "tip")  # the carpus ends the radius
        m[f"{side}frontfetlock"] = _t(f"{s}F_carpus", "tip")  # the fetlock ends the cannon
        m[f"{side}frontfoot"] = _t(f"{s}F_coffin", "tip")  # the hoof's ground contact
        m[f"{side}hindhock"] = _t(f"{s}H_stifle", "tip")  # the hock ends the tibia
        m[f"{side}hindfetlock"] = _t(f"{s}H_hock", "tip")
        m[f"{side}hindfoot"] = _t(f"{s}H_coffin", "tip")
    return {k: m[k] for k in HORSE10_KEYPOINTS}


def _superanimal() -> dict[str, KeypointTarget | None]:
    m: dict[str, KeypointTarget | None] = {
        "nose": _t("nose", "landmark", "nose_tip"),
        "upper_jaw": _t("skull", "tip"),  # the muzzle end of the skull
        "lower_jaw": _t("jaw", "tip"),  # the chin
        "mouth_end_right": _t("jaw", "mid"),
        "mouth_end_left": _t("jaw", "mid"),
        "neck_base": _t("C7", "joint"),  # where the neck leaves the trunk
        "neck_end": _t("C1", "tip"),  # the poll
        "throat_base": _t("C7", "body"),
        "throat_end": _t("C1", "body"),  # the throatlatch
        "back_base": _t("T6", "landmark", "withers"),
        "back_middle": _t("L1", "joint"),  # the thoracolumbar junction
        "back_end": _t("pelvis", "landmark", "sacrum"),
        "tail_base": _t("Cd1", "landmark", "tail_head"),
        "tail_end": _t("Cd18", "tip"),
        "belly_bottom": _t("T15", "body"),
        "body_middle_right": _t("T18", "body"),
        "body_middle_left": _t("T18", "body"),
    }
    for side, s in (("left", "L"), ("right", "R")):
        m[f"{side}_eye"] = _t(f"{s}_eye", "joint")
        m[f"{side}_earbase"] = _t(f"{s}_ear", "joint")
        m[f"{side}_earend"] = _t(f"{s}_ear", "tip")
        m[f"{side}_antler_base"] = None
        m[f"{side}_antler_end"] = None
        # "thai": where the limb leaves the trunk (fore: the elbow; hind: the stifle)
        m[f"front_{side}_thai"] = _t(f"{s}F_shoulder", "tip")
        m[f"front_{side}_knee"] = _t(f"{s}F_elbow", "tip")  # the carpus
        m[f"front_{side}_paw"] = _t(f"{s}F_coffin", "tip")
        m[f"back_{side}_thai"] = _t(f"{s}H_hip", "tip")
        m[f"back_{side}_knee"] = _t(f"{s}H_stifle", "tip")  # the hock: the mid-leg bend
        m[f"back_{side}_paw"] = _t(f"{s}H_coffin", "tip")
    return {k: m[k] for k in SUPERANIMAL_QUADRUPED_KEYPOINTS}


#: Horse-10 keypoint -> target on the horse model.
HORSE10: dict[str, KeypointTarget] = _horse10()
#: SuperAnimal-Quadruped bodypart -> target on the horse model (None: no counterpart).
SUPERANIMAL_QUADRUPED: dict[str, KeypointTarget | None] = _superanimal()
#: Preset names accepted by :func:`keypoint_map` (and ``fauna-nb pull --map``).
PRESETS = {"horse10": HORSE10, "superanimal_quadruped": SUPERANIMAL_QUADRUPED}


def keypoint_map(name: str) -> dict[str, KeypointTarget | None]:
    """A copy of a preset map: keypoint name -> :class:`KeypointTarget` (or None).

    Parameters
    ----------
    name : {"horse10", "superanimal_quadruped"}
        Case and ``-`` / ``_`` are ignored (``"SuperAnimal-Quadruped"`` works).
    """
    key = str(name).lower().replace("-", "_")
    if key not in PRESETS:
        raise ValueError(f"unknown keypoint map {name!r}; presets: {sorted(PRESETS)}")
    return dict(PRESETS[key])


def segment_map(name: str, skeleton=None) -> dict[str, str]:
    """Keypoint name -> segment name of a preset (keypoints without a counterpart left out).

    Parameters
    ----------
    name : str
        Preset name, see :func:`keypoint_map`.
    skeleton : Skeleton, optional
        If given, keypoints whose segment it lacks are left out too.
    """
    out = {k: t.segment for k, t in keypoint_map(name).items() if t is not None}
    if skeleton is not None:
        names = set(skeleton.names)
        out = {k: s for k, s in out.items() if s in names}
    return out


def keypoint_points(name: str, skeleton) -> dict[str, tuple[str, np.ndarray]]:
    """Where each keypoint of a preset sits on a skeleton, in its segment's local frame.

    Parameters
    ----------
    name : str
        Preset name, see :func:`keypoint_map`.
    skeleton : Skeleton
        The horse model (or any skeleton with the same segment names and
        landmarks).

    Returns
    -------
    dict
        keypoint -> ``(segment name, local point (3,))`` in the skeleton's
        length unit. ``"body"`` targets give the segment's mid-point (the
        anchor frame decides the real offset); keypoints whose segment or
        landmark the skeleton lacks, or without a counterpart, are left out.
    """
    landmarks = {}
    meta = getattr(skeleton, "metadata", None)
    if isinstance(meta, dict) and isinstance(meta.get("landmarks"), dict):
        landmarks = meta["landmarks"]
    out = {}
    for k, t in keypoint_map(name).items():
        if t is None or t.segment not in skeleton.names:
            continue
        length = float(skeleton[t.segment].length)
        if t.at == "joint":
            local = np.zeros(3)
        elif t.at == "tip":
            local = np.array([0.0, 0.0, length])
        elif t.at in ("mid", "body"):
            local = np.array([0.0, 0.0, 0.5 * length])
        else:
            entry = landmarks.get(t.landmark)
            if not (isinstance(entry, (list, tuple)) and len(entry) == 2
                    and entry[0] == t.segment):
                continue
            local = np.asarray(entry[1], dtype=float)
        out[k] = (t.segment, local)
    return out
