"""Tests of BVH reading and writing (fauna_nb.io.bvh).

The oracle is a deliberately plain BVH evaluator written here, independent of
fauna_nb: ``G = G_parent @ T(t) @ R_1 @ R_2 @ R_3`` with the rotation channels
in file order and ``t`` the joint's position channels where it has any (absent
axes 0), else its OFFSET: position channels replace the OFFSET, as Blender's
BVH importer and three.js's BVHLoader read them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fauna_nb.data import cmu_walk_path
from fauna_nb.io.bvh import CMU_SCALE, BVHError, read_bvh, read_bvh_skeleton, write_bvh
from fauna_nb.model import Motion, Segment, Skeleton, joint_positions, segment_endpoints
from fauna_nb.model.rotations import matrix_from_euler


# ---------------------------------------------------------------------------- oracle
def _rot(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.deg2rad(deg)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    if axis == "X":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "Y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def reference_positions(text: str) -> tuple[list[str], np.ndarray]:
    """Names (end sites as '<parent>_end') and world positions (F, n, 3) of a BVH text."""
    head, _, tail = text.partition("MOTION")
    tokens = head.split()
    lines = [ln for ln in tail.strip().splitlines()[2:] if ln.strip()]
    data = np.array([[float(v) for v in ln.split()] for ln in lines])
    nf = data.shape[0]
    names, positions = [], []
    stack = []  # (global transforms (F,4,4), name)
    col = 0
    i = 0
    pending = None
    while i < len(tokens):
        tok = tokens[i]
        if tok in ("ROOT", "JOINT"):
            pending = tokens[i + 1]
            i += 2
        elif tok == "End":
            pending = stack[-1][1] + "_end"
            i += 2
        elif tok == "{":
            i += 1
        elif tok == "OFFSET":
            off = np.array([float(v) for v in tokens[i + 1 : i + 4]])
            i += 4
            chans = []
            if tokens[i] == "CHANNELS":
                n = int(tokens[i + 1])
                chans = tokens[i + 2 : i + 2 + n]
                i += 2 + n
            g = np.tile(np.eye(4), (nf, 1, 1)) if not stack else stack[-1][0].copy()
            local = np.tile(np.eye(4), (nf, 1, 1))
            local[:, :3, 3] = off
            if any(c.endswith("position") for c in chans):
                local[:, :3, 3] = 0.0  # position channels replace the OFFSET
            for k, c in enumerate(chans):
                if c.endswith("position"):
                    local[:, "XYZ".index(c[0]), 3] = data[:, col + k]
            for k, c in enumerate(chans):
                if c.endswith("rotation"):
                    m = np.tile(np.eye(4), (nf, 1, 1))
                    m[:, :3, :3] = _rot(c[0], data[:, col + k])
                    local = local @ m
            col += len(chans)
            g = g @ local
            names.append(pending)
            positions.append(g[:, :3, 3])
            stack.append((g, pending))
        elif tok == "}":
            stack.pop()
            i += 1
        else:
            i += 1
    return names, np.stack(positions, axis=1)


SMALL = """HIERARCHY
ROOT Pelvis
{
  OFFSET 1.0 2.0 -0.5
  CHANNELS 6 Zrotation Xposition Yposition Xrotation Zposition Yrotation
  JOINT Chest
  {
    OFFSET 0.1 3.0 0.2
    CHANNELS 3 Xrotation Yrotation Zrotation
    JOINT Head
    {
      OFFSET 0 0 0
      CHANNELS 3 Yrotation Zrotation Xrotation
      End Site
      {
        OFFSET 0.0 1.5 0.3
      }
    }
    JOINT Arm
    {
      OFFSET 2.0 0.0 0.0
      CHANNELS 2 Zrotation Yrotation
      JOINT Hand
      {
        OFFSET 1.5 -0.2 0.0
        CHANNELS 0
      }
    }
  }
  JOINT Leg
  {
    OFFSET -0.5 -1.0 0.0
    CHANNELS 3 ZXY_PLACEHOLDER
    End Site
    {
      OFFSET 0.0 -4.0 0.1
    }
  }
}
MOTION
"""


def small_file(tmp_path, n_frames=40, seed=0, leg="Zrotation Xrotation Yrotation"):
    """A 6-joint BVH with mixed channel orders and random smooth-ish motion."""
    rng = np.random.default_rng(seed)
    n_ch = 6 + 3 + 3 + 2 + 0 + 3
    data = rng.uniform(-170, 170, size=(n_frames, n_ch))
    data[:, [1, 2, 4]] = rng.normal(0, 5, size=(n_frames, 3))  # root positions
    text = SMALL.replace("ZXY_PLACEHOLDER", leg)
    text += f"Frames: {n_frames}\nFrame Time: 0.04\n"
    text += "\n".join(" ".join(f"{v:.6f}" for v in row) for row in data) + "\n"
    p = tmp_path / "small.bvh"
    p.write_text(text)
    return p, text, data


# ---------------------------------------------------------------------------- reading
def test_small_file_matches_reference(tmp_path):
    path, text, _ = small_file(tmp_path)
    sk, mo = read_bvh(path)
    names, ref = reference_positions(text)
    assert (
        sk.names
        == names
        == ["Pelvis", "Chest", "Head", "Head_end", "Arm", "Hand", "Leg", "Leg_end"]
    )
    assert mo.rotations.shape == (40, 8, 3)
    assert mo.fps == pytest.approx(25.0)
    np.testing.assert_allclose(joint_positions(sk, mo), ref, atol=1e-9)
    meta = sk.metadata["bvh"]["joints"]
    assert meta["Pelvis"]["channels"][0] == "Zrotation"
    assert meta["Arm"]["channels"] == ["Zrotation", "Yrotation"]
    assert meta["Hand"]["channels"] == []
    assert meta["Head_end"]["end_site"] and not meta["Head"]["end_site"]


def test_frames_follow_long_axis(tmp_path):
    """Local z points at the main child and the segment ends at its joint."""
    path, _, _ = small_file(tmp_path)
    sk, mo = read_bvh(path)
    start, end = segment_endpoints(sk, mo)
    pos = joint_positions(sk, mo)
    # Chest: Head has a zero offset, so the main child is Arm (first non-zero offset)
    np.testing.assert_allclose(end[:, sk.index("Chest")], pos[:, sk.index("Arm")], atol=1e-9)
    np.testing.assert_allclose(end[:, sk.index("Head")], pos[:, sk.index("Head_end")], atol=1e-9)
    np.testing.assert_allclose(end[:, sk.index("Arm")], pos[:, sk.index("Hand")], atol=1e-9)
    np.testing.assert_allclose(end[:, sk.index("Leg")], pos[:, sk.index("Leg_end")], atol=1e-9)
    assert sk["Chest"].length == pytest.approx(2.0)
    assert sk["Head"].length == pytest.approx(np.sqrt(1.5**2 + 0.3**2))
    assert sk["Hand"].length == 0.0 and sk["Head_end"].length == 0.0
    np.testing.assert_allclose(start[:, sk.index("Head")], pos[:, sk.index("Chest")], atol=1e-9)
    # Pelvis has two children with offsets: a point segment with the 'up' frame
    assert sk["Pelvis"].length == 0.0
    A = np.array(sk.metadata["bvh"]["joints"]["Pelvis"]["alignment"])
    np.testing.assert_allclose(A[:, 2], [0, 1, 0])
    np.testing.assert_allclose(A @ A.T, np.eye(3), atol=1e-15)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YZX", "ZYX", "XZY", "YXZ"])
def test_any_channel_order(tmp_path, order):
    path, text, _ = small_file(tmp_path, seed=3, leg=" ".join(c + "rotation" for c in order))
    sk, mo = read_bvh(path, euler_sequence="ZXY")
    _, ref = reference_positions(text)
    np.testing.assert_allclose(joint_positions(sk, mo), ref, atol=1e-9)
    out = tmp_path / "out.bvh"
    write_bvh(out, sk, mo)
    assert f"CHANNELS 3 {' '.join(c + 'rotation' for c in order)}" in out.read_text()
    sk2, mo2 = read_bvh(out, euler_sequence="ZXY")
    np.testing.assert_allclose(mo2.rotations, mo.rotations, atol=1e-9)
    np.testing.assert_allclose(joint_positions(sk2, mo2), ref, atol=1e-8)


def test_scale_and_metadata(tmp_path):
    path, text, _ = small_file(tmp_path)
    sk1, mo1 = read_bvh(path)
    sk2, mo2 = read_bvh(path, scale=0.01)
    np.testing.assert_allclose(
        joint_positions(sk2, mo2), 0.01 * joint_positions(sk1, mo1), atol=1e-12
    )
    np.testing.assert_array_equal(mo1.rotations, mo2.rotations)
    assert sk2.metadata["bvh"]["unit_scale"] == 0.01
    assert sk2.metadata["bvh"]["joints"]["Chest"]["offset"] == [0.1, 3.0, 0.2]
    out = tmp_path / "scaled.bvh"
    write_bvh(out, sk2, mo2)  # default: back to file units
    assert "OFFSET 0.1 3 0.2" in out.read_text()
    with pytest.raises(ValueError, match="scale"):
        read_bvh(path, scale=0)


def test_hierarchy_only(tmp_path):
    path, _, _ = small_file(tmp_path)
    sk = read_bvh_skeleton(path)
    full, _ = read_bvh(path)
    assert sk.names == full.names
    np.testing.assert_array_equal(sk.rest_matrices, full.rest_matrices)
    assert sk.metadata["bvh"]["frame_time"] == 0.04


def test_zero_frames(tmp_path):
    text = SMALL.replace("ZXY_PLACEHOLDER", "Zrotation Xrotation Yrotation")
    p = tmp_path / "empty.bvh"
    p.write_text(text + "Frames: 0\nFrame Time: 0.5\n")
    sk, mo = read_bvh(p)
    assert mo.n_frames == 0 and mo.rotations.shape == (0, sk.n_segments, 3)


# ---------------------------------------------------------------------------- CMU file
@pytest.fixture(scope="module")
def cmu():
    return read_bvh(cmu_walk_path())


def test_cmu_reads():  # its speed: benchmarks/bench_bvh.py (no timing in unit tests)
    sk, mo = read_bvh(cmu_walk_path())
    assert mo.n_frames == 2752
    assert sum(1 for s in sk.names if not s.endswith("_end")) == 31
    assert sk.n_segments == 38
    assert mo.fps == pytest.approx(120.0, rel=1e-4)
    # CMU units are 1/0.45 inch: the thigh is about 0.4 m in metres
    sk_m, _ = read_bvh(cmu_walk_path(), scale=CMU_SCALE)
    assert 0.35 < sk_m["LeftUpLeg"].length < 0.5
    assert sk_m.metadata["bvh"]["unit_scale"] == CMU_SCALE


def test_cmu_matches_reference(cmu):
    sk, mo = cmu
    text = cmu_walk_path().read_text()
    names, ref = reference_positions(text)
    assert sk.names == names
    frames = np.arange(0, mo.n_frames, 7)
    pos = joint_positions(sk, mo.slice())[frames]
    np.testing.assert_allclose(pos, ref[frames], atol=1e-9)


def test_cmu_round_trip(cmu, tmp_path):
    sk, mo = cmu
    out = tmp_path / "walk.bvh"
    write_bvh(out, sk, mo)
    sk2, mo2 = read_bvh(out)
    assert sk2.names == sk.names
    assert sk2.metadata["bvh"]["joints"] == sk.metadata["bvh"]["joints"]
    np.testing.assert_allclose(sk2.rest_matrices, sk.rest_matrices, atol=1e-12)
    np.testing.assert_allclose(mo2.rotations, mo.rotations, atol=1e-6, rtol=0)
    np.testing.assert_allclose(mo2.root_translation, mo.root_translation, atol=1e-6, rtol=0)
    np.testing.assert_allclose(joint_positions(sk2, mo2), joint_positions(sk, mo), atol=1e-6)
    assert mo2.fps == mo.fps
    # the written file: same hierarchy text (offsets, channels), same non-root channel values
    orig = cmu_walk_path().read_text()
    new = out.read_text()
    assert _header_numbers(new) == pytest.approx(_header_numbers(orig), abs=1e-12)
    a = np.loadtxt(cmu_walk_path(), skiprows=187)
    b = np.loadtxt(out, skiprows=187)
    np.testing.assert_allclose(b[:, :3], a[:, :3], atol=1e-9)
    np.testing.assert_allclose(b[:, 6:], a[:, 6:], atol=1e-6)
    # the root's Euler angles may take the other equivalent solution, the rotation is the same
    Ra = matrix_from_euler(np.deg2rad(a[:, 3:6]), "ZYX")
    Rb = matrix_from_euler(np.deg2rad(b[:, 3:6]), "ZYX")
    np.testing.assert_allclose(Rb, Ra, atol=1e-9)


def _header_numbers(text):
    head = text.partition("MOTION")[0]
    lines = [ln.split() for ln in head.splitlines() if ln.strip()]
    return [float(v) for ln in lines if ln[0] == "OFFSET" for v in ln[1:]]


def test_cmu_channel_order_override(cmu, tmp_path):
    sk, mo = cmu
    part = mo.slice(0, 300)
    out = tmp_path / "xyz.bvh"
    write_bvh(out, sk, part, channel_order="XYZ")
    text = out.read_text()
    assert "Zrotation Yrotation Xrotation" not in text
    assert "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation" in text
    sk2, mo2 = read_bvh(out)
    np.testing.assert_allclose(mo2.rotations, part.rotations, atol=1e-7)
    np.testing.assert_allclose(joint_positions(sk2, mo2), joint_positions(sk, part), atol=1e-7)
    with pytest.raises(ValueError, match="permutation"):
        write_bvh(out, sk, part, channel_order="XXY")


# ---------------------------------------------------------------------------- other skeletons
def _random_tree(rng, n=12, seq="XYZ"):
    segs = [Segment("root", None, tuple(rng.normal(size=3)), tuple(rng.uniform(-3, 3, 3)), 0.4)]
    for i in range(1, n):
        parent = segs[int(rng.integers(0, i))].name
        length = 0.0 if i % 5 == 0 else float(rng.uniform(0.1, 0.6))
        rest_t = tuple(rng.normal(scale=0.3, size=3)) if i % 4 else (0.0, 0.0, 0.0)
        segs.append(Segment(f"s{i}", parent, rest_t, tuple(rng.uniform(-3, 3, 3)), length))
    return Skeleton(segs, name="tree", euler_sequence=seq)


@pytest.mark.parametrize("seq", ["XYZ", "ZXY"])
def test_foreign_skeleton_positions_survive(tmp_path, seq):
    """A skeleton with rest rotations (not from BVH) is written with its frames folded in."""
    rng = np.random.default_rng(42)
    sk = _random_tree(rng, seq=seq)
    mo = Motion(rng.uniform(-2, 2, size=(25, sk.n_segments, 3)), rng.normal(size=(25, 3)), 50.0)
    out = tmp_path / "tree.bvh"
    write_bvh(out, sk, mo)
    sk2, mo2 = read_bvh(out)
    _, ref = reference_positions(out.read_text())
    np.testing.assert_allclose(joint_positions(sk2, mo2), ref, atol=1e-8)
    p1 = joint_positions(sk, mo)
    p2 = joint_positions(sk2, mo2)
    np.testing.assert_allclose(p2[:, sk2.indices(sk.names)], p1, atol=1e-7)
    # every leaf gained an end site at its tip
    _, tips = segment_endpoints(sk, mo)
    for name in sk.names:
        if not sk.children(name):
            np.testing.assert_allclose(
                p2[:, sk2.index(name + "_end")], tips[:, sk.index(name)], atol=1e-7
            )
    assert mo2.fps == pytest.approx(50.0)


def test_horse_preset_round_trip(tmp_path):
    from fauna_nb.model.presets import horse

    sk = horse()
    rng = np.random.default_rng(7)
    mo = Motion(rng.normal(scale=0.3, size=(10, sk.n_segments, 3)), rng.normal(size=(10, 3)), 30.0)
    out = tmp_path / "horse.bvh"
    write_bvh(out, sk, mo, scale=0.01)  # centimetres in the file
    sk2, mo2 = read_bvh(out, scale=0.01)
    np.testing.assert_allclose(
        joint_positions(sk2, mo2)[:, sk2.indices(sk.names)], joint_positions(sk, mo), atol=1e-8
    )


# ---------------------------------------------------------------------------- write errors
def test_write_errors(tmp_path):
    path, _, _ = small_file(tmp_path)
    sk, mo = read_bvh(path)
    with pytest.raises(ValueError, match="segments"):
        write_bvh(tmp_path / "x.bvh", sk, Motion(np.zeros((2, 3, 3)), np.zeros((2, 3))))
    r = mo.rotations.copy()
    r[:, sk.index("Head_end"), 0] = 0.1
    with pytest.raises(ValueError, match="End Site"):
        write_bvh(tmp_path / "x.bvh", sk, Motion(r, mo.root_translation, mo.fps))
    r = mo.rotations.copy()
    r[:, sk.index("Arm")] += 0.3  # Arm has only Z and Y channels
    with pytest.raises(ValueError, match="Arm"):
        write_bvh(tmp_path / "x.bvh", sk, Motion(r, mo.root_translation, mo.fps))
    with pytest.raises(TypeError):
        write_bvh(tmp_path / "x.bvh", sk, "motion")
    assert not list(tmp_path.glob("*.tmp"))


# ---------------------------------------------------------------------------- malformed files
GOOD = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Thigh
\t{
\t\tOFFSET 0 -4 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -4 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.01
1 2 3 4 5 6 7 8 9
1 2 3 4 5 6 7 8 10
"""


