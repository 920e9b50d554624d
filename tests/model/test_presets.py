"""The horse preset: the paper's 83 segments, names, frames, proportions and landmarks.

Fixtures build the generic horse at rest (all joint angles zero): a 15.2-hand
riding horse standing square on Y = 0, facing +X, right side toward +Z (the camera).
"""

import json

import numpy as np
import pytest

import fauna_nb
from fauna_nb.model import BoneVolume, Pose, forward_kinematics, segment_endpoints
from fauna_nb.model.geometry import landmark_positions, withers_height
from fauna_nb.model.presets import horse
from fauna_nb.model.presets._horse import FORELEG_JOINTS, HINDLEG_JOINTS

LEGS = ("LF", "RF", "LH", "RH")


@pytest.fixture(scope="module")
def h():
    """The generic horse at its default withers height (1.57 m)."""
    return horse()


@pytest.fixture(scope="module")
def world(h):
    """World transforms of the rest pose, ``(83, 4, 4)``."""
    return forward_kinematics(h, Pose.rest(h))


# ------------------------------------------------------------------ structure
def test_83_segments_root_l1(h):
    assert h.n_segments == 83
    assert h.root.name == "L1"
    assert h.name == "horse"
    assert h.euler_sequence == "XYZ"
    assert h.metadata["species"] == "horse"


@pytest.mark.parametrize(
    "groups, count",
    [
        (("head",), 2),  # skull 2
        (("cervical",), 7),
        (("thoracic",), 18),
        (("lumbar",), 6),
        (("pelvis",), 1),
        (("caudal",), 18),  # coccygeal
        (("LF",), 7),
        (("RF",), 7),
        (("LH",), 6),
        (("RH",), 6),
        (("soft",), 5),  # eyes, ears, nose
    ],
)
def test_counts_per_group_match_table_3_1(h, groups, count):
    assert sum(len(h.group(g)) for g in groups) == count


def test_group_counts_sum_to_total(h):
    groups = {s.group for s in h.segments}
    assert groups == {
        "head", "cervical", "thoracic", "lumbar", "pelvis", "caudal", "LF", "RF", "LH", "RH",
        "soft",
    }
    assert sum(len(h.group(g)) for g in groups) == 83


def _expected_parents():
    p = {"L1": None, "pelvis": "L6", "Cd1": "pelvis", "T18": "L1", "C7": "T1", "skull": "C1"}
    for i in range(2, 7):
        p[f"L{i}"] = f"L{i - 1}"
    for i in range(2, 19):
        p[f"Cd{i}"] = f"Cd{i - 1}"
    for i in range(17, 0, -1):
        p[f"T{i}"] = f"T{i + 1}"
    for i in range(6, 0, -1):
        p[f"C{i}"] = f"C{i + 1}"
    p["jaw"] = "skull"
    for side in "LR":
        p[f"{side}_eye"] = "skull"
        p[f"{side}_ear"] = "skull"
        fore = [f"{side}F_{j}" for j in FORELEG_JOINTS]
        hind = [f"{side}H_{j}" for j in HINDLEG_JOINTS]
        p[fore[0]] = "T6"
        p[hind[0]] = "pelvis"
        for chain in (fore, hind):
            for a, b in zip(chain[:-1], chain[1:], strict=True):
                p[b] = a
    return p


def test_names_and_parents_follow_the_contract(h):
    expected = _expected_parents()
    got = {s.name: s.parent for s in h.segments}
    nose_parent = got.pop("nose")
    assert nose_parent in ("skull", "jaw")
    assert got == expected


def test_leg_names():
    assert FORELEG_JOINTS == (
        "scapula", "shoulder", "elbow", "carpus", "fetlock", "pastern", "coffin"
    )
    assert HINDLEG_JOINTS == ("hip", "stifle", "hock", "fetlock", "pastern", "coffin")


def test_every_segment_has_a_volume_and_no_limits(h):
    for s in h.segments:
        assert isinstance(s.volume, BoneVolume), s.name
        assert s.limits is None
        assert s.length > 0, s.name
    for name in h.group("soft"):
        v = h[name].volume
        assert max(v.radius_x, v.radius_y) <= 0.06
    for leg in LEGS:
        for name in h.group(leg)[1:]:
            assert h[name].volume.shape in ("capsule", "ellipsoid")
    assert h["LF_elbow"].volume.shape == "capsule"
    assert h["T10"].volume.shape == "ellipsoid"


