"""Geometry adjustment: resize a skeleton, stretch a supersegment, breed conformations.

All functions are pure: they return a new :class:`~fauna_nb.model.skeleton.Skeleton`
and never change the one given. Bone volumes follow every rescale (their span
is a fraction of the segment length, their radii are scaled explicitly) and so
do the landmarks in ``skeleton.metadata["landmarks"]``.

Units
-----
Metres throughout. Horses are also measured in hands: 1 hand = 4 inches =
0.1016 m, written ``H.I`` where the digit after the point is whole inches
(0-3). So ``15.2`` hands is 15 hands 2 inches = 62 inches = 1.5748 m, and
``15.3`` is followed by ``16.0``. :func:`hands_to_metres` and
:func:`metres_to_hands` convert.

Ground
------
A skeleton whose ``metadata["ground_contacts"]`` lists landmark names (the
horse's toes and heels) is kept standing on the ground plane Y = 0 by the
functions here: after a change that moves the hooves, the whole model is
re-stood by :func:`stand_on_ground` (a small pitch/roll of the root so the
contacts are level in a least-squares sense, then a vertical shift so none is
below Y = 0).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .kinematics import forward_kinematics, rest_world
from .motion import Pose
from .rotations import euler_from_matrix, matrix_from_axis_angle, matrix_from_euler
from .skeleton import Skeleton
from .validation import check_skeleton

__all__ = [
    "CONFORMATIONS",
    "HAND",
    "INCH",
    "Conformation",
    "apply_conformation",
    "hands_to_metres",
    "landmark_positions",
    "metres_to_hands",
    "scale_bone_volumes",
    "scale_supersegment",
    "scale_to_withers",
    "scale_uniform",
    "stand_on_ground",
    "withers_height",
]

#: One inch in metres.
INCH = 0.0254
#: One hand (4 inches) in metres.
HAND = 4 * INCH


# --------------------------------------------------------------------- checks
def _check_factor(value, what: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{what} must be a number, got {type(value).__name__}")
    f = float(value)
    if not (np.isfinite(f) and f > 0):
        raise ValueError(f"{what} must be a finite number > 0, got {value!r}")
    return f


def _check_height(value, what: str = "height") -> float:
    return _check_factor(value, what)


# --------------------------------------------------------------------- units
def hands_to_metres(hands) -> float:
    """Convert a height in hands (``H.I`` notation) to metres.

    Parameters
    ----------
    hands : float, int or str
        ``H.I``: whole hands, then one digit of whole inches 0-3, e.g. ``15.2``
        (15 hands 2 inches) or ``"15.2"`` / ``"15.2hh"``; ``14`` is 14 hands.

    Returns
    -------
    float
        Metres (1 hand = 0.1016 m, 1 inch = 0.0254 m).

    Raises
    ------
    ValueError
        Negative values, an inch digit above 3 (``15.4``), or more than one
        decimal digit (``15.25``).
    """
    if isinstance(hands, str):
        text = hands.strip().lower().removesuffix("hh").removesuffix("h").strip()
        whole, _, frac = text.partition(".")
        if not whole.isdigit() or (frac and not frac.isdigit()) or len(frac) > 1:
            raise ValueError(f"hands must look like '15.2' (hands.inches), got {hands!r}")
        h, inches = int(whole), int(frac or 0)
    else:
        value = _check_factor(hands, "hands") if hands != 0 else 0.0
        tenths = value * 10.0
        if abs(tenths - round(tenths)) > 1e-6:
            raise ValueError(
                f"hands are written H.I with one digit of whole inches (0-3), e.g. 15.2; "
                f"got {hands!r}"
            )
        h, inches = divmod(int(round(tenths)), 10)
    if inches > 3:
        raise ValueError(
            f"the digit after the point is inches and must be 0-3 (4 inches make a hand), "
            f"got {hands!r}"
        )
    if h == 0 and inches == 0:
        raise ValueError(f"height in hands must be > 0, got {hands!r}")
    return (4 * h + inches) * INCH


def metres_to_hands(metres) -> float:
    """Convert metres to ``H.I`` hands, rounded to the nearest inch.

    Parameters
    ----------
    metres : float
        Height > 0, metres.

    Returns
    -------
    float
        E.g. ``1.57`` -> ``15.2`` (62 inches).
    """
    m = _check_height(metres, "metres")
    inches = int(round(m / INCH))
    h, i = divmod(inches, 4)
    return float(f"{h}.{i}")


# --------------------------------------------------------------------- landmarks
def _landmarks(skeleton: Skeleton) -> dict:
    lm = skeleton.metadata.get("landmarks", {})
    if not isinstance(lm, dict):
        raise ValueError("skeleton.metadata['landmarks'] must be a dict name -> [segment, xyz]")
    return lm


def landmark_positions(skeleton: Skeleton, pose=None, names=None) -> dict:
    """World positions of the skeleton's landmarks in a pose or over a motion.

    Parameters
    ----------
    skeleton : Skeleton
        With ``metadata["landmarks"]``: name -> ``[segment, [x, y, z]]`` (local, metres).
    pose : Pose, Motion or (rotations, root_translation), optional
        Any state :func:`~fauna_nb.model.kinematics.forward_kinematics`
        accepts. Default: the rest pose.
    names : iterable of str, optional
        Landmarks wanted (default all).

    Returns
    -------
    dict
        name -> ndarray ``(3,)`` for one pose or ``(n_frames, 3)`` for a
        motion, metres, world frame.
    """
    check_skeleton(skeleton)
    lm = _landmarks(skeleton)
    names = list(lm) if names is None else list(names)
    missing = [n for n in names if n not in lm]
    if missing:
        raise ValueError(
            f"skeleton {skeleton.name!r} has no landmark(s) {missing}; it has {sorted(lm)}"
        )
    if pose is None:
        pose = Pose.rest(skeleton)
    world = forward_kinematics(skeleton, pose)
    out = {}
    for n in names:
        seg, p = lm[n]
        m = world[..., skeleton.index(seg), :, :]
        out[n] = m[..., :3, :3] @ np.asarray(p, dtype=float) + m[..., :3, 3]
    return out


def _contacts(skeleton: Skeleton) -> list[str]:
    return list(skeleton.metadata.get("ground_contacts", []))


def withers_height(skeleton: Skeleton, pose=None, *, ground="plane"):
    """Height of the withers above the ground, by forward kinematics.

    Parameters
    ----------
    skeleton : Skeleton
        Must have a ``"withers"`` landmark (the horse does).
    pose : Pose, Motion or (rotations, root_translation), optional
        Default: the rest pose.
    ground : "plane", "hooves" or float
        ``"plane"`` (default): the world ground plane Y = 0. ``"hooves"``:
        the lowest ground-contact landmark in the same frame. A number: that
        Y, metres.

    Returns
    -------
    float or ndarray
        Metres; a float for one pose, ``(n_frames,)`` for a motion.
    """
    check_skeleton(skeleton)
    name = skeleton.metadata.get("withers_landmark", "withers")
    if name not in _landmarks(skeleton):
        raise ValueError(f"skeleton {skeleton.name!r} has no {name!r} landmark")
    ground_of = _ground_level(skeleton, ground)
    pos = landmark_positions(skeleton, pose)
    h = pos[name][..., 1] - ground_of(pos)
    return float(h) if np.ndim(h) == 0 else h


def _ground_level(skeleton, ground):
    """A function of the landmark positions giving the ground's Y (validated up front)."""
    if isinstance(ground, str):
        if ground == "plane":
            return lambda pos: 0.0
        if ground == "hooves":
            contacts = _contacts(skeleton)
            if not contacts:
                raise ValueError(f"skeleton {skeleton.name!r} lists no ground_contacts")
            return lambda pos: np.min([pos[c][..., 1] for c in contacts], axis=0)
        raise ValueError(f"ground must be 'plane', 'hooves' or a number, got {ground!r}")
    y = float(_finite(ground, "ground"))
    return lambda pos: y