def _write(tmp_path, text):
    p = tmp_path / "bad.bvh"
    p.write_text(text)
    return p


def test_good_minimal_file_reads(tmp_path):
    sk, mo = read_bvh(_write(tmp_path, GOOD))
    assert sk.names == ["Hips", "Thigh", "Thigh_end"]
    assert mo.n_frames == 2


def _lines(text):
    return text.splitlines(keepends=True)


@pytest.mark.parametrize(
    "make, pattern",
    [
        (lambda t: "".join(_lines(t)[:9]), r"truncated.*line 9"),
        (lambda t: "".join(_lines(t)[:19]), r"truncated: Frames says 2 but only 1"),
        (lambda t: t.replace("7 8 10", "7 8"), r"line 20: expected 9 channel values, got 8"),
        (
            lambda t: t.replace("Zrotation Xrotation", "Zrotation Wrotation"),
            r"line 9: unknown channel name 'Wrotation'",
        ),
        (lambda t: t.replace("HIERARCHY\n", ""), r"line 1: file must start with HIERARCHY"),
        (lambda t: t.split("MOTION")[0], r"no MOTION section"),
        (lambda t: t.replace("Frame Time: 0.01", "Frame Time: fast"), r"line 18: bad Frame Time"),
        (lambda t: t.replace("Frame Time: 0.01", "Frame Time: -1"), r"line 18: Frame Time"),
        (lambda t: t.replace("Frame Time: 0.01", "Time: 0.01"), r"line 18: expected 'Frame Time"),
        (lambda t: t.replace("Frames: 2", "Frames: two"), r"line 17: Frames must be an integer"),
        (lambda t: t.replace("7 8 10", "7 8 x1"), r"line 20: non-numeric value 'x1'"),
        (lambda t: t.replace("4 5 6 7 8 9", "4 5 6 7 8 nan"), r"line 19: non-finite"),
        (lambda t: t.replace("\t}\n}\nMOTION", "\t}\n}\n}\nMOTION"), r"line 16: unexpected '}'"),
        (lambda t: t.replace("\t\t}\n\t}\n", "\t\t}\n"), r"line 15: MOTION reached.*braces"),
        (
            lambda t: t.replace(
                "CHANNELS 3 Zrotation Xrotation Yrotation",
                "CHANNELS 4 Zrotation Xrotation Yrotation",
            ),
            r"line 9: .*fewer",
        ),
        (
            lambda t: t.replace(
                "CHANNELS 3 Zrotation Xrotation Yrotation",
                "CHANNELS 2 Zrotation Xrotation Yrotation",
            ),
            r"line 9: .*more",
        ),
        (
            lambda t: t.replace("OFFSET 0 -4 0\n\t\tCH", "OFFSET 0 -4 a\n\t\tCH"),
            r"line 8: OFFSET of 'Thigh' must be a number",
        ),
        (
            lambda t: t.replace("1 2 3 4 5 6 7 8 10\n", "1 2 3 4 5 6 7 8 10\n1 2 3 4 5 6 7 8 9\n"),
            r"line 21: more data lines",
        ),
        (lambda t: t.replace("JOINT Thigh", "JOINT"), r"line 6: JOINT without a joint name"),
        (lambda t: t.replace("\tJOINT Thigh", "\tBONE Thigh"), r"line 6: expected JOINT"),
    ],
)
def test_malformed_files(tmp_path, make, pattern):
    with pytest.raises(ValueError, match=pattern):
        read_bvh(_write(tmp_path, make(GOOD)))


