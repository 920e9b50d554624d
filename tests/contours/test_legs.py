"""Tests for fauna_nb.contours.legs (leg chains re-placed between key frames)."""

import cv2
import numpy as np
import pytest

from fauna_nb.contours import FrameStatus, KeypointTrack
from fauna_nb.contours.legs import LEG_REFINE, chain_viterbi, refine_chains, signed_distance

NAMES = ("top", "knee", "fetlock", "hoof")
CHAIN = {"leg": NAMES}
TOP = np.array([100.0, 40.0])
BONES = (40.0, 40.0, 30.0)


def _leg(angle_deg):
    """Joint pixels of a straight leg hanging from TOP, swung by ``angle_deg``."""
    a = np.radians(angle_deg)
    d = np.array([np.sin(a), np.cos(a)])
    pts = [TOP]
    for b in BONES:
        pts.append(pts[-1] + b * d)
    return np.array(pts)


def _frame(joints, rng):
    """A light, textured ground with the dark leg drawn through ``joints`` (uint8 RGB)."""
    img = np.full((200, 200), 205.0) + rng.normal(0, 3, (200, 200))
    body = np.array([[60, 0], [140, 0], [140, 45], [60, 45]], np.int32)
    cv2.fillPoly(img, [body], 50)
    for p, q in zip(joints[:-1], joints[1:], strict=True):
        cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in q), 45, 9)
    for p in joints[1:-1]:  # knobbly joints, as fetlocks and knees are
        cv2.circle(img, tuple(int(v) for v in p), 7, 35, -1)
    img = cv2.GaussianBlur(np.clip(img, 0, 255).astype(np.uint8), (3, 3), 0)
    return np.repeat(img[..., None], 3, axis=2)


@pytest.fixture
def scene():
    rng = np.random.default_rng(0)
    angles = (-30.0, 0.0, 30.0)
    truth = np.array([_leg(a) for a in angles])
    video = np.stack([_frame(t, rng) for t in truth])
    tracks = []
    for j, name in enumerate(NAMES):
        kp = KeypointTrack(name, 3)
        kp.set_frame(0, truth[0, j])
        kp.set_frame(2, truth[2, j])
        # the estimate between: linear interpolation of the keys (the chord: too high)
        kp._write_frames([1], 0.5 * (truth[0, j] + truth[2, j])[None], FrameStatus.TRACKED,
                         "test", confidence=np.array([0.0]))
        tracks.append(kp)
    masks = [(cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) < 128) for f in video]
    return video, truth, tracks, masks


def test_signed_distance_sign_and_size():
    m = np.zeros((20, 20), bool)
    m[5:15, 5:15] = True
    sd = signed_distance(m)
    assert sd[10, 10] > 3 and sd[0, 0] < -3
    assert abs(sd[5, 10]) <= 1.0
    with pytest.raises(ValueError, match="mask must be"):
        signed_distance(np.zeros((2, 2, 2), bool))


def test_chain_viterbi_prefers_right_bone_length_over_slightly_better_unary():
    top = [np.array([0.0]), np.array([[0.0, 0.0]])]
    # two candidates for the lower joint: 10 px away (bone 10) or 25 px (slightly cheaper)
    unaries = [top[0], np.array([0.5, 0.0])]
    positions = [top[1], np.array([[10.0, 0.0], [25.0, 0.0]])]
    pick, cost = chain_viterbi(unaries, positions, [10.0], sigma_bone=3.0)
    assert pick == [0, 0]
    assert cost == pytest.approx(0.5)
    # with a very loose bone the cheaper unary wins
    pick, _ = chain_viterbi(unaries, positions, [10.0], sigma_bone=1e3)
    assert pick == [0, 1]
    with pytest.raises(ValueError, match="one length per bone"):
        chain_viterbi(unaries, positions, [], sigma_bone=3.0)


def test_refine_chains_beats_linear_interpolation_between_keys(scene):
    video, truth, tracks, masks = scene
    before = np.array([t.points[1] for t in tracks])
    err_lin = np.linalg.norm(before[1:] - truth[1, 1:], axis=1)
    rep = refine_chains(video, tracks, CHAIN, anchors=("top",), masks=masks)
    after = np.array([t.points[1] for t in tracks])
    err = np.linalg.norm(after[1:] - truth[1, 1:], axis=1)
    assert err_lin[-1] > 10  # the chord is well off at the hoof
    assert err.mean() < 0.35 * err_lin.mean()
    assert err.max() < 5.0
    assert list(rep["chain"]) == ["leg"] and not rep["kept"].any()
    # the anchor and the user's key frames are untouched
    np.testing.assert_array_equal(tracks[0].points[1], before[0])
    for t, j in zip(tracks, range(4), strict=True):
        np.testing.assert_array_equal(t.points[[0, 2]], truth[[0, 2], j])
        assert 0.0 <= t.confidence[1] <= 1.0
    # one undo step per moved track brings the estimate back
    assert tracks[3].undo() == "refine_chains"
    np.testing.assert_array_equal(tracks[3].points[1], before[3])


