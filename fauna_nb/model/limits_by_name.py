"""Joint limits for skeletons from files, inferred from the joint names.

A BVH file carries no joint limits. :func:`limits_by_name` recognises the
anatomical role of a joint from its name in the common naming schemes:

* CMU cgspeed BVH: ``Hips``, ``LeftUpLeg``, ``LeftLeg``, ``LeftFoot``,
  ``LeftToeBase``, ``LeftArm``, ``LeftForeArm``, ``LeftHand``, ``Spine``...
* CMU ASF/AMC names: ``root``, ``lfemur``, ``ltibia``, ``lfoot``, ``ltoes``,
  ``lhumerus``, ``lradius``, ``lwrist``, ``lowerback``, ``thorax``...
  (also raw amc2bvh ``hip``),
* Mixamo ``mixamorig:LeftUpLeg``... and Bandai-Namco/Blender-style
  ``UpperLeg_L``, ``LowerLeg_R``, ``Foot_L``, ``thigh.L``, ``shin.R``...
* the horse preset's names (``LF_elbow``, ``LH_stifle``...),

and gives each recognised joint a generous per-axis Euler range with the
magnitudes of the human (or horse) defaults of :mod:`fauna_nb.model.limits`.
Because the axis signs of a file's joint frames are not known, each range is
made symmetric (``-m .. m`` with ``m`` the larger bound); and a limit that the
given reference pose (e.g. the anchor frame) violates is dropped, so the
limits can never pull a known pose away.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import numpy as np

from .limits import JointLimits, RangeLimit, default_horse_limits, default_human_limits

__all__ = ["ROLES", "joint_role", "limits_by_name", "symmetric_range"]

#: role -> key of :func:`fauna_nb.model.limits.default_human_limits` (Left side)
ROLES = {
    "hip": "LeftUpLeg",
    "knee": "LeftLeg",
    "ankle": "LeftFoot",
    "toe": "LeftToeBase",
    "shoulder": "LeftArm",
    "elbow": "LeftForeArm",
    "wrist": "LeftHand",
    "lowerback": "LowerBack",
    "spine": "Spine",
    "neck": "Neck",
    "head": "Head",
}

# (pattern on the normalised name without side marks, role); first match wins
_RULES = [
    (r"^(up(per)?leg|thigh|femur|upleg)$", "hip"),
    (r"^(leg|lowerleg|shin|tibia|calf|knee|crus)$", "knee"),
    (r"^(foot|ankle)$", "ankle"),
    (r"^(toe|toes|toebase|ball)\d*$", "toe"),
    (r"^(arm|upperarm|uparm|humerus)$", "shoulder"),
    (r"^(forearm|lowerarm|radius|elbow|ulna)$", "elbow"),
    (r"^(hand|wrist)$", "wrist"),
    (r"^(lowerback|abdomen|spine|spine0)$", "lowerback"),
    (r"^(spine[1-9]|chest|upperchest|thorax|upperback)$", "spine"),
    (r"^(neck|neck[1-9]|lowerneck|upperneck)$", "neck"),
    (r"^(head)$", "head"),
]
_PREFIX = re.compile(r"^(mixamorig\d*[:_]|bip\d*[ _]|[a-z0-9]+:)")


def _normalise(name: str) -> tuple[str, str]:
    """(side, core) of a joint name: side 'L', 'R' or ''; core lower case, no separators."""
    n = _PREFIX.sub("", name.strip().lower())
    side = ""
    for pat, s in ((r"^left", "L"), (r"^right", "R"), (r"left$", "L"), (r"right$", "R")):
        if re.search(pat, n):
            side = s
            n = re.sub(pat, "", n)
            break
    if not side:
        m = re.match(r"^(l|r)[_.\s]+(.+)$", n) or re.search(r"^(.+?)[_.\s]+(l|r)$", n)
        if m:
            a, b = m.group(1), m.group(2)
            side, n = (a.upper(), b) if a in ("l", "r") else (b.upper(), a)
    n = re.sub(r"[_.\s\-]", "", n)
    if not side and len(n) > 3 and n[0] in "lr" and _role_of(n[1:]):
        side, n = n[0].upper(), n[1:]  # CMU ASF: lfemur, rtibia...
    return side, n


def _role_of(core: str) -> str | None:
    for pat, role in _RULES:
        if re.match(pat, core):
            return role
    return None


def joint_role(name: str) -> tuple[str, str | None]:
    """Side (``'L'``, ``'R'`` or ``''``) and anatomical role of a joint name (None if unknown).

    >>> joint_role("mixamorig:LeftUpLeg"), joint_role("ltibia"), joint_role("Hips")
    (('L', 'hip'), ('L', 'knee'), ('', None))
    """
    side, core = _normalise(name)
    role = _role_of(core)
    if role in ("hip", "knee", "ankle", "toe", "shoulder", "elbow", "wrist") and not side:
        # limbs need a side; "hip" alone is the pelvis (raw amc2bvh root)
        return "", None
    return side, role


def symmetric_range(limits: JointLimits) -> JointLimits | None:
    """``-m .. m`` per axis with ``m`` the larger bound magnitude of the limit's range
    (None without a range)."""
    if limits.range is None:
        return None
    m = np.maximum(np.abs(limits.range.min), np.abs(limits.range.max))
    return JointLimits(range=RangeLimit(tuple(-m), tuple(m)), note=limits.note)


def limits_by_name(skeleton, reference=None, *, margin: float = np.radians(2.0)) -> dict:
    """Joint limits by segment name, inferred from the names (see the module docstring).

    Parameters
    ----------
    skeleton : Skeleton
    reference : ndarray, shape (n_segments, 3) or (n_frames, n_segments, 3), optional
        Known joint rotations (radians, e.g. the anchor frame's pose): a
        joint's limit is dropped when any of them lies outside it by more than
        ``margin``.
    margin : float
        Radians.

    Returns
    -------
    dict of str to JointLimits
        Only the recognised joints (apply with
        :func:`fauna_nb.model.limits.with_limits`).
    """
    human = default_human_limits()
    horse = default_horse_limits()
    ref = None
    if reference is not None:
        ref = np.asarray(reference, dtype=float)
        ref = ref.reshape(-1, skeleton.n_segments, 3)
    out = {}
    for i, seg in enumerate(skeleton.segments):
        if i == 0:
            continue  # the root is free
        name = seg.name
        if name in horse:
            lim = symmetric_range(horse[name])
        else:
            side, role = joint_role(name)
            if role is None:
                continue
            key = ROLES[role]
            if side == "R":
                key = key.replace("Left", "Right")
            lim = symmetric_range(human[key])
        if lim is None:
            continue
        if ref is not None:
            a = ref[:, i]
            lo = np.asarray(lim.range.min) - margin
            hi = np.asarray(lim.range.max) + margin
            wrapped = (a + np.pi) % (2 * np.pi) - np.pi
            if np.any(wrapped < lo) or np.any(wrapped > hi):
                continue
        out[name] = lim
    return out


def load_limits_json(path, skeleton) -> dict:
    """Joint limits from a JSON file: ``{segment: {"min_deg": [x, y, z], "max_deg": [x, y, z]}}``
    or ``{segment: JointLimits.to_dict()}`` (radians); ``null`` frees a joint.

    Raises
    ------
    ValueError
        Naming the file, for unreadable JSON, unknown segments or bad entries.
    """
    import json

    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read joint limits JSON ({exc})") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: expected an object of segment name -> limits")
    out = {}
    for k, v in data.items():
        if k not in skeleton:
            raise ValueError(f"{path}: no segment named {k!r} in the model")
        try:
            if v is None:
                out[k] = None
            elif isinstance(v, Mapping) and "min_deg" in v:
                out[k] = JointLimits(range=RangeLimit.from_degrees(v["min_deg"], v["max_deg"]),
                                     note=str(v.get("note", "")))
            else:
                out[k] = JointLimits.from_dict(v)
        except (TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"{path}: limits of {k!r}: {exc}") from None
    return out