def test_non_root_position_channels(tmp_path):
    """Constant position channels replace the OFFSET; varying ones off the carrier are refused."""
    text = GOOD.replace(
        "CHANNELS 3 Zrotation Xrotation Yrotation",
        "CHANNELS 4 Yposition Zrotation Xrotation Yrotation",
    )
    const = text.replace("7 8 9", "7 8 9 11").replace("7 8 10", "7 8 10 12")
    sk, mo = read_bvh(_write(tmp_path, const))  # Thigh's Yposition is 7 in every frame
    assert sk.metadata["bvh"]["joints"]["Thigh"]["position"] == [0.0, 7.0, 0.0]
    assert sk.metadata["bvh"]["joints"]["Thigh"]["offset"] == [0.0, -4.0, 0.0]
    _, ref = reference_positions(const)
    np.testing.assert_allclose(joint_positions(sk, mo), ref, atol=1e-12)
    out = write_bvh(tmp_path / "const_out.bvh", sk, mo)
    assert "CHANNELS 4 Yposition Zrotation Xrotation Yrotation" in out.read_text()
    assert _header_numbers(out.read_text()) == _header_numbers(const)
    np.testing.assert_allclose(reference_positions(out.read_text())[1], ref, atol=1e-9)
    # the root moves and Thigh's Yposition changes: no single carrier of the translation
    vary = text.replace("1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8 9 11")
    vary = vary.replace("1 2 3 4 5 6 7 8 10", "1 2 4 4 5 6 6 8 10 12")
    p = _write(tmp_path, vary)
    with pytest.raises(BVHError, match=r"bad\.bvh: .*'Thigh' \(line 6, varies by 1\)"):
        read_bvh(p)
    sk, mo = read_bvh(p, joint_positions="ignore")
    assert sk.metadata["bvh"]["dropped_position_channels"] == {"Thigh": ["Yposition"]}
    assert sk.metadata["bvh"]["joints"]["Thigh"]["channels"] == [
        "Zrotation",
        "Xrotation",
        "Yrotation",
    ]
    with pytest.raises(ValueError, match="joint_positions"):
        read_bvh(p, joint_positions="keep")