def test_refine_chains_keeps_what_the_tracker_is_sure_of(scene):
    video, truth, tracks, masks = scene
    for t in tracks:
        t.confidence[1] = 0.9
    before = np.array([t.points[1] for t in tracks])
    rep = refine_chains(video, tracks, CHAIN, anchors=("top",), masks=masks)
    assert rep.empty
    np.testing.assert_array_equal(np.array([t.points[1] for t in tracks]), before)
    # asked to refine everything it does
    refine_chains(video, tracks, CHAIN, anchors=("top",), masks=masks,
                  options={"below_confidence": 2.0})
    assert np.linalg.norm(tracks[3].points[1] - truth[1, 3]) < 5.0


def test_refine_chains_rejects_bad_input(scene):
    video, _, tracks, _ = scene
    with pytest.raises(ValueError, match="unknown leg-refinement options"):
        refine_chains(video, tracks, CHAIN, options={"radius_px": 3})
    with pytest.raises(ValueError, match="radius must be"):
        refine_chains(video, tracks, CHAIN, options={"radius": -1})
    with pytest.raises(TypeError, match="KeypointTrack"):
        refine_chains(video, [object()], CHAIN)
    assert set(LEG_REFINE) >= {"radius", "w_sil", "sigma_bone"}
    # chains whose joints are not all tracked are skipped
    assert refine_chains(video, tracks, {"other": ("a", "b")}).empty


def test_track_between_keys_refines_legs_when_asked(scene):
    from fauna_nb.contours.keyframes import track_between_keys

    video, truth, _, masks = scene
    err = {}
    for refine in (None, {"chains": CHAIN, "anchors": ("top",)}):
        tracks = []
        for j, name in enumerate(NAMES):
            kp = KeypointTrack(name, 3)
            kp.set_frame(0, truth[0, j])
            kp.set_frame(2, truth[2, j])
            tracks.append(kp)
        track_between_keys(video, tracks, refine_legs=refine, masks=masks,
                           trust={"fb": 0.01, "ncc": 0.99})  # flow untrusted: bridged
        err[bool(refine)] = np.linalg.norm(tracks[3].points[1] - truth[1, 3])
        for t in tracks:
            assert t.status[1] == FrameStatus.TRACKED
    assert err[True] < 5.0 < err[False]


def test_carry_contour_follows_its_two_keypoints():
    from fauna_nb.contours.legs import carry_contour

    c = np.column_stack([np.zeros(5), np.linspace(0, 40, 5)]) + [3.0, 0.0]  # beside the bone
    ends = np.array([[0.0, 0.0], [0.0, 40.0]])
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])  # the bone turned by 90 degrees and moved
    new_ends = ends @ rot.T + [10.0, 5.0]
    out = carry_contour(c, c, ends, ends, new_ends, 0.3)
    np.testing.assert_allclose(out, c @ rot.T + [10.0, 5.0], atol=1e-9)
    # halfway between two different key contours: their mean (same ends)
    out = carry_contour(c, c + [2.0, 0.0], ends, ends, ends, 0.5)
    np.testing.assert_allclose(out, c + [1.0, 0.0], atol=1e-9)
    with pytest.raises(ValueError, match="u must be"):
        carry_contour(c, c, ends, ends, ends, 1.5)
    with pytest.raises(ValueError, match="contours must both be"):
        carry_contour(c, c[:3], ends, ends, ends, 0.5)


def test_snap_to_outline_moves_near_points_only():
    from fauna_nb.contours.legs import snap_to_outline

    m = np.zeros((60, 60), bool)
    m[10:50, 20:40] = True  # outline at x = 20.5 and x = 39.5 (boundary pixel centres)
    pts = np.array([[17.0, 20.0], [23.0, 30.0], [2.0, 40.0]])
    out = snap_to_outline(pts, m, max_dist=5.0)
    np.testing.assert_allclose(out[:2, 0], [20.5, 20.5])
    np.testing.assert_allclose(out[2], pts[2])  # 18 px away: stays
    with pytest.raises(ValueError, match="points must be"):
        snap_to_outline(np.zeros(3), m)
    # a snap that would make the contour cross itself is not made
    zig = np.array([[18.0, 20.0], [23.0, 22.0], [18.0, 24.0], [23.0, 26.0]])
    snapped = snap_to_outline(zig, m, max_dist=5.0)
    from fauna_nb.contours.contour import self_crossings

    assert not self_crossings(snapped).size
