"""KeypointTrack (edits, undo, state) and track_keypoints on a textured synthetic scene."""

import numpy as np
import pytest

from fauna_nb.contours import FrameStatus
from fauna_nb.contours.keypoints import KeypointTrack, track_keypoints


def textured_scene(n_frames=12, *, step=(3.0, 1.0), seed=1, shape=(160, 220)):
    """A random texture moving ``step`` px per frame (integer shifts of one big image).

    Returns ``(frames (n, h, w, 3) uint8, offsets (n, 2))``: a point ``p`` of
    frame 0 is at ``p + offsets[t]`` in frame t.
    """
    import cv2

    rng = np.random.default_rng(seed)
    h, w = shape
    big = cv2.GaussianBlur(rng.uniform(0, 255, (h + 80, w + 80)).astype(np.float32), (0, 0), 2.0)
    big = cv2.normalize(big, None, 20, 235, cv2.NORM_MINMAX)
    frames, offs = [], []
    for t in range(n_frames):
        dx, dy = int(round(step[0] * t)), int(round(step[1] * t))
        img = big[40 - dy:40 - dy + h, 40 - dx:40 - dx + w]
        frames.append(np.repeat(img[..., None], 3, axis=2).astype(np.uint8))
        offs.append((dx, dy))
    return np.stack(frames), np.array(offs, dtype=float)


def test_edits_status_and_undo():
    k = KeypointTrack.from_points("hoof", 10, 2, (5.0, 6.0))
    assert k.user_frames().tolist() == [2] and k.confidence[2] == 1.0
    assert not k.can_undo
    k.move_point(5, (7.0, 8.0))
    k.set_frame(6, (1.0, 1.0), FrameStatus.TRACKED)
    assert k.status[6] == FrameStatus.TRACKED and k.present_frames().tolist() == [2, 5, 6]
    assert k.undo() == "set_frame" and not k.has_frame(6)
    k.clear_frame(5)
    assert not k.has_frame(5)
    k.undo()
    np.testing.assert_array_equal(k.points[5], [7.0, 8.0])
    with pytest.raises(IndexError):
        k.set_frame(10, (0, 0))
    with pytest.raises(ValueError):
        k.set_frame(1, (np.nan, 0))
    with pytest.raises(ValueError, match="ABSENT"):
        k.set_frame(1, (0, 0), FrameStatus.ABSENT)


def test_state_round_trip_and_bad_state():
    k = KeypointTrack.from_points("eye", 6, 0, (3.0, 4.0), color="#00FF00")
    k._write_frames([1, 2], np.array([[4.0, 4.0], [5.0, 4.0]]), FrameStatus.TRACKED, "track",
                    confidence=[0.9, 0.2], fb_error=[0.1, 3.0], ncc=[0.95, 0.4])
    meta, arrays = k.to_state()
    back = KeypointTrack.from_state(meta, arrays)
    for name in ("points", "status", "confidence", "fb_error", "ncc"):
        np.testing.assert_array_equal(getattr(back, name), getattr(k, name))
    assert back.color == "#00ff00"
    arrays["points"] = arrays["points"][:3]
    with pytest.raises(ValueError, match="shape"):
        KeypointTrack.from_state(meta, arrays)
    with pytest.raises(ValueError, match="format"):
        KeypointTrack.from_state({"format": "x"}, arrays)


def test_from_array_marks_labels_as_user():
    pts = np.full((5, 2), np.nan)
    pts[[0, 3]] = [[1, 2], [3, 4]]
    k = KeypointTrack.from_array("nose", pts)
    assert k.user_frames().tolist() == [0, 3]
    with pytest.raises(ValueError):
        KeypointTrack.from_array("nose", np.zeros((5, 3)))


@pytest.mark.parametrize("options", [{}, {"prior": "none", "refine": True},
                                     {"redetect": True}], ids=["dis", "lk", "redetect"])
def test_follows_moving_texture(options):
    frames, offs = textured_scene()
    starts = np.array([[60.5, 50.5], [100.2, 80.7], [140.0, 60.0]])
    kps = [KeypointTrack.from_points(f"k{i}", len(frames), 0, p) for i, p in enumerate(starts)]
    res = track_keypoints(frames, kps, range(len(frames)), **options)
    truth = starts[None] + offs[:, None]
    est = np.array([k.points for k in kps]).transpose(1, 0, 2)
    err = np.linalg.norm(est - truth, axis=-1)
    assert err.max() < 0.5, err.max()
    assert (np.array([k.status[1:] for k in kps]) == FrameStatus.TRACKED).all()
    assert res.table["confidence"].between(0, 1).all()
    assert res.table["confidence"].median() > 0.7
    kps[0].undo()  # the run is one undo step
    assert kps[0].present_frames().tolist() == [0]


def test_backward_and_user_frames_kept():
    frames, offs = textured_scene()
    p0 = np.array([80.0, 70.0])
    k = KeypointTrack.from_points("k", len(frames), 11, p0 + offs[11])
    wrong = p0 + offs[5] + [3.0, 0.0]  # the user's (deliberately shifted) key frame
    k.move_point(5, wrong)
    track_keypoints(frames, k, range(11, -1, -1))
    np.testing.assert_array_equal(k.points[5], wrong)  # never overwritten
    assert k.status[5] == FrameStatus.USER
    # the walk continues from the user's frame: the shift carries on before it
    np.testing.assert_allclose(k.points[2], p0 + offs[2] + [3.0, 0.0], atol=0.5)
    np.testing.assert_allclose(k.points[8], p0 + offs[8], atol=0.5)


def test_lost_point_gets_low_confidence():
    frames, _ = textured_scene(4)
    frames = frames.copy()
    frames[2:] = 128  # the texture vanishes: nothing to follow
    k = KeypointTrack.from_points("k", len(frames), 0, (80.0, 70.0))
    track_keypoints(frames, k, range(4))
    assert k.confidence[2] < 0.3 and k.confidence[1] > 0.7


def test_bad_input():
    frames, _ = textured_scene(3)
    k = KeypointTrack.from_points("k", 3, 0, (50.0, 50.0))
    with pytest.raises(ValueError, match="unknown keypoint option"):
        track_keypoints(frames, k, range(3), window=3)
    with pytest.raises(ValueError, match="prior"):
        track_keypoints(frames, k, range(3), prior="magic")
    with pytest.raises(ValueError, match="consecutive"):
        track_keypoints(frames, k, [0, 2])
    with pytest.raises(ValueError, match="absent"):
        track_keypoints(frames, k, range(1, 3))
    with pytest.raises(ValueError, match="frames"):
        track_keypoints(frames[:2], k, range(2))
    with pytest.raises(TypeError):
        track_keypoints(frames, ["k"], range(3))


def test_dense_forward_backward_error_marks_the_step_that_went_wrong():
    frames, offs = textured_scene(8)
    rng = np.random.default_rng(5)
    frames[5] = rng.integers(0, 256, frames[5].shape, dtype=np.uint8)  # a frame of noise
    k = KeypointTrack.from_points("p", len(frames), 0, (110.0, 80.0))
    track_keypoints(frames, k, range(5))  # smooth motion: every step checks out
    assert (k.fb_error[1:5] < 0.5).all()
    np.testing.assert_allclose(k.points[1:5], [110.0, 80.0] + offs[1:5], atol=0.5)
    k.undo()
    track_keypoints(frames, k, range(7))
    assert k.fb_error[5] > 5 * max(k.fb_error[1:5].max(), 0.1)  # the noise frame stands out
    assert k.confidence[5] < 0.5 * k.confidence[1:5].min()