def test_write_validates_names_and_orders(tmp_path):
    sk = Skeleton([Segment("root", None), Segment("a {b}", "root", (0, 1, 0))])
    mo = Motion.rest(sk, 2)
    with pytest.raises(ValueError, match="cannot be written"):
        write_bvh(tmp_path / "x.bvh", sk, mo)
    sk = Skeleton([Segment("root", None), Segment("left arm", "root", (0, 1, 0), length=0.5)])
    with pytest.raises(ValueError, match="not in the skeleton"):
        write_bvh(tmp_path / "x.bvh", sk, Motion.rest(sk, 2), channel_order={"arm": "XYZ"})
    out = write_bvh(
        tmp_path / "x.bvh", sk, Motion.rest(sk, 3, fps=30.0), channel_order={"left arm": "YXZ"}
    )
    text = out.read_text()
    assert "JOINT left arm" in text and "CHANNELS 3 Yrotation Xrotation Zrotation" in text
    assert "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" in text
    sk2, mo2 = read_bvh(out)
    assert sk2.names == ["root", "left arm", "left arm_end"]
    assert mo2.fps == pytest.approx(30.0, rel=1e-15) and mo2.n_frames == 3
    np.testing.assert_allclose(sk2["left arm"].length, 0.5)


# ---------------------------------------------------------------------------- position channels
DATA = Path(__file__).resolve().parents[1] / "data"
ROT = ["Zrotation", "Xrotation", "Yrotation"]
POS = ["Xposition", "Yposition", "Zposition"]


