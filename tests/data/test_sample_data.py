"""The bundled by-eye annotations of the Muybridge race horse load and agree with the frames."""

import numpy as np
import pytest

import fauna_nb.data as d
from fauna_nb.io.dlc import read_dlc


@pytest.fixture(scope="module")
def tracks():
    return d.race_horse_landmarks()


@pytest.fixture(scope="module")
def frames(tracks):
    video = d.race_horse()
    return {int(f): np.asarray(video[int(f)]) for f in tracks.frame_labels}


def test_landmarks_load_with_horse10_names(tracks):
    assert tracks.bodyparts == list(d.HORSE10_BODYPARTS)
    assert tracks.points.shape == (15, 22, 2)
    assert set(np.unique(tracks.likelihood[np.isfinite(tracks.likelihood)])) <= {0.5, 1.0}
    again = read_dlc(d.race_horse_landmarks_path())  # default threshold 0.6 drops estimated
    assert np.isnan(again.points[tracks.likelihood < 1]).all()
    assert np.isfinite(again.points[tracks.likelihood == 1]).all()


def test_annotated_frames_are_the_first_of_each_distinct_pose(tracks):
    groups = d.race_horse_distinct_poses()
    assert len(groups) == 15
    flat = [f for g in groups for f in g]
    assert flat == list(range(36))  # contiguous, first stride, no gaps
    assert [int(f) for f in tracks.frame_labels] == [g[0] for g in groups]


def test_distinct_pose_groups_match_frame_differences(frames):
    video = d.race_horse()
    groups = d.race_horse_distinct_poses()
    grey = {i: np.asarray(video[i]).astype(float).mean(2) for i in range(37)}
    for g in groups:
        for a, b in zip(g[:-1], g[1:], strict=True):
            assert np.abs(grey[a] - grey[b]).mean() < 2.0
    for g, h in zip(groups[:-1], groups[1:], strict=True):
        assert np.abs(grey[g[-1]] - grey[h[0]]).mean() > 10.0
    assert np.abs(grey[36] - grey[0]).mean() < 2.0  # the loop restarts


def test_landmarks_inside_frame(tracks, frames):
    h, w = frames[0].shape[:2]
    p = tracks.points
    assert np.isfinite(p).all()
    assert (p[..., 0] >= 0).all() and (p[..., 0] < w).all()
    assert (p[..., 1] >= 0).all() and (p[..., 1] < h).all()


def _chain(tracks, names):
    return [tracks.points[:, tracks.bodyparts.index(n)] for n in names]


@pytest.mark.parametrize("side", ["Near", "Off"])
def test_limb_chains_are_ordered(tracks, side):
    knee, fet, foot = _chain(tracks, [f"{side}knee", f"{side}frontfetlock", f"{side}frontfoot"])
    hock, hfet, hfoot = _chain(tracks, [f"{side}hindhock", f"{side}hindfetlock", f"{side}hindfoot"])
    elbow, stifle = _chain(tracks, ["Elbow", "Stifle"])
    # the carpus and hock are below the body line, the fetlocks below them or level when folded
    assert (knee[:, 1] > elbow[:, 1]).all()
    assert (hock[:, 1] > stifle[:, 1] - 40).all()
    # segment lengths stay plausible across frames (a left/right swap breaks them)
    for a, b in ((knee, fet), (hock, hfet)):
        length = np.linalg.norm(a - b, axis=1)
        assert (length > 25).all() and (length < 150).all()
    for a, b in ((fet, foot), (hfet, hfoot)):
        assert (np.linalg.norm(a - b, axis=1) < 60).all()


def test_contacts_agree_with_hoof_heights(tracks):
    contacts = d.race_horse_contacts()
    assert list(contacts.index) == [int(f) for f in tracks.frame_labels]
    for name in contacts.columns:
        y = tracks.points[:, tracks.bodyparts.index(name), 1]
        on = contacts[name].to_numpy() == 1
        assert (y[on] > 500).all(), name  # hooves on the ground line (y ~ 515)
        assert (y[~on] < 505).all(), name
    # every hoof lands once in the stride
    assert (contacts.sum() >= 1).all()


def test_landmarks_lie_on_the_otsu_silhouette(tracks, frames):
    import cv2

    dist_visible = []
    for r, f in enumerate(tracks.frame_labels):
        img = frames[int(f)]
        mask = np.zeros(img.shape[:2], np.uint8)
        outline = d.race_horse_outline(int(f))
        assert outline and len(outline[0]) > 500
        cv2.drawContours(mask, [np.round(c - 0.5).astype(np.int32)[:, None] for c in outline],
                         -1, 255, -1)
        dist = cv2.distanceTransform(255 - mask, cv2.DIST_L2, 3)
        for j in range(tracks.n_bodyparts):
            x, y = tracks.points[r, j]
            dd = dist[int(y), int(x)]
            assert dd < 20, (f, tracks.bodyparts[j], dd)
            if tracks.likelihood[r, j] == 1:
                dist_visible.append(dd)
    dist_visible = np.array(dist_visible)
    assert np.median(dist_visible) == 0.0
    assert np.mean(dist_visible <= 3) >= 0.85


def test_otsu_outline_rejects_bad_input():
    with pytest.raises(ValueError, match="uint8"):
        d.otsu_outline(np.zeros((10, 10), float))
