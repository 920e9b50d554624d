"""The generic horse: 83 segments, standing square, a 15.2-hand riding horse.

The hierarchy follows Table 3.1 of the fauna paper: 78 segments based on the
skeleton and 5 soft-tissue segments, with the first lumbar vertebra ``L1`` as
the root.

=================  =====  ==========================================================
group              count  segments (proximal -> distal)
=================  =====  ==========================================================
``lumbar``         6      ``L1`` (root) -> ``L2`` -> ... -> ``L6`` (caudally)
``pelvis``         1      ``pelvis`` (sacrum and os coxae), child of ``L6``
``caudal``         18     ``Cd1`` -> ... -> ``Cd18``, ``Cd1`` child of ``pelvis``
``thoracic``       18     ``T18`` -> ... -> ``T1`` (cranially), ``T18`` child of ``L1``
``cervical``       7      ``C7`` -> ... -> ``C1``, ``C7`` child of ``T1``
``head``           2      ``skull`` (child of ``C1``), ``jaw`` (child of ``skull``)
``soft``           5      ``L_eye``, ``R_eye``, ``L_ear``, ``R_ear``, ``nose`` (all
                          children of ``skull``)
``LF``, ``RF``     7+7    ``scapula`` (child of ``T6``), ``shoulder`` (humerus),
                          ``elbow`` (radius/ulna), ``carpus`` (carpus + metacarpus),
                          ``fetlock`` (P1), ``pastern`` (P2), ``coffin`` (P3 and hoof)
``LH``, ``RH``     6+6    ``hip`` (femur, child of ``pelvis``), ``stifle`` (tibia),
                          ``hock`` (tarsus + metatarsus), ``fetlock``, ``pastern``,
                          ``coffin``
=================  =====  ==========================================================

A segment is named for the joint at its proximal end: the joint angle of
``LF_fetlock`` is the fore fetlock angle. The scapula has no true joint with
the trunk (it is held by muscle); its "joint" is the top of its dorsal border.

Frames and world at rest
------------------------
The horse faces world +X, Y is up, and (the world being right-handed) its
right side faces the camera (+Z): the right limbs are at +Z, the left ones at -Z,
as for a real horse moving left to right across a video. The ground is Y = 0;
the soles of the four hooves touch it. Each segment's local z axis is its long
axis (joint -> distal end).
Its local x axis is world +Z (the horse's right) made perpendicular to z, and
``y = z x x``. So for every segment, rotation about local X is flexion or
extension in the sagittal plane, positive counterclockwise in a side view from
the right (from the camera): it swings the distal end of a limb segment
cranially, of a neck vertebra dorsally (up and back), of a lumbar or tail
vertebra ventrally. Local +y is ventral for cranially pointing segments (thoracic,
cervical, head), dorsal for caudally pointing ones (lumbar, pelvis, tail) and
caudal (palmar/plantar) for limb segments that point down. The limbs
converge slightly from shoulder and stifle to hoof, so their x axes are
within a few degrees of world +Z; the ears' x axes are tilted (they point up
and out) and the eyes share the skull's orientation.

A chain child sits at ``(0, 0, parent.length)`` in its parent's frame. The
exceptions are anatomical: ``T18`` starts at ``L1``'s joint (the thoracolumbar
junction, the root's origin) and runs the other way; the scapulae hang off
``T6`` with a dorsal and lateral offset; the hips (acetabula) sit ventral,
caudal and lateral of the lumbosacral joint; the jaw, eyes, ears and nose are
placed on the skull.

Proportions
-----------
Figures are rounded values for a 500 kg, 1.57 m (15.2 hh) riding horse,
chosen to lie inside the ranges quoted in veterinary anatomy and conformation
texts; they are not the measurements of one specimen. Lengths are joint
centre to joint centre, metres:

* scapula 0.42 (bone and cartilage, sloping about 52 degrees), humerus 0.30
  (about 55 degrees), radius 0.35, fore cannon 0.29 (carpus ~0.06 plus
  metacarpus ~0.23), P1 0.08, P2 0.05; the pastern axis slopes 57 degrees.
* femur 0.40, tibia 0.37 (about 62 degrees to the horizontal), hind cannon
  0.37 (tarsus ~0.09 plus metatarsus ~0.28), P1 0.08, P2 0.05.
* P3 runs on along the hoof-pastern axis from the coffin joint (about 5 cm
  up) to the ground; the toe lies 7.5 cm ahead of and the heel 4.5 cm behind
  the coffin joint.
* thoracic vertebrae 0.045 each (0.81 m), lumbar 0.055 each (0.33 m), so the
  thoracolumbar column is 1.14 m; sacrum 0.24 m.
* neck C7..C1 0.09, 0.11, 0.12, 0.125, 0.13, 0.16 (the axis, longest), 0.09:
  0.825 m in an S-curve, low at the thoracic inlet and high at the poll.
* head 0.56 m poll to muzzle, carried about 50 degrees below horizontal.
* tail Cd1..Cd18 shortening linearly from 0.048 to 0.018 m (0.59 m dock),
  arching from the croup and hanging down.

This puts the elbow at about 0.82 m (about half the withers height, the
classic "depth of body equals length of leg"), the shoulder joint at about
1.06 m, the stifle at about 0.86 m, the hock at 0.54 m, and the hooves about
1.1 m apart fore to hind. Left-right the fore hooves are 0.26 m apart and the hind
hooves 0.26 m, the shoulders 0.38 m and the stifles 0.36 m.

The spine axis runs a little (about 5 cm) below the anatomical vertebral
bodies so that the trunk's ellipsoids, which are centred on the segment axes,
fill the body from the belly (about 0.95 m) to the top line (about 1.55 m);
the withers landmark carries the true withers height (1.57 m).

Bone volumes
------------
Capsules for the long bones and the tail, ellipsoids for vertebrae (trunk and
neck), the scapula, the thigh, the head and the soft tissue. The thoracic
ellipsoids have half-depth 0.30 m and half-width 0.25 m, so the trunk occludes
the far legs in a side view.

Landmarks
---------
``skeleton.metadata["landmarks"]`` maps a name to ``[segment, [x, y, z]]``
(local coordinates, metres): ``withers``, ``sacrum`` (tuber sacrale, top of
the croup), ``tail_head``, ``poll``, ``nose_tip``, ``L_tuber_coxae`` /
``R_tuber_coxae`` (points of hip), ``L_tuber_ischii`` / ``R_tuber_ischii``
(points of buttock), ``LF_point_of_shoulder`` / ``RF_point_of_shoulder``, and
for each hoof ``<leg>_toe`` and ``<leg>_heel`` (ground contact, on the
``<leg>_coffin`` segment). ``metadata["ground_contacts"]`` lists the eight
hoof contact landmarks.
"""

