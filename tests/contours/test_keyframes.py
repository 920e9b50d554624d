"""Key-frame workflow: forward + backward runs blended by time; only changed spans re-tracked."""

import numpy as np
import pytest
from contour_scenes import blob, render, rigid
from test_keypoints import textured_scene

from fauna_nb.contours import ContourTrack, FrameStatus
from fauna_nb.contours.contour import self_crossings
from fauna_nb.contours.keyframes import (
    blend_estimates,
    blend_trusted,
    key_spans,
    track_between_keys,
    trusted_prefix,
)
from fauna_nb.contours.keypoints import KeypointTrack
from fauna_nb.video.distinct import distinct_frames


def test_key_spans():
    assert key_spans([3, 5, 6, 9], 12) == [(None, 3), (3, 5), (6, 9), (9, None)]
    assert key_spans([0, 11], 12) == [(0, 11)]
    assert key_spans([], 5) == []


def test_blend_meets_both_keys_and_removes_drift():
    a, b = 0, 4
    truth = np.array([[float(t), 0.0] for t in range(5)])
    fw = truth[1:] + [[1.0, 0], [2.0, 0], [3.0, 0], [4.0, 0]]  # forward drifts 1 px/frame
    bw = truth[:-1].copy()  # backward exact
    out, dis = blend_estimates(fw, bw, a, b, truth[a], truth[b])
    np.testing.assert_allclose(out, truth[1:4])  # linear drift removed exactly
    np.testing.assert_allclose(dis, 0.0, atol=1e-12)
    out, dis = blend_estimates(fw, bw, a, b, truth[a], truth[b], drift=False)
    np.testing.assert_allclose(out[:, 0], truth[1:4, 0] + np.array([1, 2, 3]) * [0.75, 0.5, 0.25])
    np.testing.assert_allclose(dis, [1, 2, 3])


def test_trusted_prefix_stops_at_the_first_failed_step():
    fb = np.array([0.2, 0.5, 3.0, 0.1, 0.1])
    ncc = np.array([0.9, 0.9, 0.9, 0.9, 0.9])
    np.testing.assert_array_equal(trusted_prefix(fb, ncc, fb=1.0, ncc_min=0.5),
                                  [True, True, False, False, False])
    ncc[0] = 0.1  # a bad appearance match fails the first step already
    assert not trusted_prefix(fb, ncc, fb=1.0, ncc_min=0.5).any()
    assert not trusted_prefix([np.nan], [0.9]).any()  # unknown error: not trusted


def test_blend_trusted_takes_the_trusted_run_and_bridges_the_gap():
    a, b = 0, 10
    truth = np.column_stack([np.arange(11.0) ** 2 / 10, np.zeros(11)])  # accelerating
    lost = np.array([50.0, 50.0])  # where a lost run ends up (the background)
    fw = truth[1:].copy()
    fw[4:] = lost  # forward right on frames 1..4, then lost
    bw = truth[:-1].copy()
    bw[:7] = lost  # backward right on frames 7..9, lost before
    tf = np.arange(1, 11) <= 4
    tb = np.arange(0, 10) >= 7
    out, dis = blend_trusted(fw, bw, truth[a], truth[b], tf, tb)
    np.testing.assert_allclose(out[:4], truth[1:5])  # the forward run where trusted
    np.testing.assert_allclose(out[6:], truth[7:10])  # the backward run where trusted
    # frames 5, 6: bridged linearly between frame 4 (forward) and frame 7 (backward)
    np.testing.assert_allclose(out[4:6], truth[4] + np.outer([1 / 3, 2 / 3], truth[7] - truth[4]))
    assert np.isnan(dis).all()  # the runs are never both trusted here
    # the plain time blend of the same runs is pulled toward the lost positions
    plain, _ = blend_estimates(fw, bw, a, b, truth[a], truth[b], drift=False)
    assert np.abs(plain - truth[1:10]).max() > 10 * np.abs(out - truth[1:10]).max() + 1


def test_blend_trusted_overlap_is_continuous_and_removes_drift():
    a, b = 0, 6
    truth = np.column_stack([np.arange(7.0), np.zeros(7)])
    fw = truth[1:] + [[0.5 * t, 0] for t in range(1, 7)]  # drifts, trusted to the end
    bw = truth[:-1].copy()
    out, dis = blend_trusted(fw, bw, truth[a], truth[b], np.ones(6, bool), np.ones(6, bool))
    np.testing.assert_allclose(out, truth[1:6], atol=1e-12)  # drift removed, runs agree
    np.testing.assert_allclose(dis, 0.0, atol=1e-12)


def _moving_keypoints(frames, offs, keys, starts):
    kps = []
    for i, p in enumerate(starts):
        k = KeypointTrack(f"k{i}", len(frames))
        for f in keys:
            k.set_frame(f, p + offs[f])
        kps.append(k)
    return kps