def test_chain_children_sit_at_the_parent_end(h):
    chains = (
        [f"L{i}" for i in range(1, 7)] + ["pelvis"] + [f"Cd{i}" for i in range(1, 19)],
        [f"T{i}" for i in range(18, 0, -1)] + [f"C{i}" for i in range(7, 0, -1)] + ["skull"],
        *[[f"{s}F_{j}" for j in FORELEG_JOINTS] for s in "LR"],
        *[[f"{s}H_{j}" for j in HINDLEG_JOINTS] for s in "LR"],
    )
    for chain in chains:
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            if (a, b) == ("L1", "L2") or b != "T18":
                np.testing.assert_allclose(
                    h[b].rest_translation, (0, 0, h[a].length), atol=1e-12, err_msg=b
                )


# ------------------------------------------------------------------ world at rest
def test_hooves_on_the_ground(h, world):
    pos = landmark_positions(h)
    contacts = h.metadata["ground_contacts"]
    assert sorted(contacts) == sorted(f"{leg}_{p}" for leg in LEGS for p in ("toe", "heel"))
    for c in contacts:
        assert abs(pos[c][1]) < 1e-9, c
        seg = h.metadata["landmarks"][c][0]
        assert seg == f"{c.split('_')[0]}_coffin"
    start, end = segment_endpoints(h, Pose.rest(h))
    assert start[:, 1].min() > 0.03  # every joint above the ground
    assert end[:, 1].min() > -1e-9  # no bone axis below it
    for leg in LEGS:
        assert abs(end[h.index(f"{leg}_coffin"), 1]) < 1e-9  # P3 reaches the ground
        assert pos[f"{leg}_toe"][0] > pos[f"{leg}_heel"][0]  # toe ahead (+X)


def test_withers_height_default(h):
    assert withers_height(h) == pytest.approx(1.57, abs=1e-9)
    seg = h.metadata["landmarks"]["withers"][0]
    assert seg in ("T4", "T5", "T6", "T7")
    # the withers are the highest point of the back
    pos = landmark_positions(h)
    assert pos["withers"][1] > pos["sacrum"][1] - 0.02


def test_faces_plus_x_with_right_limbs_toward_plus_z(h, world):
    def p(n):
        return world[h.index(n), :3, 3]

    assert p("skull")[0] > p("T1")[0] > p("L1")[0] > p("pelvis")[0] > p("Cd18")[0]
    assert p("LF_carpus")[0] > p("LH_hock")[0]
    for leg in LEGS:
        for name in h.group(leg):
            z = p(name)[2]
            assert (z > 0.05) if leg[0] == "R" else (z < -0.05), name
    for side, sign in (("L", -1), ("R", 1)):
        assert sign * p(f"{side}_eye")[2] > 0.05
        assert sign * p(f"{side}_ear")[2] > 0.02


def test_left_right_mirror_symmetric(h, world):
    mirror = np.diag([1.0, 1.0, -1.0])
    for s in h.segments:
        if s.name[:2] in ("LF", "LH") or s.name.startswith("L_"):
            other = "R" + s.name[1:]
            np.testing.assert_allclose(
                mirror @ world[h.index(s.name), :3, 3], world[h.index(other), :3, 3], atol=1e-12
            )
            assert h[other].length == pytest.approx(s.length)
    midline = h.group("lumbar") + h.group("thoracic") + h.group("cervical") + h.group("caudal")
    for name in midline + ["pelvis", "skull", "jaw", "nose"]:
        assert abs(world[h.index(name), 2, 3]) < 1e-12, name