from __future__ import annotations

import copy
import functools

import numpy as np

from ..kinematics import forward_kinematics
from ..motion import Pose
from ..rotations import euler_from_matrix
from ..skeleton import BoneVolume, Segment, Skeleton

__all__ = ["horse", "BASE_WITHERS_HEIGHT", "FORELEG_JOINTS", "HINDLEG_JOINTS", "LEGS"]

#: Withers height of the generic model as built, metres (15.2 hands is 1.5748 m).
BASE_WITHERS_HEIGHT = 1.57

#: Foreleg segment names without the ``LF_``/``RF_`` prefix, proximal to distal.
FORELEG_JOINTS = ("scapula", "shoulder", "elbow", "carpus", "fetlock", "pastern", "coffin")
#: Hindleg segment names without the ``LH_``/``RH_`` prefix, proximal to distal.
HINDLEG_JOINTS = ("hip", "stifle", "hock", "fetlock", "pastern", "coffin")
#: The four legs.
LEGS = ("LF", "RF", "LH", "RH")

_LATERAL = np.array([0.0, 0.0, 1.0])

# Hoof contact geometry (metres): toe ahead of / heel behind the coffin joint.
_TOE_AHEAD = 0.075
_HEEL_BEHIND = 0.045
_PASTERN_SLOPE = 57.0  # degrees below horizontal, hoof-pastern axis


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    if n == 0:
        raise ValueError("zero-length direction")
    return v / n