def _joint(name, offset, channels, *children):
    return (name, np.asarray(offset, float), list(channels), list(children))


def _end(offset):
    return ("End Site", np.asarray(offset, float), [], [])


def _bvh_text(root, values: np.ndarray, frame_time=1 / 30) -> str:
    """A BVH text of the hierarchy ``root`` with frame ``values`` (n_frames, n_channels)."""
    out = ["HIERARCHY"]

    def emit(j, depth, kw):
        name, off, chans, kids = j
        tab = "  " * depth
        if name == "End Site":
            out.extend([f"{tab}End Site", f"{tab}{{", f"{tab}  OFFSET {_v(off)}", f"{tab}}}"])
            return
        out.extend([f"{tab}{kw} {name}", f"{tab}{{", f"{tab}  OFFSET {_v(off)}"])
        out.append(f"{tab}  CHANNELS {len(chans)} {' '.join(chans)}".rstrip())
        for k in kids:
            emit(k, depth + 1, "JOINT")
        out.append(f"{tab}}}")

    emit(root, 0, "ROOT")
    out += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {frame_time!r}"]
    out += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return "\n".join(out) + "\n"


def _v(a):
    return " ".join(f"{x:.6f}" for x in a)


def _walk(root):
    """Joints (with channels) in file order."""
    stack, out = [root], []
    while stack:
        j = stack.pop(0)
        if j[0] != "End Site":
            out.append(j)
        stack[:0] = j[3]
    return out


