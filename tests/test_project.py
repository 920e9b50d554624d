"""Project orchestration and project files: exact round trips, refusal of bad files."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fauna_nb
from fauna_nb.contours.contour_track import FrameStatus
from fauna_nb.model import Pose
from fauna_nb.view import Layer, Mode, ViewState, shared_view

N_FRAMES = 8


def _frames(n=N_FRAMES, w=160, h=120):
    """A dark square on a light background moving 2 px/frame to the right."""
    frames = np.full((n, h, w, 3), 210, np.uint8)
    for i in range(n):
        frames[i, 40:80, 30 + 2 * i : 70 + 2 * i] = 30
    return frames


@pytest.fixture(scope="module")
def video_file(tmp_path_factory):
    """The moving square written as an image sequence (a real file source with a path)."""
    import cv2

    folder = tmp_path_factory.mktemp("square")
    for i, f in enumerate(_frames()):
        cv2.imwrite(str(folder / f"f{i:03d}.png"), f[..., ::-1])
    return folder


def _random_project(video, seed: int) -> fauna_nb.Project:
    """A project with random contours, edits, anchors, key frames and a motion."""
    rng = np.random.default_rng(seed)
    p = fauna_nb.Project(video, name=f"random{seed}")
    for k in range(int(rng.integers(1, 4))):
        n = int(rng.integers(2, 7))
        frame = int(rng.integers(0, N_FRAMES))
        track = p.new_contour(rng.uniform(5, 115, (n, 2)), frame=frame)
        for f in rng.choice(N_FRAMES, size=3, replace=False):
            if f != frame:
                track.set_frame(int(f), rng.uniform(5, 115, (n, 2)), FrameStatus.TRACKED)
        if k == 0:
            p.anchor(track.name, frame=frame)
    pose = Pose(rng.normal(scale=0.05, size=(p.skeleton.n_segments, 3)), rng.normal(size=3))
    p.set_keyframe(int(rng.integers(0, N_FRAMES)), pose)
    if seed % 2:
        m = p.initial_motion()
        p.motion = fauna_nb.Motion(m.rotations + 0.01, m.root_translation, m.fps)
        p.residuals = rng.uniform(0, 3, N_FRAMES)
    shared_view(p).set_frame(int(rng.integers(0, N_FRAMES)))
    return p


def _assert_same(a: fauna_nb.Project, b: fauna_nb.Project) -> None:
    assert a.name == b.name and list(a.tracks) == list(b.tracks)
    for name, ta in a.tracks.items():
        tb = b.tracks[name]
        np.testing.assert_array_equal(ta.points, tb.points)
        np.testing.assert_array_equal(ta.status, tb.status)
        np.testing.assert_array_equal(ta.occluded, tb.occluded)
        assert (ta.closed, ta.color) == (tb.closed, tb.color)
    assert list(a.anchors) == list(b.anchors)
    for name, aa in a.anchors.items():
        ab = b.anchors[name]
        np.testing.assert_array_equal(aa.segment, ab.segment)
        np.testing.assert_array_equal(aa.local, ab.local)
        np.testing.assert_array_equal(aa.frame, ab.frame)
    assert a.keyframes == b.keyframes
    assert a.motion == b.motion
    if a.residuals is None:
        assert b.residuals is None
    else:
        np.testing.assert_array_equal(a.residuals, b.residuals)
    assert a.skeleton == b.skeleton
    assert a.camera == b.camera
    assert a.pipeline == b.pipeline
    va, vb = shared_view(a), shared_view(b)
    assert va.to_state()[0] == vb.to_state()[0]


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seed=st.integers(0, 10_000))
def test_save_load_round_trip_is_exact(video_file, tmp_path_factory, seed):
    p = _random_project(video_file, seed)
    path = tmp_path_factory.mktemp("rt") / "p.fauna"
    p.save(path)
    _assert_same(p, fauna_nb.Project.load(path))


def test_no_silent_overwrite_and_backup(video_file, tmp_path):
    p = _random_project(video_file, 1)
    path = tmp_path / "p.fauna"
    p.save(path)
    with pytest.raises(FileExistsError):
        p.save(path)
    p.new_contour([[1, 2], [3, 4]], name="later")
    p.save(path, overwrite=True)
    assert "later" in fauna_nb.Project.load(path).tracks
    assert (tmp_path / "p.fauna.bak").exists()


def test_truncated_and_corrupted_files_are_rejected(video_file, tmp_path):
    p = _random_project(video_file, 2)
    path = tmp_path / "p.fauna"
    p.save(path)
    data = path.read_bytes()
    bad = tmp_path / "truncated.fauna"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError):
        fauna_nb.Project.load(bad)
    assert bad.read_bytes() == data[: len(data) // 2]  # nothing changed on failure
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    corrupted = tmp_path / "corrupted.fauna"
    with zipfile.ZipFile(corrupted, "w") as z:
        for n, b in members.items():
            if n.endswith(".npz"):
                b = b[:-40] + bytes(40)
            z.writestr(n, b)
    with pytest.raises(ValueError):
        fauna_nb.Project.load(corrupted)


def test_crash_mid_save_keeps_previous_file(video_file, tmp_path, monkeypatch):
    p = _random_project(video_file, 3)
    path = tmp_path / "p.fauna"
    p.save(path)
    before = path.read_bytes()
    p.new_contour([[1, 2], [3, 4]], name="unsaved")
    import os

    def boom(*_a, **_k):
        raise OSError("simulated crash during rename")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="simulated crash"):
        p.save(path, overwrite=True)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert "unsaved" not in fauna_nb.Project.load(path).tracks


def test_moved_or_changed_video_is_reported(video_file, tmp_path):
    p = _random_project(video_file, 4)
    path = tmp_path / "p.fauna"
    p.save(path)
    other = fauna_nb.open_video(_frames())
    q = fauna_nb.Project.load(path, video=other)
    assert list(q.tracks) == list(p.tracks)
    array_project = fauna_nb.Project(fauna_nb.open_video(_frames()))
    array_project.save(tmp_path / "a.fauna")
    with pytest.raises(FileNotFoundError, match="video="):
        fauna_nb.Project.load(tmp_path / "a.fauna")


def test_contour_editing_api_and_errors(video_file):
    p = fauna_nb.Project(video_file)
    v = ViewState(p)  # the clicks of a canvas: a draft, then a contour, then appended points
    v.add_point([10, 10])
    assert not p.tracks and v.draft == [[10.0, 10.0]]
    v.add_point([20, 10])
    assert list(p.tracks) == ["contour1"] and v.selected == "contour1" and not v.draft
    v.add_point([30, 15])
    assert p.tracks["contour1"].n_points == 3
    p.move_point("contour1", 0, [12, 11], frame=0)
    p.translate_contour("contour1", [1, 1], frame=0)
    np.testing.assert_allclose(p.tracks["contour1"].points[0, 0], [13, 12])
    assert v.undo() == "translate"
    with pytest.raises(IndexError, match="out of range"):
        v.set_frame(N_FRAMES)
    with pytest.raises(IndexError, match="out of range"):
        p.pose(-1)  # work frames do not count from the end
    with pytest.raises(TypeError, match="an int"):
        p.pose(1.0)
    with pytest.raises(KeyError, match="no contour named"):
        p.move_point("nope", 0, [1, 1], frame=0)
    with pytest.raises(ValueError, match="mode"):
        v.set_mode("draw")
    with pytest.raises(ValueError, match="finite"):
        v.add_point([np.nan, 1])
    with pytest.raises(ValueError, match="finite"):
        p.append_point("contour1", [np.nan, 1], frame=0)
    with pytest.raises(ValueError, match="no contour is anchored"):
        p.pull()
    with pytest.raises(ValueError, match="absent in frame"):
        p.anchor("contour1", frame=5)


def test_observers_are_told_what_changed(video_file):
    p = fauna_nb.Project(video_file)
    v = shared_view(p)
    seen = []
    p.observe(seen.append)
    v.set_frame(3)
    p.new_contour([[1, 2], [3, 4]], frame=3)
    v.set_frame(3)  # no change: no event
    v.set_mode(Mode.EDIT)
    assert seen[0] == {"frame"} and "contours" in seen[1] and seen[2] == {"mode"}
    assert len(seen) == 3 and v.mode == "edit" and v.selected == "contour1"


def test_the_project_holds_no_view_state(video_file):
    p = fauna_nb.Project(video_file)
    p.new_contour([[1, 2], [3, 4]], frame=2)
    assert p._view is None  # nothing made a view: the project has none
    assert p.frame_status("contour1") == "ABSENT"  # frame=None without a view: frame 0
    studio_view = shared_view(p)  # the widgets' shared view, made on first use
    assert shared_view(p) is studio_view and studio_view.frame == 0
    studio_view.set_frame(2)
    assert p.frame_status("contour1") == "USER"  # frame=None: the frame the studio shows
    np.testing.assert_array_equal(p.display_image(), p.display_image(2, layer="original"))
    assert p.display_image(2, layer=Layer.PROCESSED).ndim == 2


def test_the_deprecated_view_api_still_works(video_file):
    p = fauna_nb.Project(video_file)
    with pytest.warns(DeprecationWarning, match="set_frame"):
        p.set_frame(4)
    with pytest.warns(DeprecationWarning, match="Project.view"):
        assert p.view.frame == 4 and p.view is shared_view(p)
    with pytest.warns(DeprecationWarning, match="add_point"):
        p.add_point([10, 10])
    with pytest.warns(DeprecationWarning, match="add_point"):
        p.add_point([20, 10])
    assert p.tracks["contour1"].has_frame(4) and shared_view(p).selected == "contour1"
    with pytest.warns(DeprecationWarning, match="set_mode"):
        p.set_mode("pan")
    with pytest.warns(DeprecationWarning, match="set_layer"):
        p.set_layer("processed")
    with pytest.warns(DeprecationWarning, match="select"):
        p.select(None)
    with pytest.warns(DeprecationWarning, match="select_joint"):
        p.select_joint(p.skeleton.names[1])
    with pytest.warns(DeprecationWarning, match="reporting_errors"), p.reporting_errors():
        raise ValueError("a bad click")
    v = shared_view(p)
    assert (v.mode, v.layer, v.selected, v.joint) == ("pan", "processed", None,
                                                      p.skeleton.names[1])
    assert v.errors == ["ValueError: a bad click"]


def test_tracking_through_the_project(video_file):
    p = fauna_nb.Project(video_file)
    # the square's right edge at x = 70 in frame 0, from y = 45 to 75
    p.new_contour(np.c_[np.full(6, 70.0), np.linspace(45, 75, 6)], name="edge")
    p.track(["edge"], start=0, stop=N_FRAMES - 1, progress=False)
    track = p.tracks["edge"]
    assert (track.status[1:] == FrameStatus.TRACKED).all()
    np.testing.assert_allclose(np.median(track.points[-1, :, 0]), 70 + 2 * (N_FRAMES - 1), atol=1)
    assert p.provenance[-1]["step"] == "track"


def test_autosave_writes_periodically(video_file, tmp_path):
    p = fauna_nb.Project(video_file)
    p.new_contour([[1, 2], [3, 4]])
    saver = p.autosave(tmp_path / "auto.fauna", interval_s=0.05)
    try:
        import time

        deadline = time.monotonic() + 10
        while not (tmp_path / "auto.fauna").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        saver.stop()
    assert list(fauna_nb.Project.load(tmp_path / "auto.fauna").tracks) == ["contour1"]


def test_adding_points_to_an_anchored_contour_reanchors_it(video_file):
    p = fauna_nb.Project(video_file)
    p.new_contour([[60, 80], [80, 80], [100, 80]], name="c")
    p.anchor("c", frame=0)
    assert p.anchors["c"].n_points == 3
    p.add_point([110, 85], name="c", frame=0)
    assert p.tracks["c"].n_points == 4 and p.anchors["c"].n_points == 4
    p.delete_point("c", 0, frame=0)
    assert p.anchors["c"].n_points == 3
    p.tracks["c"].set_frame(2, p.tracks["c"].points[0])
    p.tracks["c"].clear_frame(0)
    p.append_point("c", [40, 40], frame=2)  # the anchor frame 0 no longer has the contour
    assert "c" not in p.anchors


def test_fit_keyframe_puts_clicked_joints_on_their_pixels(video_file):
    p = fauna_nb.Project(video_file)
    truth = p.pose(0).copy()
    i = p.skeleton.index("RF_elbow")
    truth.rotations[i, 0] = 0.4
    from fauna_nb.model import forward_kinematics

    world = forward_kinematics(p.skeleton, truth)
    names = ["RF_carpus", "RF_fetlock"]
    targets = {n: p.camera.project(world[p.skeleton.index(n), :3, 3]) for n in names}
    pose = p.fit_keyframe(targets, frame=2)
    assert p.keyframe_frames() == [2]
    fitted = forward_kinematics(p.skeleton, pose)
    for n in names:
        err = np.linalg.norm(p.camera.project(fitted[p.skeleton.index(n), :3, 3]) - targets[n])
        assert err < 1.0, (n, err)
    df = p.motion_table(frames=range(1, 4))
    assert list(df.index) == [1, 2, 3]


# ---------------------------------------------------------------- tracking (key frames, quality)
def _repeated_square(reps=(2, 3, 2, 2, 3, 2)):
    """The moving square (4 px per picture) with each picture shown ``reps[k]`` times."""
    pics = _frames(len(reps) * 2)[::2]
    return np.stack([p for p, r in zip(pics, reps, strict=True) for _ in range(r)])


def test_track_between_keys_keypoints_and_contours_with_attention():
    from fauna_nb.contours.quality import TrackingQualityWarning

    frames = _frames(9)
    p = fauna_nb.Project(frames)
    c = p.new_contour([[30.0, 40.0], [50.0, 40.0], [70.0, 40.0]], name="top", frame=0)
    c.set_frame(8, np.array(c.points[0]) + [16.0, 0.0])
    kp = p.new_keypoint((30.0, 40.0), name="corner", frame=0)
    p.move_keypoint("corner", (46.0, 40.0), frame=8)
    # a contour drawn where there is no edge at all: every tracked frame needs the user
    p.new_contour([[100.0, 105.0], [130.0, 105.0], [150.0, 105.0]], name="nothing", frame=0)
    p.tracks["nothing"].set_frame(8, [[100.0, 105.0], [130.0, 105.0], [150.0, 105.0]])
    with pytest.warns(TrackingQualityWarning, match="contour 'nothing': frames 1-7") as rec:
        res = p.track(between_keys=True)
    assert set(res.table["name"]) == {"top", "corner", "nothing"}
    assert (c.status[1:8] == FrameStatus.TRACKED).all()
    np.testing.assert_allclose(kp.points[4], [38.0, 40.0], atol=1.0)  # the corner moved 2 px/frame
    table = p.needs_attention()
    assert set(table.columns) >= {"name", "kind", "frame", "reason", "confidence"}
    assert set(table.loc[table["name"] == "nothing", "frame"]) == set(range(1, 8))
    assert "top" not in set(table["name"]) and "corner" not in set(table["name"])
    assert len(rec) == 1
    assert p.next_attention_frame(0) == 1 and p.next_attention_frame(7) == 1
    again = p.track(between_keys=True, warn=False)
    assert again.skipped == 3 and again.table.empty  # nothing changed: nothing re-tracked
    assert p.undo_keypoint("corner") == "track_between_keys"


def test_distinct_frames_track_pull_and_tabulate():
    frames = _repeated_square()
    p = fauna_nb.Project(frames, fps=10.0)
    d = p.set_distinct_frames()
    assert d.first.tolist() == [0, 2, 5, 7, 9, 12]
    c = p.new_contour([[30.0, 40.0], [50.0, 40.0], [70.0, 40.0]], name="top", frame=0)
    p.track(start=0, warn=False, flow={"stride": 1})
    for g in d.groups():  # repeated frames share their picture's contour
        for f in g[1:]:
            np.testing.assert_array_equal(c.points[f], c.points[g[0]])
    p.anchor("top", frame=0)
    p.pull(distinct=True)
    m = p.current_motion()
    np.testing.assert_array_equal(m.rotations[3], m.rotations[2])
    df = p.motion_table()
    assert df.index.tolist() == d.first.tolist()
    np.testing.assert_allclose(df["time"].to_numpy().ravel(), np.arange(6) * 1.4 / 6)
    assert p.set_distinct_frames(None) is None and len(p.motion_table()) == len(frames)


def test_track_predict_model_needs_anchors():
    p = fauna_nb.Project(_frames())
    p.new_contour([[30.0, 40.0], [70.0, 40.0]], name="top", frame=0)
    with pytest.raises(ValueError, match="anchored"):
        p.track(start=0, predict="model", warn=False)
    with pytest.raises(KeyError):
        p.move_keypoint("nope", (1, 1))


def test_import_keypoints_as_key_frames():
    p = fauna_nb.Project(_frames(9))
    pts = np.full((9, 2, 2), np.nan)
    pts[:, 0] = [[30.0 + 2 * i, 40.0] for i in range(9)]
    pts[4, 1] = [50.0, 50.0]
    kps = p.import_keypoints(pts, ["corner", "other"], frames=[0, 4, 8])
    assert kps[0].user_frames().tolist() == [0, 4, 8] and kps[1].user_frames().tolist() == [4]
    p.track(between_keys=True, warn=False)
    np.testing.assert_allclose(p.keypoints["corner"].points[2], [34.0, 40.0], atol=1.0)
    with pytest.raises(ValueError, match="shape"):
        p.import_keypoints(pts[:, :1], ["a", "b"])
    with pytest.raises(ValueError, match="frames"):
        p.import_keypoints(pts[:5], ["a", "b"])