def _finite(value, what):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{what} must be a number, got {type(value).__name__}")
    if not np.isfinite(value):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return float(value)


# --------------------------------------------------------------------- standing
def _with_root_transform(skeleton: Skeleton, R: np.ndarray, t: np.ndarray) -> Skeleton:
    """Pre-multiply the root's rest transform by the world transform ``[R | t]``."""
    root = skeleton.root
    R0 = matrix_from_euler(np.asarray(root.rest_rotation), skeleton.euler_sequence)
    t0 = np.asarray(root.rest_translation)
    euler = euler_from_matrix(R @ R0, skeleton.euler_sequence)
    segs = list(skeleton.segments)
    segs[0] = dataclasses.replace(
        root, rest_rotation=tuple(euler), rest_translation=tuple(R @ t0 + t)
    )
    return skeleton.replace_segments(segs, metadata=copy.deepcopy(skeleton.metadata))


def stand_on_ground(skeleton: Skeleton, *, level: bool = True) -> Skeleton:
    """Re-stand a skeleton so its ground contacts rest on the plane Y = 0.

    The contacts listed in ``metadata["ground_contacts"]`` are fitted with a
    plane (least squares); with ``level=True`` the model is turned about a
    horizontal axis through the world origin (pitch and roll, never yaw) so
    that plane is level. Then it is shifted vertically so the lowest contact
    is at Y = 0. A skeleton without contacts is returned unchanged.

    Levelling turns the hooves with the body, so when the contacts were not
    coplanar (say, after lengthening only the forelegs) each hoof ends up
    tilted by the pitch angle and its toe and heel differ in height by a few
    millimetres. :func:`apply_conformation` avoids this by levelling with the
    hind legs instead.

    Parameters
    ----------
    skeleton : Skeleton
    level : bool, optional
        Allow the pitch/roll correction (default True); False only shifts.

    Returns
    -------
    Skeleton
    """
    check_skeleton(skeleton)
    contacts = _contacts(skeleton)
    if not contacts:
        return skeleton
    pts = np.array(list(landmark_positions(skeleton, None, contacts).values()))
    if level and len(pts) >= 3:
        centred = pts - pts.mean(axis=0)
        _, sv, vt = np.linalg.svd(centred)
        normal = vt[2]
        if sv[1] > 1e-9:  # not collinear
            if normal[1] < 0:
                normal = -normal
            axis = np.cross(normal, [0.0, 1.0, 0.0])
            s = np.linalg.norm(axis)
            angle = np.arctan2(s, normal[1])
            if angle > 1e-12:
                R = matrix_from_axis_angle(axis / s, angle)
                skeleton = _with_root_transform(skeleton, R, np.zeros(3))
                pts = pts @ R.T
    dy = -float(pts[:, 1].min())
    if dy != 0.0:
        skeleton = _with_root_transform(skeleton, np.eye(3), np.array([0.0, dy, 0.0]))
    return skeleton