def _values(root, n_frames, seed, *, constant_positions, varying=None, root_travel=None):
    """Smooth random rotations; position channels constant at OFFSET + 3e-6 (as exporters round)
    unless the joint is in ``varying`` {name: (n_frames, 3) values}."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, n_frames)
    cols = []
    for name, off, chans, _ in _walk(root):
        for c in chans:
            k = "XYZ".index(c[0])
            if c.endswith("rotation"):
                a, ph, f = rng.uniform(5, 40), rng.uniform(0, 6), rng.integers(1, 3)
                cols.append(a * np.sin(f * t + ph))
            elif varying and name in varying:
                cols.append(varying[name][:, k])
            elif root_travel is not None and name == root[0]:
                cols.append(off[k] + root_travel[:, k])
            else:
                cols.append(np.full(n_frames, off[k] + constant_positions))
    return np.stack(cols, axis=1)


def _limb(prefix, offsets, chans):
    j = _end(offsets[-1])
    for k in range(len(offsets) - 2, -1, -1):
        j = _joint(f"{prefix}{k}", offsets[k], chans, j)
    return j


def _biped(chans_all, root_name="Hips", root_offset=(0, 0, 0)):
    leg = [(0, -40, 0), (0, -42, 3), (0, -8, 12)]
    arm = [(14, 0, 0), (26, 0, 0), (24, 0, 0), (8, 0, 0)]
    spine = _joint(
        "Spine", (0, 10, 0), chans_all,
        _joint("Chest", (0, 22, 0), chans_all,
               _joint("Neck", (0, 20, 0), chans_all, _joint("Head", (0, 10, 2), chans_all,
                                                          _end((0, 16, 0)))),
               _limb("LeftArm", [(8, 18, 0)] + arm, chans_all),
               _limb("RightArm", [(-8, 18, 0)] + [(-x, y, z) for x, y, z in arm], chans_all)),
    )
    return _joint(
        root_name, root_offset, POS + ROT, spine,
        _limb("LeftLeg", [(9, -6, 0)] + leg, chans_all),
        _limb("RightLeg", [(-9, -6, 0)] + leg, chans_all),
    )


def _height(pos):
    return float(np.max(np.ptp(pos[0], axis=0)))


def _round_trip_error(tmp_path, text, name, exclude_root=False):
    """Max joint-position error (fraction of height) of read -> oracle and write -> read."""
    p = tmp_path / f"{name}.bvh"
    p.write_text(text)
    sk, mo = read_bvh(p)
    names, ref = reference_positions(text)
    assert sk.names == names
    h = _height(ref)
    got = joint_positions(sk, mo)
    sel = slice(1, None) if exclude_root else slice(None)
    read_err = float(np.max(np.abs(got[:, sel] - ref[:, sel]))) / h
    out = write_bvh(tmp_path / f"{name}_out.bvh", sk, mo)
    back = out.read_text()
    names2, ref2 = reference_positions(back)
    assert names2 == names
    trip_err = float(np.max(np.abs(ref2 - ref))) / h  # every joint, the static root too
    sk2, mo2 = read_bvh(out)
    np.testing.assert_allclose(joint_positions(sk2, mo2), got, atol=1e-6 * h)
    assert _header_numbers(back) == pytest.approx(_header_numbers(text), abs=1e-9)
    return read_err, trip_err, sk, mo, back


def test_bandai_style_hips_carries_translation(tmp_path):
    """Static root, every joint with position channels; Hips carries the whole-body travel."""
    chans = POS + ROT
    body = _biped(chans, root_name="Hips", root_offset=(0, 0, 0))
    root = _joint("reference", (0, 0, 0), POS + ROT, body)
    n = 90
    s = np.linspace(0, 1, n)
    travel = np.stack([404 * s, 92 + 3 * np.sin(12 * s), -30 * s**2], axis=1)  # units; 138 tall
    values = _values(root, n, 1, constant_positions=3e-6, varying={"Hips": travel})
    values[:, :6] = 0.0  # the static root: neither moves nor turns
    text = _bvh_text(root, values)
    read_err, trip_err, sk, mo, back = _round_trip_error(tmp_path, text, "bandai", True)
    assert read_err < 1e-9 and trip_err < 1e-6
    assert sk.metadata["bvh"]["translation_joint"] == "Hips"
    assert sk.metadata["bvh"]["joints"]["Spine"]["position"] == pytest.approx([3e-6, 10, 3e-6])
    # the Hips travel is the root translation; the written root stays where it was
    pos = joint_positions(sk, mo)
    np.testing.assert_allclose(pos[:, sk.index("Hips")], travel, atol=1e-6)  # 6 decimals
    data = np.array([[float(v) for v in ln.split()] for ln in back.split("Frame Time")[1]
                     .splitlines()[1:] if ln.strip()])
    np.testing.assert_allclose(data[:, :3], 0.0, atol=1e-9)
    np.testing.assert_allclose(data[:, 6:9], travel, atol=1e-6)


def test_bandai_style_turning_root(tmp_path):
    """The carrier rule holds when the static root is rotated (its frame turns the travel)."""
    body = _biped(POS + ROT)
    root = _joint("reference", (0, 0, 0), POS + ROT, body)
    n = 40
    travel = np.stack([np.linspace(0, 200, n), np.full(n, 90.0), np.zeros(n)], axis=1)
    values = _values(root, n, 2, constant_positions=0.0, varying={"Hips": travel})
    values[:, :3] = [5.0, 0.0, -7.0]  # root at a constant place
    text = _bvh_text(root, values)
    read_err, trip_err, *_ = _round_trip_error(tmp_path, text, "turning", True)
    assert read_err < 1e-9 and trip_err < 1e-6


def test_mixamo_style_constant_joint_positions(tmp_path):
    body = _biped(POS + ROT, root_name="mixamorig:Hips", root_offset=(0, 98.5, 0))
    n = 50
    travel = np.stack([np.linspace(0, 150, n), 2 * np.sin(np.linspace(0, 9, n)), np.zeros(n)], 1)
    values = _values(body, n, 3, constant_positions=0.0, root_travel=travel)
    text = _bvh_text(body, values)
    read_err, trip_err, sk, mo, _ = _round_trip_error(tmp_path, text, "mixamo")
    assert read_err < 1e-9 and trip_err < 1e-6
    assert "translation_joint" not in sk.metadata["bvh"]
    np.testing.assert_allclose(joint_positions(sk, mo)[:, 0], values[:, :3], atol=1e-6)


def _quadruped(root_offset):
    leg = [(0, -30, 0), (0, -28, 4), (0, -14, -2), (0, -6, 3)]
    return _joint(
        "Pelvis", root_offset, POS + ROT,
        _limb("Spine", [(0, 2, 18), (0, 1, 20), (0, 0, 22), (0, 2, 20)], ROT),
        _limb("Tail", [(0, 0, -10), (0, -4, -14), (0, -6, -12)], ROT),
        _limb("LHind", [(8, -4, -4)] + leg, ROT),
        _limb("RHind", [(-8, -4, -4)] + leg, ROT),
    )


def test_quadruped_non_zero_root_offset(tmp_path):
    """Root channels are the root's position: the OFFSET is not added (Blender, three.js)."""
    off = np.array([0.0, 7.7, 1.5])
    root = _quadruped(off)
    n = 60
    travel = np.stack([np.zeros(n), 72 + np.sin(np.linspace(0, 6, n)), np.linspace(0, 300, n)], 1)
    values = _values(root, n, 4, constant_positions=0.0, root_travel=travel - off)
    text = _bvh_text(root, values)
    read_err, trip_err, sk, mo, back = _round_trip_error(tmp_path, text, "quadruped")
    assert read_err < 1e-9 and trip_err < 1e-6
    np.testing.assert_allclose(joint_positions(sk, mo)[:, 0], travel, atol=1e-6)
    np.testing.assert_allclose(sk.rest_translations[0], off)  # the rest pose stands at OFFSET
    assert "OFFSET 0 7.7 1.5" in back