def test_local_frames(h, world):
    """z is the long axis; x points to the horse's right (+Z) for midline and limb segments."""
    R = world[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    midline = [s.name for s in h.segments if s.group in
               ("lumbar", "pelvis", "caudal", "thoracic", "cervical", "head")] + ["nose"]
    for name in midline:
        np.testing.assert_allclose(R[h.index(name)][:, 0], [0, 0, 1], atol=1e-12, err_msg=name)
    for leg in LEGS:
        for name in h.group(leg):
            assert R[h.index(name)][2, 0] > 0.95, name
    # long axes point the documented way
    assert R[h.index("L3")][0, 2] < -0.99  # lumbar caudally
    assert R[h.index("T9")][0, 2] > 0.98  # thoracic cranially
    assert R[h.index("LF_elbow")][1, 2] < -0.99  # radius straight down
    assert R[h.index("C4")][1, 2] > 0.5  # neck rises


def test_positive_x_rotation_swings_a_limb_forward(h):
    i = h.index("LF_carpus")
    rot = np.zeros((h.n_segments, 3))
    rot[i, 0] = 0.3
    before = landmark_positions(h)["LF_toe"]
    after = landmark_positions(h, Pose(rot))["LF_toe"]
    assert after[0] > before[0] + 0.05  # cranially
    assert after[1] > before[1]  # and up
    assert after[2] == pytest.approx(before[2], abs=0.005)  # about in its plane


def lowest_volume_point(sk, world):
    """Lowest world Y of every bone volume, exact for ellipsoids and capsules, ``(n,)``."""
    out = []
    for i, s in enumerate(sk.segments):
        v, R, o = s.volume, world[i, :3, :3], world[i, :3, 3]
        a, b = o + R[:, 2] * v.start * s.length, o + R[:, 2] * v.end * s.length
        if v.shape == "capsule":
            out.append(min(a[1], b[1]) - max(v.radius_x, v.radius_y))
        else:
            c = 0.5 * (a + b)
            semi = np.array([v.radius_x, v.radius_y, 0.5 * (v.end - v.start) * s.length])
            out.append(c[1] - np.linalg.norm(semi * R[1, :]))
    return np.array(out)


@pytest.mark.parametrize("conformation", [None, "pony", "arabian_yearling", "warmblood",
                                          "percheron"])
def test_no_volume_below_the_ground(conformation):
    sk = horse(conformation=conformation) if conformation else horse()
    low = lowest_volume_point(sk, forward_kinematics(sk, Pose.rest(sk)))
    assert low.min() > -1e-9
    hooves = [sk.index(f"{leg}_coffin") for leg in LEGS]
    assert low[hooves].max() < 0.01  # and the hooves reach down to it


# ------------------------------------------------------------------ proportions
def _chain_length(h, names):
    return sum(h[n].length for n in names)


@pytest.mark.parametrize(
    "names, lo, hi",
    [
        (["LF_scapula"], 0.36, 0.46),
        (["LF_shoulder"], 0.26, 0.34),
        (["LF_elbow"], 0.31, 0.39),
        (["LF_carpus"], 0.22, 0.32),
        (["LH_hock"], 0.27, 0.40),
        (["LF_fetlock"], 0.07, 0.10),
        (["LF_pastern"], 0.04, 0.06),
        (["LH_hip"], 0.36, 0.45),
        (["LH_stifle"], 0.33, 0.41),
        ([f"C{i}" for i in range(1, 8)], 0.78, 0.92),  # neck
        (["skull"], 0.50, 0.62),  # head
        ([f"T{i}" for i in range(1, 19)] + [f"L{i}" for i in range(1, 7)], 1.0, 1.2),
        ([f"Cd{i}" for i in range(1, 19)], 0.4, 0.7),  # tail dock
    ],
)
def test_plausible_lengths(h, names, lo, hi):
    assert lo <= _chain_length(h, names) <= hi


def test_tail_shortens_distally(h):
    lengths = [h[f"Cd{i}"].length for i in range(1, 19)]
    assert all(a > b for a, b in zip(lengths[:-1], lengths[1:], strict=True))


def test_landmark_heights_plausible(h, world):
    pos = landmark_positions(h)
    elbow = world[h.index("LF_elbow"), 1, 3]
    assert 0.45 * 1.57 < elbow < 0.56 * 1.57  # leg length about half the height
    assert 1.45 < pos["sacrum"][1] < 1.62
    assert 1.6 < pos["poll"][1] < 1.9
    assert pos["nose_tip"][0] > pos["poll"][0]
    assert 0.9 < world[h.index("LF_shoulder"), 1, 3] < 1.2  # point of shoulder height
    fore = pos["LF_toe"][0] - pos["LH_toe"][0]
    assert 0.95 < fore < 1.3


def test_trunk_volumes_give_the_girth_and_hide_the_far_shoulder(h, world):
    for name in h.group("thoracic")[:12]:  # T18..T7, mid body
        assert 0.25 <= h[name].volume.radius_y <= 0.35
        assert 0.2 <= h[name].volume.radius_x <= 0.32

    def hidden_by_trunk(p):
        # seen along Z (side view): is p's (x, y) inside some trunk ellipsoid's outline?
        for name in h.group("thoracic") + h.group("lumbar"):
            i = h.index(name)
            v, L = h[name].volume, h[name].length
            c = (v.start + v.end) / 2 * L
            half = (v.end - v.start) / 2 * L
            q = world[i, :3, :3].T @ (p - world[i, :3, 3])  # local x is world Z
            if (q[1] / v.radius_y) ** 2 + ((q[2] - c) / half) ** 2 <= 1.0:
                return True
        return False

    shoulder = world[h.index("RF_shoulder"), :3, 3]  # far point of shoulder region
    mid_scapula = 0.5 * (world[h.index("RF_scapula"), :3, 3] + shoulder)
    assert hidden_by_trunk(mid_scapula)
    assert not hidden_by_trunk(world[h.index("RF_carpus"), :3, 3])  # the knee is below


# ------------------------------------------------------------------ landmarks
def test_landmarks_json_friendly_and_complete(h):
    lm = h.metadata["landmarks"]
    required = {"withers", "sacrum", "poll", "nose_tip"} | {
        f"{leg}_{p}" for leg in LEGS for p in ("toe", "heel")
    }
    assert required <= set(lm)
    for name, (seg, xyz) in lm.items():
        assert seg in h, name
        assert isinstance(xyz, list) and len(xyz) == 3
        assert all(isinstance(v, float) for v in xyz)
    assert json.loads(json.dumps(lm)) == lm


# ------------------------------------------------------------------ sizes and inputs
@pytest.mark.parametrize("height", [1.2, 1.4224, 1.8])
def test_horse_withers_height_argument(height):
    sk = horse(height)
    assert withers_height(sk) == pytest.approx(height, abs=1e-9)
    pos = landmark_positions(sk)
    assert max(abs(pos[c][1]) for c in sk.metadata["ground_contacts"]) < 1e-9


def test_horse_with_conformation_uses_its_height_unless_given():
    pony = horse(conformation="pony")
    assert withers_height(pony) < 1.35
    assert pony.metadata["conformation"] == "pony"
    tall_pony = horse(1.57, conformation="pony")
    assert withers_height(tall_pony) == pytest.approx(1.57, abs=1e-9)
    # same proportions, different size
    ratio = tall_pony["LF_elbow"].length / pony["LF_elbow"].length
    assert tall_pony["C3"].length / pony["C3"].length == pytest.approx(ratio)


@pytest.mark.parametrize("bad", [0, -1.5, float("nan"), float("inf")])
def test_horse_bad_height(bad):
    with pytest.raises(ValueError, match="withers_height"):
        horse(bad)


def test_horse_bad_types_and_conformation():
    with pytest.raises(TypeError):
        horse("tall")
    with pytest.raises(ValueError, match="unknown conformation"):
        horse(conformation="zebra")


def test_top_level_export_and_fk(h):
    assert fauna_nb.horse is horse
    rng = np.random.default_rng(0)
    rot = rng.normal(scale=0.1, size=(5, h.n_segments, 3))
    w = forward_kinematics(h, (rot, np.zeros((5, 3))))
    assert w.shape == (5, 83, 4, 4) and np.all(np.isfinite(w))


def test_horse_is_a_fresh_object_each_time():
    a, b = horse(), horse()
    a.metadata["landmarks"]["withers"][1][1] = 99.0
    assert b.metadata["landmarks"]["withers"][1][1] != 99.0


def test_presets_human_stays_callable_after_importing_the_submodule():
    import importlib

    importlib.import_module("fauna_nb.model.presets.human")
    presets = importlib.import_module("fauna_nb.model.presets")
    assert callable(presets.human) and callable(fauna_nb.human)


def test_json_round_trip_keeps_the_horse_exact():
    from fauna_nb.io import json_format
    for sk in (horse(), horse(conformation="percheron")):
        d = json.loads(json.dumps(json_format.skeleton_to_dict(sk)))
        back = json_format.skeleton_from_dict(d)
        assert back == sk and back.metadata == sk.metadata