# --------------------------------------------------------------------- scaling
def _scale_metadata_landmarks(meta: dict, scale_of) -> dict:
    """Copy of ``meta`` with each landmark's local point scaled by ``scale_of(segment)``."""
    meta = copy.deepcopy(meta)
    lm = meta.get("landmarks")
    if isinstance(lm, dict):
        for name, (seg, p) in lm.items():
            s = scale_of(seg)
            if s is not None:
                lm[name] = [seg, [float(v) for v in np.asarray(p, dtype=float) * s]]
    return meta


def scale_uniform(skeleton: Skeleton, factor: float) -> Skeleton:
    """Scale every length, offset, bone volume and landmark by one factor.

    The scaling is about the world origin, so a model standing on Y = 0 still
    stands on it. Rest rotations (the shape of the posture) are unchanged.

    Parameters
    ----------
    skeleton : Skeleton
    factor : float
        Multiplier of every length, > 0.

    Returns
    -------
    Skeleton
        A new skeleton; ``skeleton`` is unchanged.
    """
    check_skeleton(skeleton)
    f = _check_factor(factor, "factor")
    segs = []
    for s in skeleton.segments:
        segs.append(
            dataclasses.replace(
                s,
                rest_translation=tuple(np.asarray(s.rest_translation) * f),
                length=s.length * f,
                volume=None if s.volume is None else s.volume.scaled(f),
            )
        )
    meta = _scale_metadata_landmarks(skeleton.metadata, lambda seg: f)
    return skeleton.replace_segments(segs, metadata=meta)


