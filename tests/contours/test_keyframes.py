"""Key-frame workflow: forward + backward runs blended by time; only changed spans re-tracked."""

import numpy as np
import pytest
from contour_scenes import blob, render, rigid
from test_keypoints import textured_scene

from fauna_nb.contours import ContourTrack, FrameStatus
from fauna_nb.contours.contour import self_crossings
from fauna_nb.contours.keyframes import blend_estimates, key_spans, track_between_keys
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