def test_real_root_offset_cmu_16_15(tmp_path):
    """A real take whose root OFFSET is non-zero (CMU 16_15, cm): channels replace the OFFSET."""
    text = (DATA / "cmu_16_15_walk_60f.bvh").read_text()
    first = [float(v) for v in text.split("Frame Time")[1].splitlines()[1].split()[:3]]
    assert first == [6.939, 97.422, -151.953]  # == the root OFFSET: adding it doubles it
    read_err, trip_err, sk, mo, _ = _round_trip_error(tmp_path, text, "cmu_16_15")
    assert read_err < 1e-9 and trip_err < 1e-6
    np.testing.assert_allclose(joint_positions(sk, mo)[0, 0], first, atol=1e-12)


def test_real_amc2bvh_run(tmp_path):
    text = (DATA / "cmu_02_03_run_40f.bvh").read_text()
    read_err, trip_err, *_ = _round_trip_error(tmp_path, text, "run")
    assert read_err < 1e-9 and trip_err < 1e-6


def test_bundled_cmu_round_trip_fraction_of_height(cmu, tmp_path):
    text = cmu_walk_path().read_text()
    sub = text.split("Frames:")[0] + "Frames: 200\n" + "\n".join(
        text.split("Frame Time:")[1].splitlines()[0:201]).join(["Frame Time:", "\n"])
    read_err, trip_err, *_ = _round_trip_error(tmp_path, sub, "cmu01")
    assert read_err < 1e-9 and trip_err < 1e-6


