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
        outline = d.race_horse_outline(int(f))
        assert outline and len(outline[0]) > 500
        mask = d.race_horse_mask(int(f))
        assert mask.shape == frames[int(f)].shape[:2]
        dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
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


def test_otsu_outline_traces_holes_between_legs():
    img = np.full((100, 120), 220, np.uint8)
    img[20:80, 20:100] = 30  # a dark block ...
    img[40:60, 50:70] = 220  # ... with a light hole
    outline = d.otsu_outline(img, blur=0, min_area=100, hole_below=0.0)
    assert len(outline) == 2
    # a hole in the upper part of the silhouette (a light patch of the coat) is not traced
    assert len(d.otsu_outline(img, blur=0, min_area=100, hole_below=0.6)) == 1
    outer, hole = outline
    assert outer[:, 0].min() == pytest.approx(20.5) and outer[:, 0].max() == pytest.approx(99.5)
    # traced on the silhouette pixels around the hole (columns 49 and 70)
    assert hole[:, 0].min() == pytest.approx(49.5) and hole[:, 0].max() == pytest.approx(70.5)
    mask = d.otsu_mask(img, blur=0, min_area=100)
    assert mask[30, 30] and not mask[50, 60] and not mask[5, 5]


# ------------------------------------------------------------------ the gallop plate
@pytest.fixture(scope="module")
def plate():
    return d.gallop_plate_frames()


def test_plate_is_cut_into_twelve_equal_frames(plate):
    video = d.gallop_plate()
    assert len(video) == 12
    assert plate.shape[0] == 12 and plate.shape[3] == 3
    assert video.shape == plate.shape
    assert 400 < plate.shape[1] < 470 and 400 < plate.shape[2] < 480


def test_plate_boxes_follow_the_dark_borders():
    import cv2

    grey = cv2.imread(str(d.gallop_plate_path()), cv2.IMREAD_GRAYSCALE).astype(float)
    boxes = d.gallop_plate_boxes()
    assert boxes.shape == (12, 4)
    w, h = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    assert (w > 430).all() and (h > 430).all()
    for x0, y0, x1, y1 in boxes:
        inside = grey[y0 + 20: y1 - 20, x0 + 20: x1 - 20]
        assert np.percentile(inside, 75) > 150  # light wall
    # the column just left of photographs 2-6 is border (dark) in the middle rows
    for x0, y0, _, y1 in boxes[1:6]:
        assert np.percentile(grey[y0 + 50: y1 - 50, x0 - 3], 75) < 120
    # photographs of one row line up and do not overlap
    for row in (boxes[:6], boxes[6:]):
        assert (row[1:, 0] >= row[:-1, 2]).all()


def test_plate_boxes_reject_a_plate_without_gaps():
    with pytest.raises(ValueError, match="gap"):
        d.gallop_plate_boxes(np.full((1008, 2872), 200, np.uint8))


def test_plate_landmarks_and_contacts(plate):
    t = d.gallop_plate_landmarks()
    assert t.bodyparts == list(d.HORSE10_BODYPARTS)
    assert t.points.shape == (12, 22, 2)
    ok = np.isfinite(t.points).all(axis=2)
    assert (ok == np.isfinite(t.likelihood)).all()
    assert ok.sum() >= 12 * 22 - 10
    h, w = plate.shape[1:3]
    p = t.points[ok]
    assert (p >= 0).all() and (p[:, 0] < w).all() and (p[:, 1] < h).all()
    contacts = d.gallop_plate_contacts()
    assert list(contacts.index) == list(range(12))
    assert (contacts.sum() >= 2).all()  # every hoof is down in at least two photographs
    assert contacts.sum(axis=1).min() == 0  # a suspension phase
    for name in contacts.columns:
        y = t.points[:, t.bodyparts.index(name), 1]
        on = (contacts[name] == 1).to_numpy()
        ground = np.array([d.ground_row(f) for f in plate])
        assert (np.abs(y[on] - ground[on]) < 16).all(), name
        assert (y[~on & np.isfinite(y)] < ground[~on & np.isfinite(y)] + 4).all(), name


def test_plate_landmarks_lie_on_the_otsu_silhouette(plate):
    import cv2

    t = d.gallop_plate_landmarks()
    dist_visible = []
    for r in range(12):
        mask = d.gallop_plate_mask(r)
        assert mask.shape == plate.shape[1:3]
        dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
        for j in range(22):
            x, y = t.points[r, j]
            if not np.isfinite(x):
                continue
            dd = dist[int(y), int(x)]
            assert dd < 20, (r, t.bodyparts[j], dd)
            if t.likelihood[r, j] == 1:
                dist_visible.append(dd)
    assert np.mean(np.array(dist_visible) <= 3) >= 0.9


def test_package_data_ships_every_bundled_file():
    import ast
    import fnmatch
    import re
    from pathlib import Path

    root = Path(d.__file__).resolve().parents[2]
    pyproject = root / "pyproject.toml"
    if not pyproject.is_file():
        pytest.skip("installed package: no pyproject.toml beside it")
    line = re.search(r'^"fauna_nb\.data"\s*=\s*(\[.*\])', pyproject.read_text(), re.M)
    assert line, "no package-data line for fauna_nb.data in pyproject.toml"
    patterns = ast.literal_eval(line.group(1))
    for f in d.data_dir().iterdir():
        if f.is_file() and f.suffix != ".py":
            assert any(fnmatch.fnmatch(f.name, p) for p in patterns), f.name


def test_leg_outline_is_below_the_body_and_near_the_leg_landmarks(tracks):
    legs = [b for b in tracks.bodyparts if b.startswith(("Near", "Off"))]
    for f in (0, 12, 24):
        r = [int(x) for x in tracks.frame_labels].index(f)
        runs = d.race_horse_leg_outline(f)
        assert runs and sum(len(c) for c in runs) > 300
        ys = np.concatenate([c[:, 1] for c in runs])
        stifle = tracks.points[r, tracks.bodyparts.index("Stifle"), 1]
        assert ys.min() > min(stifle, tracks.points[r, tracks.bodyparts.index("Girth"), 1])
        pts = tracks.points[r, [tracks.bodyparts.index(b) for b in legs]]
        dist = d.outline_distance(pts, runs)
        # leg joints lie inside the limb, a limb half-width (< 12 px) from its outline
        assert np.nanmedian(dist) < 8 and np.nanmax(dist) < 25
    with pytest.raises(ValueError, match="not annotated"):
        d.race_horse_leg_outline(1)


def test_outline_distance():
    outline = [np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])]
    dist = d.outline_distance([[1.0, 3.0], [np.nan, 0.0], [5.0, 4.0]], outline)
    assert dist[0] == pytest.approx(3.0) and np.isnan(dist[1]) and dist[2] == pytest.approx(5.0)
    with pytest.raises(ValueError):
        d.outline_distance([[0, 0]], [])