def _segment_names(skeleton: Skeleton, segment_names) -> list[str]:
    names = getattr(segment_names, "segments", segment_names)
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, Iterable):
        raise TypeError(
            f"segment_names must be a sequence of segment names, got {type(segment_names).__name__}"
        )
    names = [skeleton.segments[n].name if isinstance(n, (int, np.integer)) else n for n in names]
    if not names:
        raise ValueError("segment_names is empty; name at least one segment")
    unknown = [n for n in names if n not in skeleton]
    if unknown:
        raise ValueError(f"no segment(s) {unknown} in skeleton {skeleton.name!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"segment_names has repeats: {names}")
    return names


def scale_supersegment(
    skeleton: Skeleton,
    segment_names,
    factor: float,
    *,
    radius_factor: float = 1.0,
    keep_on_ground: bool = True,
) -> Skeleton:
    """Stretch some segments (typically a supersegment chain) along their long axes.

    Each named segment's local space is scaled by ``diag(radius_factor,
    radius_factor, factor)``: its length, the along-axis (local z) component
    of each child's rest translation and of each landmark on it scale by
    ``factor``; the across-axis components and the bone-volume radii scale by
    ``radius_factor``. A chain child at ``(0, 0, L)`` therefore moves to
    ``(0, 0, factor * L)``, and everything distal moves with it. Rest
    rotations do not change.

    Parameters
    ----------
    skeleton : Skeleton
    segment_names : sequence of str, or an object with a ``segments`` attribute
        The segments to stretch (e.g. ``["LF_elbow", "LF_carpus"]`` or a
        supersegment). Several chains at once are fine.
    factor : float
        Length factor, > 0.
    radius_factor : float, optional
        Thickness factor, > 0 (default 1: longer bones, not thicker).
    keep_on_ground : bool, optional
        Shift the model vertically afterwards so its lowest ground contact is
        at Y = 0 (default True; only affects skeletons with ground contacts).
        The model is not pitched: after lengthening only the forelegs, the
        hind hooves are left above the ground. Use :func:`stand_on_ground`
        to level it.

    Returns
    -------
    Skeleton

    Raises
    ------
    ValueError
        Unknown or repeated names, an empty selection, or a factor <= 0.
    """
    check_skeleton(skeleton)
    names = set(_segment_names(skeleton, segment_names))
    f = _check_factor(factor, "factor")
    rf = _check_factor(radius_factor, "radius_factor")
    local = np.array([rf, rf, f])
    segs = []
    for s in skeleton.segments:
        changes = {}
        if s.parent in names:
            changes["rest_translation"] = tuple(np.asarray(s.rest_translation) * local)
        if s.name in names:
            changes["length"] = s.length * f
            if s.volume is not None:
                changes["volume"] = s.volume.scaled(rf)
        segs.append(dataclasses.replace(s, **changes) if changes else s)
    meta = _scale_metadata_landmarks(skeleton.metadata, lambda seg: local if seg in names else None)
    out = skeleton.replace_segments(segs, metadata=meta)
    return stand_on_ground(out, level=False) if keep_on_ground else out


def scale_bone_volumes(skeleton: Skeleton, segment_names, factor: float) -> Skeleton:
    """Scale only the bone-volume radii of some segments (girth, bone substance).

    Parameters
    ----------
    skeleton : Skeleton
    segment_names : sequence of str
    factor : float
        Multiplier of the radii, > 0; lengths and offsets stay.

    Returns
    -------
    Skeleton
        A new skeleton; ``skeleton`` is unchanged.
    """
    check_skeleton(skeleton)
    names = set(_segment_names(skeleton, segment_names))
    f = _check_factor(factor, "factor")
    segs = [
        dataclasses.replace(s, volume=s.volume.scaled(f))
        if s.name in names and s.volume is not None
        else s
        for s in skeleton.segments
    ]
    return skeleton.replace_segments(segs, metadata=copy.deepcopy(skeleton.metadata))


_UNITS = {"m": "m", "metres": "m", "meters": "m", "hands": "hands", "hh": "hands"}


def scale_to_withers(skeleton: Skeleton, height, unit: str = "m") -> Skeleton:
    """Scale a skeleton uniformly so its withers stand ``height`` above the ground.

    Parameters
    ----------
    skeleton : Skeleton
        With a ``"withers"`` landmark (and, for a horse, hoof ground contacts).
    height : float or str
        Target withers height: metres for ``unit="m"``, or hands in ``H.I``
        notation for ``unit="hands"`` (``15.2`` = 15 hands 2 inches = 1.5748 m;
        ``14`` = 14 hands = 1.4224 m).
    unit : {"m", "hands"}
        Unit of ``height`` (``"metres"``, ``"meters"``, ``"hh"`` also accepted).

    Returns
    -------
    Skeleton
        Every length, offset, bone volume and landmark scaled by the same
        factor; the hooves stay on Y = 0. Measured at rest from the lowest hoof.

    Raises
    ------
    ValueError
        Unknown unit, a height that is not > 0 (or bad hands notation), or a
        skeleton without a withers landmark.
    """
    check_skeleton(skeleton)
    if unit not in _UNITS:
        raise ValueError(f"unit must be 'm' or 'hands', got {unit!r}")
    if _UNITS[unit] == "hands":
        target = hands_to_metres(height)
    else:
        if isinstance(height, str):
            raise TypeError(f"height in metres must be a number, got {height!r}")
        target = _check_height(height, "height")
    skeleton = stand_on_ground(skeleton, level=False)
    current = withers_height(skeleton, ground="hooves" if _contacts(skeleton) else "plane")
    if not current > 0:
        raise ValueError(f"the skeleton's withers are not above the ground ({current:.3f} m)")
    return scale_uniform(skeleton, target / current)


# --------------------------------------------------------------------- conformation
@dataclass(frozen=True)
class Conformation:
    """Breed-type proportions, relative to the generic 15.2-hand riding horse.

    The factors are applied before the model is scaled to ``withers_height``,
    so they describe shape, not size.

    Parameters
    ----------
    name : str
    withers_height : float
        Typical adult (or, for a yearling, current) withers height, metres.
    leg : float
        Length of the free limb below the trunk (fore: radius to P2; hind:
        tibia to P2); the hind factor is adjusted so both ends of the horse
        rise by the same amount.
    neck : float
        Length of the cervical vertebrae.
    body : float
        Length of the thoracolumbar column and sacrum.
    head : float
        Size of the head (skull, jaw, eyes, ears, nose; isotropic).
    girth : float
        Radii of the trunk, neck and upper-limb volumes (depth and width);
        the trunk landmarks (withers, croup, points of hip) and the lateral
        offsets of the scapulae and hips move out with it.
    bone : float
        Radii of the lower-limb volumes ("bone" as horsemen say).
    hoof : float
        Size of the hooves (P3; isotropic).
    source : str
        Where the height comes from.
    """

    name: str
    withers_height: float
    leg: float = 1.0
    neck: float = 1.0
    body: float = 1.0
    head: float = 1.0
    girth: float = 1.0
    bone: float = 1.0
    hoof: float = 1.0
    source: str = ""

    def __post_init__(self):
        for f in ("withers_height", "leg", "neck", "body", "head", "girth", "bone", "hoof"):
            _check_factor(getattr(self, f), f"Conformation.{f}")


#: Conformation presets. Heights are typical values quoted by breed societies
#: and breed references (rounded to a whole inch); the proportion factors are
#: this project's judgement of each type's build relative to the generic
#: riding horse and are meant as starting points, to be refined on video.
CONFORMATIONS: dict[str, Conformation] = {
    "pony": Conformation(
        "pony", hands_to_metres(12.2), leg=0.90, neck=0.90, body=1.04, head=1.08, girth=1.10,
        bone=1.10, hoof=1.0,
        source="12.2 hh (1.27 m): a mid-size riding pony; FEI ponies are at most 148 cm "
        "(14.2 hh), Welsh Section A ponies at most 12 hh. Shorter legs and neck, "
        "deeper body, relatively larger head and more bone.",
    ),
    "arabian_yearling": Conformation(
        "arabian_yearling", hands_to_metres(13.3), leg=1.08, neck=0.95, body=0.92, head=1.02,
        girth=0.85, bone=0.85, hoof=0.92,
        source="13.3 hh (1.40 m): adult Arabians are commonly 14.1-15.1 hh and yearlings "
        "stand at roughly 90 percent of adult height. Long legs and a short back "
        "(Arabians often have 17 thoracic / 5 lumbar vertebrae; the count is kept "
        "and the column shortened), narrow, light-boned body.",
    ),
    "warmblood": Conformation(
        "warmblood", hands_to_metres(16.2), leg=1.02, neck=1.05, body=1.02, head=1.0,
        girth=1.05, bone=1.05, hoof=1.0,
        source="16.2 hh (1.68 m): sport warmbloods (Hanoverian, KWPN, Holsteiner) are "
        "commonly 16-17 hh. Slightly longer neck and leg, a little more substance.",
    ),
    "percheron": Conformation(
        "percheron", hands_to_metres(17.0), leg=0.92, neck=0.95, body=1.06, head=1.05,
        girth=1.25, bone=1.30, hoof=1.15,
        source="17.0 hh (1.73 m): Percherons are commonly 16.2-17.3 hh. Draft build: "
        "short legs relative to a deep, wide, long body, heavy bone and big feet.",
    ),
}


def _group_names(skeleton: Skeleton, *groups: str) -> list[str]:
    return [s.name for s in skeleton.segments if s.group in groups]


def _level_with_hind_legs(sk: Skeleton, hind: list[str]) -> Skeleton:
    """Stretch the hind lower legs so the hind hooves are level with the fore hooves.

    Changing body or leg proportions leaves the two ends of the horse at
    slightly different heights; correcting with the legs (not by pitching the
    whole horse) keeps every hoof flat on the ground.
    """
    pos = landmark_positions(sk, None, _contacts(sk))
    fore = np.mean([p[1] for n, p in pos.items() if n[1] == "F"])
    back = np.mean([p[1] for n, p in pos.items() if n[1] == "H"])
    world = rest_world(sk)
    drop = world[sk.index("LH_stifle"), 1, 3] - world[sk.index("LH_coffin"), 1, 3]
    k = 1.0 + (back - fore) / drop
    if abs(k - 1.0) < 1e-15:
        return sk
    return scale_supersegment(sk, hind, k, keep_on_ground=False)


def apply_conformation(skeleton: Skeleton, name: str) -> Skeleton:
    """Give a horse the proportions and typical height of a breed type.

    Parameters
    ----------
    skeleton : Skeleton
        A horse (``metadata["species"] == "horse"``), usually ``horse()``.
        The factors multiply its current proportions.
    name : {"pony", "arabian_yearling", "warmblood", "percheron"}
        A key of :data:`CONFORMATIONS` (or a :class:`Conformation`).

    Returns
    -------
    Skeleton
        Standing square on Y = 0 with withers at the conformation's height;
        ``metadata["conformation"]`` records the name.

    Raises
    ------
    ValueError
        Unknown conformation, or a skeleton that is not a horse.
    """
    check_skeleton(skeleton)
    if isinstance(name, Conformation):
        c = name
    else:
        if name not in CONFORMATIONS:
            raise ValueError(
                f"unknown conformation {name!r}; choose one of {sorted(CONFORMATIONS)}"
            )
        c = CONFORMATIONS[name]
    if skeleton.metadata.get("species") != "horse":
        raise ValueError(
            f"apply_conformation needs a horse skeleton (metadata species 'horse'), "
            f"got {skeleton.metadata.get('species')!r}"
        )
    sk = skeleton
    fore = [f"{s}F_{j}" for s in "LR" for j in ("elbow", "carpus", "fetlock", "pastern")]
    hind = [f"{s}H_{j}" for s in "LR" for j in ("stifle", "hock", "fetlock", "pastern")]
    # legs: equal rise fore and hind, so the back stays level
    world = rest_world(sk)
    joints = {n: world[i, :3, 3] for i, n in enumerate(sk.names)}
    drop_f = joints["LF_elbow"][1] - joints["LF_coffin"][1]
    drop_h = joints["LH_stifle"][1] - joints["LH_coffin"][1]
    leg_h = 1.0 + (c.leg - 1.0) * drop_f / drop_h
    sk = scale_supersegment(sk, fore, c.leg, radius_factor=c.bone, keep_on_ground=False)
    sk = scale_supersegment(sk, hind, leg_h, radius_factor=c.bone, keep_on_ground=False)
    hooves = [f"{leg}_coffin" for leg in ("LF", "RF", "LH", "RH")]
    sk = scale_supersegment(sk, hooves, c.hoof, radius_factor=c.hoof, keep_on_ground=False)
    sk = scale_supersegment(sk, _group_names(sk, "cervical"), c.neck, keep_on_ground=False)
    body = _group_names(sk, "thoracic", "lumbar", "pelvis")
    sk = scale_supersegment(sk, body, c.body, keep_on_ground=False)
    head = _group_names(sk, "head", "soft")
    sk = scale_supersegment(sk, head, c.head, radius_factor=c.head, keep_on_ground=False)
    upper = [f"{s}F_{j}" for s in "LR" for j in ("scapula", "shoulder")] + ["LH_hip", "RH_hip"]
    trunk = _group_names(sk, "thoracic", "lumbar", "pelvis", "cervical")
    sk = scale_bone_volumes(sk, trunk + upper, c.girth)
    # the top line (withers, croup, points of hip) rises and widens with the girth
    body_set = set(body)
    across = np.array([c.girth, c.girth, 1.0])
    meta = _scale_metadata_landmarks(sk.metadata, lambda seg: across if seg in body_set else None)
    # ... and the limbs stand wider: lateral (local x) offsets of scapulae and hips
    roots = {"LF_scapula", "RF_scapula", "LH_hip", "RH_hip"}
    segs = [
        dataclasses.replace(
            s, rest_translation=(s.rest_translation[0] * c.girth, *s.rest_translation[1:])
        )
        if s.name in roots
        else s
        for s in sk.segments
    ]
    sk = sk.replace_segments(segs, metadata=meta)
    sk = _level_with_hind_legs(sk, hind)
    sk = stand_on_ground(sk, level=False)
    sk = scale_to_withers(sk, c.withers_height)
    meta = copy.deepcopy(sk.metadata)
    meta["conformation"] = c.name
    return sk.replace_segments(sk.segments, metadata=meta)