def test_read_bvh_skeleton_uses_constant_positions(tmp_path):
    body = _biped(POS + ROT)
    values = _values(body, 5, 5, constant_positions=0.25)
    p = tmp_path / "c.bvh"
    p.write_text(_bvh_text(body, values))
    full, _ = read_bvh(p)
    np.testing.assert_array_equal(read_bvh_skeleton(p).rest_matrices, full.rest_matrices)


def test_carrier_kept_when_other_joints_vary_and_ignored(tmp_path):
    """A second varying joint is refused; with 'ignore' it is dropped, the carrier still read."""
    body = _biped(POS + ROT)
    root = _joint("reference", (0, 0, 0), POS + ROT, body)
    n = 20
    travel = np.stack([np.linspace(0, 100, n), np.full(n, 90.0), np.zeros(n)], axis=1)
    wobble = np.stack([np.zeros(n), 10 + np.sin(np.linspace(0, 3, n)), np.zeros(n)], axis=1)
    values = _values(root, n, 6, constant_positions=0.0,
                     varying={"Hips": travel, "Spine": wobble})
    values[:, :6] = 0.0
    p = tmp_path / "wobble.bvh"
    p.write_text(_bvh_text(root, values))
    with pytest.raises(BVHError, match=r"wobble\.bvh: BVH: joints 'Spine' \(line \d+, varies by "):
        read_bvh(p)
    sk, mo = read_bvh(p, joint_positions="ignore")
    assert sk.metadata["bvh"]["translation_joint"] == "Hips"
    assert sk.metadata["bvh"]["dropped_position_channels"] == {"Spine": POS}
    np.testing.assert_allclose(joint_positions(sk, mo)[:, sk.index("Hips")], travel, atol=1e-6)