def test_keypoints_between_keys_beat_linear_interpolation():
    # texture moving along a curve (non-linear in time)
    frames, offs = textured_scene(13, step=(3.0, 1.0))
    offs = offs.copy()
    import cv2

    for t in range(len(frames)):  # add a vertical bob: integer shifts of the frames
        bob = int(round(6 * np.sin(t / 2)))
        frames[t] = np.roll(frames[t], bob, axis=0)
        offs[t, 1] += bob
    assert cv2 is not None
    keys = [0, 6, 12]
    starts = np.array([[70.0, 60.0], [110.0, 90.0]])
    kps = _moving_keypoints(frames, offs, keys, starts)
    res = track_between_keys(frames, kps)
    truth = starts[None] + offs[:, None]
    est = np.array([k.points for k in kps]).transpose(1, 0, 2)
    between = [t for t in range(13) if t not in keys]
    err = np.linalg.norm(est[between] - truth[between], axis=-1).mean()
    lin = np.array([[np.interp(between, keys, truth[keys, i, d]) for d in range(2)]
                    for i in range(2)]).transpose(2, 0, 1)
    err_lin = np.linalg.norm(lin - truth[between], axis=-1).mean()
    assert err < 0.5 and err < 0.2 * err_lin, (err, err_lin)
    assert set(res.table["span"]) == {"0-6", "6-12"}
    assert (kps[0].status[between] == FrameStatus.TRACKED).all()
    assert kps[0].undo() == "track_between_keys"  # one undo step
    assert kps[0].present_frames().tolist() == keys


def test_correction_propagates_both_ways_and_only_affected_spans_rerun():
    frames, offs = textured_scene(13)
    keys = [0, 6, 12]
    starts = np.array([[90.0, 70.0]])
    (k,) = _moving_keypoints(frames, offs, keys, starts)
    first = track_between_keys(frames, [k])
    again = track_between_keys(frames, [k], done=first.signatures)
    assert again.skipped == 2 and again.table.empty
    k.move_point(6, starts[0] + offs[6] + [4.0, 0.0])  # the user corrects the middle key
    third = track_between_keys(frames, [k], done=again.signatures)
    assert third.skipped == 0 and set(third.table["span"]) == {"0-6", "6-12"}
    # the correction shows on both sides, fading with the distance in time
    shift = k.points[:, 0] - (starts[0, 0] + offs[:, 0])
    assert 1.5 < shift[4] < 3.5 and 1.5 < shift[8] < 3.5
    assert abs(shift[1]) < 1.2 and abs(shift[11]) < 1.2
    k.move_point(12, starts[0] + offs[12])  # unchanged position, same key: span 6-12 unchanged
    fourth = track_between_keys(frames, [k], done=third.signatures)
    assert fourth.skipped == 2


def test_contours_between_keys_with_repeated_frames():
    shape0 = blob(48)
    pictures, polys = [], []
    for k in range(7):
        poly = rigid(shape0, 0.05 * np.sin(k), (150 + 8 * k + 6 * np.sin(k), 120 + 5 * np.cos(k)))
        pictures.append(render(poly, shape=(240, 320)))
        polys.append(poly)
    reps = [2, 3, 2, 2, 3, 2, 2]
    frames = np.stack([p for p, r in zip(pictures, reps, strict=True) for _ in range(r)])
    first = np.cumsum([0] + reps[:-1])
    d = distinct_frames(frames, fps=10.0)
    assert d.first.tolist() == first.tolist()
    tr = ContourTrack("c", len(frames), closed=True)
    for k in (0, 3, 6):
        tr.set_frame(int(first[k]), polys[k][::4])
    track_between_keys(frames, [tr], distinct=d)
    for k in (1, 2, 4, 5):
        frs = np.flatnonzero(d.group == k)
        err = np.linalg.norm(tr.points[frs[0]] - polys[k][::4], axis=1).mean()
        assert err < 1.0, (k, err)
        for f in frs[1:]:  # repeated frames get their picture's contour
            np.testing.assert_array_equal(tr.points[f], tr.points[frs[0]])
        assert not self_crossings(tr.points[frs[0]], closed=True).size
    rep = np.flatnonzero(d.group == 3)[1]
    assert tr.status[rep] == FrameStatus.COPIED  # the key picture's repeats
    q = tr.quality
    assert np.isfinite(q.confidence[first[1]]) and 0 <= q.confidence[first[1]] <= 1


def test_bad_input():
    frames, _ = textured_scene(4)
    k = KeypointTrack("k", 4)
    with pytest.raises(ValueError, match="no USER"):
        track_between_keys(frames, [k])
    with pytest.raises(ValueError, match="no tracks"):
        track_between_keys(frames, [])
    with pytest.raises(TypeError):
        track_between_keys(frames, ["k"])
    k.set_frame(0, (50.0, 50.0))
    with pytest.raises(ValueError, match="frames"):
        track_between_keys(frames, [k], frames=range(0, 9))
    with pytest.raises(ValueError, match="trust"):
        track_between_keys(frames, [k], trust={"fb_px": 2.0})