def _frame(direction) -> np.ndarray:
    """World rotation (columns x, y, z) of a segment whose long axis is ``direction``."""
    z = _unit(direction)
    x = _LATERAL - np.dot(_LATERAL, z) * z
    x = _unit(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _dir(angle_deg: float) -> np.ndarray:
    """Unit vector in the XY (sagittal) plane at ``angle_deg`` from +X (counterclockwise)."""
    a = np.radians(angle_deg)
    return np.array([np.cos(a), np.sin(a), 0.0])


def _step(p, length: float, angle_deg: float, z_next: float | None = None) -> np.ndarray:
    """Point ``length`` away from ``p``, heading ``angle_deg`` in side view, ending at ``z_next``.

    The 3D distance is exactly ``length``; the lateral change is absorbed.
    """
    p = np.asarray(p, dtype=float)
    dz = 0.0 if z_next is None else z_next - p[2]
    planar = np.sqrt(length**2 - dz**2)
    return p + planar * _dir(angle_deg) + np.array([0.0, 0.0, dz])


class _Builder:
    """Collects segments in world coordinates, then converts to parent frames."""

    def __init__(self):
        self.order: list[str] = []
        self.spec: dict[str, dict] = {}

    def add(self, name, parent, group, joint, end=None, *, direction=None, length=None,
            volume=None, chain=False):
        joint = np.asarray(joint, dtype=float)
        if end is not None:
            end = np.asarray(end, dtype=float)
            direction = end - joint
            if length is None:
                length = float(np.linalg.norm(direction))
        self.order.append(name)
        self.spec[name] = dict(parent=parent, group=group, joint=joint, R=_frame(direction),
                               length=float(length), volume=volume, chain=chain)
        return joint + float(length) * _unit(direction)

    def chain(self, names, parent, group, start, lengths, angles, volumes, z=0.0):
        """A linear chain in a parasagittal plane; returns the end point."""
        p = np.asarray(start, dtype=float)
        for k, (n, L, a, v) in enumerate(zip(names, lengths, angles, volumes, strict=True)):
            q = _step(p, L, a, z)
            self.add(n, parent if k == 0 else names[k - 1], group, p, q, length=float(L),
                     volume=v, chain=k > 0)
            p = q
        return p

    def world(self, name):
        s = self.spec[name]
        return s["joint"], s["R"]

    def segments(self) -> list[Segment]:
        out = []
        for name in self.order:
            s = self.spec[name]
            if s["parent"] is None:
                Rl, tl = s["R"], s["joint"]
            else:
                p = self.spec[s["parent"]]
                Rl = p["R"].T @ s["R"]
                tl = p["R"].T @ (s["joint"] - p["joint"])
                if s["chain"]:
                    # exactly on the parent's axis end (removes rounding noise)
                    tl = np.array([0.0, 0.0, p["length"]])
            tl = np.where(np.abs(tl) < 1e-12, 0.0, tl)
            euler = euler_from_matrix(Rl, "XYZ")
            euler = np.where(np.abs(euler) < 1e-12, 0.0, euler)
            out.append(Segment(name, s["parent"], tuple(tl), tuple(euler), s["length"],
                               s["group"], s["volume"], None))
        return out


def _ell(rx, ry, start=0.0, end=1.0) -> BoneVolume:
    return BoneVolume("ellipsoid", float(rx), float(ry), float(start), float(end))


def _cap(r, start=0.0, end=1.0) -> BoneVolume:
    return BoneVolume("capsule", float(r), float(r), float(start), float(end))


@functools.lru_cache(maxsize=1)
def _base() -> Skeleton:
    """The generic horse, built once (segments are immutable; copy the metadata)."""
    return _build_base()


def _build_base() -> Skeleton:
    b = _Builder()

    # ---- lumbar: L1 (root) at the thoracolumbar junction, running caudally, rising gently
    lumbar = [f"L{i}" for i in range(1, 7)]
    root_joint = np.array([0.0, 1.28, 0.0])
    lumbo_sacral = b.chain(
        lumbar, None, "lumbar", root_joint, [0.055] * 6, [177.0] * 6,
        [_ell(0.24, 0.26, -1.3, 2.3)] * 6,
    )
    # ---- pelvis (sacrum), nearly level, to the first caudal vertebra
    sacrum_end = _step(lumbo_sacral, 0.24, 178.0, 0.0)
    b.add("pelvis", "L6", "pelvis", lumbo_sacral, sacrum_end, length=0.24,
          volume=_ell(0.25, 0.26, -0.1, 1.6), chain=True)
    # ---- tail: shortening vertebrae, arching down from the croup
    tail = [f"Cd{i}" for i in range(1, 19)]
    t = np.arange(18) / 17.0
    tail_len = 0.048 - 0.030 * t
    tail_ang = 200.0 + 68.0 * t**0.5
    tail_rad = 0.045 - 0.027 * t
    b.chain(tail, "pelvis", "caudal", sacrum_end, tail_len, tail_ang,
            [_cap(r) for r in tail_rad])
    b.spec["Cd1"]["chain"] = True

    # ---- thoracic: T18 from the thoracolumbar junction, cranially, descending to the inlet
    thoracic = [f"T{i}" for i in range(18, 0, -1)]
    th_ang = np.linspace(-3.0, -11.0, 18)
    # half-depth 0.30 m, half-width 0.25 m; a little less at the thoracic inlet
    th_ry = np.where(np.arange(18) < 14, 0.30, np.linspace(0.30, 0.24, 18))
    th_rx = np.where(np.arange(18) < 12, 0.25, np.linspace(0.25, 0.20, 18))
    inlet = b.chain(thoracic, "L1", "thoracic", root_joint, [0.045] * 18, th_ang,
                    [_ell(rx, ry, -1.5, 2.5) for rx, ry in zip(th_rx, th_ry, strict=True)])

    # ---- cervical: S-curve from the thoracic inlet up to the poll
    cervical = [f"C{i}" for i in range(7, 0, -1)]
    c_len = [0.09, 0.11, 0.12, 0.125, 0.13, 0.16, 0.09]
    c_ang = [20.0, 35.0, 45.0, 50.0, 50.0, 40.0, 25.0]
    c_ry = [0.20, 0.18, 0.15, 0.13, 0.12, 0.11, 0.10]
    c_rx = [0.17, 0.15, 0.13, 0.11, 0.10, 0.09, 0.09]
    poll_joint = b.chain(cervical, "T1", "cervical", inlet, c_len, c_ang,
                         [_ell(rx, ry, -0.4, 1.4) for rx, ry in zip(c_rx, c_ry, strict=True)])
    b.spec["C7"]["chain"] = True

    # ---- head
    head_dir = _dir(-50.0)
    b.add("skull", "C1", "head", poll_joint, direction=head_dir, length=0.56,
          volume=_ell(0.10, 0.11, 0.0, 1.0), chain=True)
    _, Rs = b.world("skull")
    ventral, lateral = Rs[:, 1], Rs[:, 0]
    along = Rs[:, 2]
    tmj = poll_joint + 0.12 * along + 0.07 * ventral
    chin = poll_joint + 0.52 * along + 0.05 * ventral
    b.add("jaw", "skull", "head", tmj, chin, volume=_ell(0.08, 0.07, 0.0, 1.0))
    b.add("nose", "skull", "soft", poll_joint + 0.50 * along + 0.01 * ventral,
          direction=along, length=0.06, volume=_ell(0.05, 0.045, 0.0, 1.0))
    for side, s in (("L", -1.0), ("R", 1.0)):
        eye = poll_joint + 0.19 * along - 0.02 * ventral + s * 0.085 * lateral
        b.add(f"{side}_eye", "skull", "soft", eye, direction=along, length=0.05,
              volume=_ell(0.025, 0.025, 0.0, 1.0))
    for side, s in (("L", -1.0), ("R", 1.0)):
        base = poll_joint + 0.03 * along - 0.08 * ventral + s * 0.05 * lateral
        b.add(f"{side}_ear", "skull", "soft", base, direction=(0.25, 0.95, s * 0.25), length=0.15,
              volume=_ell(0.035, 0.025, 0.0, 1.0))

    # ---- forelegs: scapula hangs from T6 near the withers
    for side, s in (("L", -1.0), ("R", 1.0)):
        names = [f"{side}F_{j}" for j in FORELEG_JOINTS]
        top = np.array([0.54, 1.38, s * 0.08])
        pts = [top]
        zs = [s * 0.19, s * 0.17, s * 0.14, s * 0.13, s * 0.13, s * 0.13]
        fore_len = [0.42, 0.30, 0.35, 0.29, 0.08, 0.05]
        fore_ang = [-52.0, 235.0, 270.0, 270.0, -_PASTERN_SLOPE, -_PASTERN_SLOPE]
        for L, a, z in zip(fore_len, fore_ang, zs, strict=True):
            pts.append(_step(pts[-1], L, a, z))
        vols = [_ell(0.05, 0.11, 0.0, 1.0), _cap(0.075), _cap(0.055), _cap(0.035), _cap(0.032),
                _cap(0.036)]
        for k in range(6):
            b.add(names[k], "T6" if k == 0 else names[k - 1], f"{side}F", pts[k], pts[k + 1],
                  length=fore_len[k], volume=vols[k], chain=k > 0)
        _add_hoof(b, names[6], names[5], f"{side}F", pts[6])

    # ---- hindlegs: from the acetabula on the pelvis
    for side, s in (("L", -1.0), ("R", 1.0)):
        names = [f"{side}H_{j}" for j in HINDLEG_JOINTS]
        pts = [np.array([-0.55, 1.185, s * 0.12])]
        zs = [s * 0.18, s * 0.14, s * 0.13, s * 0.13, s * 0.13]
        hind_len = [0.40, 0.37, 0.37, 0.08, 0.05]
        hind_ang = [-55.0, 242.0, 270.0, -_PASTERN_SLOPE, -_PASTERN_SLOPE]
        for L, a, z in zip(hind_len, hind_ang, zs, strict=True):
            pts.append(_step(pts[-1], L, a, z))
        vols = [_ell(0.09, 0.15, -0.05, 1.0), _cap(0.07), _cap(0.038), _cap(0.032), _cap(0.036)]
        for k in range(5):
            b.add(names[k], "pelvis" if k == 0 else names[k - 1], f"{side}H", pts[k], pts[k + 1],
                  length=hind_len[k], volume=vols[k], chain=k > 0)
        _add_hoof(b, names[5], names[4], f"{side}H", pts[5])

    skel = Skeleton(b.segments(), name="horse", euler_sequence="XYZ")
    return _with_landmarks(skel, b)


def _add_hoof(b: _Builder, name: str, parent: str, group: str, coffin_joint) -> None:
    """P3 along the hoof-pastern axis, from the coffin joint down to the ground.

    The hoof ellipsoid is centred a little below the coffin joint and sized
    so that its lowest point stays just above the ground.
    """
    h = coffin_joint[1]
    if not 0.02 < h < 0.09:  # pragma: no cover - guards the hand-made geometry
        raise RuntimeError(f"coffin joint of {name} at implausible height {h:.3f} m")
    length = h / np.sin(np.radians(_PASTERN_SLOPE))
    b.add(name, parent, group, coffin_joint, direction=_dir(-_PASTERN_SLOPE), length=length,
          volume=BoneVolume("ellipsoid", 0.06, 0.04, -0.6, 0.9), chain=True)


def _with_landmarks(skel: Skeleton, b: _Builder) -> Skeleton:
    """Attach landmarks (given here in world coordinates at rest) in segment frames."""
    world = forward_kinematics(skel, Pose.rest(skel))
    joint = {n: b.spec[n]["joint"] for n in b.order}

    def local(seg: str, p) -> list:
        m = world[skel.index(seg)]
        q = m[:3, :3].T @ (np.asarray(p, dtype=float) - m[:3, 3])
        return [seg, [float(v) + 0.0 for v in q]]

    t5 = joint["T5"]
    lm: dict[str, list] = {}
    lm["withers"] = local("T6", [t5[0], BASE_WITHERS_HEIGHT, 0.0])
    ls = joint["pelvis"]
    lm["sacrum"] = local("pelvis", [ls[0] - 0.04, BASE_WITHERS_HEIGHT - 0.01, 0.0])
    lm["tail_head"] = local("Cd1", [joint["Cd1"][0], joint["Cd1"][1] + 0.10, 0.0])
    Rs = b.spec["skull"]["R"]
    lm["poll"] = local("skull", joint["skull"] - 0.07 * Rs[:, 1] + 0.02 * Rs[:, 2])
    lm["nose_tip"] = local("nose", joint["nose"] + 0.06 * b.spec["nose"]["R"][:, 2])
    for side, s in (("L", -1.0), ("R", 1.0)):
        lm[f"{side}_tuber_coxae"] = local("pelvis", [ls[0] - 0.13, 1.43, s * 0.25])
        lm[f"{side}_tuber_ischii"] = local("pelvis", [-0.76, 1.22, s * 0.09])
        sh = joint[f"{side}F_shoulder"]
        lm[f"{side}F_point_of_shoulder"] = local(f"{side}F_shoulder", sh + [0.055, -0.01, 0.02 * s])
    contacts = []
    for leg in LEGS:
        c = joint[f"{leg}_coffin"]
        lm[f"{leg}_toe"] = local(f"{leg}_coffin", [c[0] + _TOE_AHEAD, 0.0, c[2]])
        lm[f"{leg}_heel"] = local(f"{leg}_coffin", [c[0] - _HEEL_BEHIND, 0.0, c[2]])
        contacts += [f"{leg}_toe", f"{leg}_heel"]
    meta = {
        "species": "horse",
        "units": "m",
        "landmarks": lm,
        "ground_contacts": contacts,
        "withers_landmark": "withers",
        "conformation": None,
        "source": "fauna_nb generic horse (15.2 hh riding horse), see fauna_nb.model.presets.horse",
    }
    return Skeleton(skel.segments, name=skel.name, euler_sequence=skel.euler_sequence,
                    metadata=meta)


class _DefaultHeight(float):
    """The default withers height; lets :func:`horse` tell "not given" from 1.57."""

    __slots__ = ()

    def __repr__(self) -> str:
        return repr(float(self))


_DEFAULT_HEIGHT = _DefaultHeight(BASE_WITHERS_HEIGHT)


def horse(withers_height: float = _DEFAULT_HEIGHT, *, conformation: str | None = None) -> Skeleton:
    """The generic horse model (83 segments, root ``L1``), standing square.

    Parameters
    ----------
    withers_height : float, optional
        Height of the withers above the ground, metres (default 1.57 m, a
        15.2-hand riding horse). To give hands, use
        ``fauna_nb.model.geometry.hands_to_metres(15.2)``.
    conformation : {"pony", "arabian_yearling", "warmblood", "percheron"}, optional
        Breed-type proportions from
        :data:`fauna_nb.model.geometry.CONFORMATIONS`. The horse then has that
        conformation's typical withers height, unless ``withers_height`` is
        also passed explicitly, in which case it is scaled to that height.

    Returns
    -------
    Skeleton
        83 segments, Euler sequence ``"XYZ"``, no joint limits attached
        (``limits=None``), ``metadata["species"] == "horse"`` and
        ``metadata["landmarks"]`` (see the module docstring). The rest pose
        (all joint angles zero) stands on the ground plane Y = 0, facing +X,
        right side toward +Z (the camera).

    Raises
    ------
    ValueError
        A non-positive or non-finite height, or an unknown conformation.

    Examples
    --------
    >>> from fauna_nb.model.presets import horse
    >>> h = horse()
    >>> h.n_segments, h.root.name
    (83, 'L1')
    """
    from .. import geometry  # geometry imports this module; import late

    explicit = withers_height is not _DEFAULT_HEIGHT
    height = geometry._check_height(withers_height, "withers_height")
    base = _base()
    skel = Skeleton(base.segments, name=base.name, euler_sequence=base.euler_sequence,
                    metadata=copy.deepcopy(base.metadata))
    if conformation is not None:
        skel = geometry.apply_conformation(skel, conformation)
        if explicit:
            skel = geometry.scale_to_withers(skel, height)
    elif height != BASE_WITHERS_HEIGHT:
        skel = geometry.scale_to_withers(skel, height)
    return skel
