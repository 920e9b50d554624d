"""Headless studio tests: build the app, call its handlers, assert on the Project."""

import numpy as np
import pytest

pytest.importorskip("ipycanvas")
pytest.importorskip("pythreejs")

import cv2  # noqa: E402

import fauna_nb  # noqa: E402
from fauna_nb.contours.contour_track import FrameStatus  # noqa: E402
from fauna_nb.widgets import Studio  # noqa: E402


def moving_disc_video(n=12, w=320, h=240, step=3.0):
    """A dark disc of radius 40 px on a light background moving 3 px/frame to the right."""
    frames = np.full((n, h, w, 3), 220, np.uint8)
    for i in range(n):
        cv2.circle(frames[i], (int(100 + step * i), 120), 40, (40, 30, 20), -1, cv2.LINE_AA)
    return frames


@pytest.fixture
def studio():
    project = fauna_nb.Project(fauna_nb.open_video(moving_disc_video(), fps=25))
    return Studio(project, canvas_width=320)


def test_clicks_create_and_extend_a_contour(studio):
    p = studio.project
    c = studio.canvas
    assert p.view.mode == "add"
    c.on_mouse_down(60, 120)
    assert p.tracks == {} and len(p.view.draft) == 1
    c.on_mouse_up(60, 120)
    c.on_mouse_down(100, 80)
    assert list(p.tracks) == ["contour1"] and p.view.selected == "contour1"
    c.on_mouse_down(140, 120)
    track = p.tracks["contour1"]
    assert track.n_points == 3
    np.testing.assert_allclose(track.points[0, 2], [140, 120])
    assert track.status[0] == FrameStatus.USER
    assert "3 points" in studio.status.value
    assert list(studio.contour.options) == ["contour1"]


def test_drag_moves_point_and_undo_restores_it_in_one_step(studio):
    p = studio.project
    p.new_contour([[60, 120], [100, 80], [140, 120]])
    studio.mode.value = "edit"
    assert p.view.mode == "edit"
    c = studio.canvas
    c.on_mouse_down(101, 81)
    for k in range(1, 6):
        c.on_mouse_move(101 + 2 * k, 81)
    c.on_mouse_up(111, 81)
    np.testing.assert_allclose(p.tracks["contour1"].points[0, 1], [110, 80])
    studio.undo_button.click()
    np.testing.assert_allclose(p.tracks["contour1"].points[0, 1], [100, 80])


def test_drag_on_line_translates_whole_contour(studio):
    p = studio.project
    p.new_contour([[60, 120], [100, 120]])
    p.set_mode("edit")
    c = studio.canvas
    c.on_mouse_down(80, 121)  # on the line, away from both points
    c.on_mouse_move(90, 131)
    c.on_mouse_up(90, 131)
    np.testing.assert_allclose(p.tracks["contour1"].points[0], [[70, 130], [110, 130]])


def test_delete_mode_removes_point(studio):
    p = studio.project
    p.new_contour([[60, 120], [100, 80], [140, 120]])
    p.set_mode("delete")
    studio.canvas.on_mouse_down(100, 80)
    assert p.tracks["contour1"].n_points == 2


def test_frame_change_from_timeline_and_keys(studio):
    p = studio.project
    studio.timeline.slider.value = 5
    assert p.view.frame == 5
    studio.timeline.next_button.click()
    assert p.view.frame == 6
    studio.on_key_down("ArrowLeft")
    assert p.view.frame == 5
    p.set_frame(2)
    assert studio.timeline.slider.value == 2
    before = studio.canvas.redraw_count
    p.set_frame(3)
    assert studio.canvas.redraw_count == before + 1


def test_run_tracking_from_the_panel(studio):
    p = studio.project
    # a contour on the right edge of the disc in frame 0 (centre 100, radius 40)
    ang = np.linspace(-0.6, 0.6, 7)
    p.new_contour(np.c_[100 + 40 * np.cos(ang), 120 + 40 * np.sin(ang)])
    studio.track_to.value = 8
    studio.run_tracking(background=False)
    track = p.tracks["contour1"]
    assert all(track.status[f] == FrameStatus.TRACKED for f in range(1, 9))
    # the disc moved 3 px/frame: the contour followed
    dx = np.nanmean(track.points[8, :, 0] - track.points[0, :, 0])
    assert dx == pytest.approx(24, abs=2)
    assert studio.track_progress.value == studio.track_progress.max
    assert not p.view.errors


def test_errors_appear_in_the_app(studio):
    studio.anchor_button.click()  # nothing selected
    assert studio.project.view.errors
    assert "Select a contour first" in studio.errors.value  # in the app's words
    assert studio.session.messages[-1].kind == "error"
    # the next success clears the error bar; the log keeps both
    studio.project.new_contour([[60, 120], [100, 80]])
    studio.anchor_button.click()
    assert studio.errors.value == ""
    assert "anchored contour1" in studio.log.value and "Select a contour first" in studio.log.value


def test_layer_switch_and_zoom(studio):
    p = studio.project
    studio.layer.value = "processed"
    assert p.view.layer == "processed"
    img = p.display_image()
    assert img.dtype == np.uint8 and img.ndim == 2
    studio.zoom_in.click()
    assert studio.canvas.viewport.zoom > 1.0
    # a click maps through the zoom to image coordinates
    vp = studio.canvas.viewport
    np.testing.assert_allclose(vp.to_image(vp.to_canvas([50.0, 60.0])), [50.0, 60.0])


def test_pose_sliders_set_keyframe(studio):
    p = studio.project
    studio.joint.value = "LF_fetlock"
    studio.angle_sliders[0].value = 10.0
    assert p.keyframe_frames() == [0]
    i = p.skeleton.index("LF_fetlock")
    assert np.degrees(p.pose(0).rotations[i, 0]) == pytest.approx(10.0, abs=1e-6)
    assert "key frame 0" in studio.timeline.marks.value


def test_bone_volumes_follow_rescale(studio):
    view = studio.view3d
    studio.show_volumes.value = True
    i = studio.project.skeleton.index("RF_carpus")
    mesh = view._volumes[i]
    assert mesh is not None and mesh.visible

    def radius_x():
        m = np.array(view._volumes[i].matrix).reshape(4, 4).T  # three.js column-major
        return np.linalg.norm(m[:3, 0])

    before = radius_x()
    assert before == pytest.approx(studio.project.skeleton["RF_carpus"].volume.radius_x)
    studio.conformation.value = "pony"
    studio.withers.value = 12.0
    studio.rescale_button.click()
    assert not studio.project.view.errors, studio.project.view.errors
    assert radius_x() < before
    assert radius_x() == pytest.approx(studio.project.skeleton["RF_carpus"].volume.radius_x)


def test_3d_view_follows_pose_and_camera_is_set_by_traits(studio):
    view = studio.view3d
    assert len(view.camera.quaternion) == 4 and view.controls.target != (0, 0, 0)
    before = np.array(view._bone_attr.array).copy()
    studio.joint.value = "RF_shoulder"
    studio.angle_sliders[0].value = 20.0
    after = np.array(view._bone_attr.array)
    assert np.abs(after - before).max() > 0.05


def _frontend_event(canvas, content):
    """Deliver a front-end message the way ipycanvas 0.14 does (the top layer's handler)."""
    canvas.widget._canvases[-1]._handle_frontend_event(None, content, [])


def test_wheel_uses_ipycanvas_signature_and_zooms_only_when_active(studio):
    c = studio.canvas
    studio.mode.value = "pan"
    # the pointer moves over the canvas, not clicked: the wheel is the page's
    _frontend_event(c, {"event": "mouse_move", "x": 200.0, "y": 100.0})
    _frontend_event(c, {"event": "mouse_wheel", "x": 0.0, "y": -100.0})
    assert c.wheel_events == 1 and c.viewport.zoom == pytest.approx(1.0)
    # after a click the wheel zooms about the pointer (the image point under it stays put)
    _frontend_event(c, {"event": "mouse_down", "x": 200.0, "y": 100.0})
    _frontend_event(c, {"event": "mouse_up", "x": 200.0, "y": 100.0})
    under = c.viewport.to_image([200.0, 100.0])
    _frontend_event(c, {"event": "mouse_wheel", "x": 0.0, "y": -100.0})
    assert c.viewport.zoom == pytest.approx(1.25)
    np.testing.assert_allclose(c.viewport.to_image([200.0, 100.0]), under, atol=1e-9)
    _frontend_event(c, {"event": "mouse_wheel", "x": 0.0, "y": 100.0})
    assert c.viewport.zoom == pytest.approx(1.0)
    # the pointer leaves: the wheel no longer zooms
    _frontend_event(c, {"event": "mouse_out", "x": 330.0, "y": 100.0})
    _frontend_event(c, {"event": "mouse_wheel", "x": 0.0, "y": -100.0})
    assert c.viewport.zoom == pytest.approx(1.0)
    assert not studio.project.view.errors


def test_grab_near_point_in_add_mode_drags_it_without_stray_point(studio):
    p = studio.project
    p.new_contour([[60, 120], [100, 80], [140, 120]])
    assert p.view.mode == "add"
    c = studio.canvas
    _frontend_event(c, {"event": "mouse_down", "x": 103.0, "y": 82.0})  # 3.6 px from point 1
    for k in range(1, 4):
        _frontend_event(c, {"event": "mouse_move", "x": 103.0 + 5 * k, "y": 82.0})
    _frontend_event(c, {"event": "mouse_up", "x": 118.0, "y": 82.0})
    track = p.tracks["contour1"]
    assert track.n_points == 3 and not p.view.draft
    np.testing.assert_allclose(track.points[0, 1], [115, 80])
    studio.undo_button.click()  # the whole drag is one undo step
    np.testing.assert_allclose(track.points[0, 1], [100, 80])
    # away from every point, add mode still adds
    _frontend_event(c, {"event": "mouse_down", "x": 200.0, "y": 200.0})
    assert track.n_points == 4


def test_one_handed_shortcuts_and_help(studio, tmp_path):
    p = studio.project
    p.new_contour([[60, 120], [100, 80]], frame=2)
    p.set_keyframe(7)
    p.set_frame(0)
    studio.on_key_down("f", False, False, False)  # next key frame
    assert p.view.frame == 2
    studio.on_key_down("f", False, False, False)
    assert p.view.frame == 7
    studio.on_key_down("F", True, False, False)  # previous key frame
    assert p.view.frame == 2
    studio.on_key_down("d", False, False, False)
    assert p.view.frame == 3
    studio.on_key_down("s", False, False, False)
    assert p.view.frame == 2
    # the contour exists only in frame 2: nothing between its frames needs attention
    studio.on_key_down("g", False, False, False)
    assert p.view.frame == 2 and "no other frame" in studio.log.value
    studio.on_key_down("?", False, False, False)
    assert studio.help.layout.display != "none" and "next key frame" in studio.help.value
    studio.save_path.value = str(tmp_path / "p.fauna")
    studio.on_key_down("w", False, False, False)
    assert (tmp_path / "p.fauna").exists() and "saved the project" in studio.log.value


def test_track_panel_follows_key_frames_and_presets(studio):
    p = studio.project
    ang = np.linspace(-0.6, 0.6, 7)
    pts = np.c_[100 + 40 * np.cos(ang), 120 + 40 * np.sin(ang)]
    p.new_contour(pts)
    p.set_frame(9)
    p.tracks["contour1"].set_frame(9, pts + [27, 0])  # a user frame at 9
    p.set_frame(4)
    assert (studio.track_from.value, studio.track_to.value) == (0, 9)
    studio.track_preset.value = "leg"
    assert studio.force_length.value == 1.0 and studio.force_length_mode.value == "absolute"
    forces = studio.forces()
    assert forces.length == 1.0 and forces.length_mode == "absolute"
    studio.track_direction.value = "backward"
    studio.track_from.value, studio.track_to.value = 5, 9
    studio.run_tracking(background=False, between=False)  # the "track span" button
    track = p.tracks["contour1"]
    assert all(track.status[f] == FrameStatus.TRACKED for f in range(5, 9))
    assert track.status[4] != FrameStatus.TRACKED
    assert "backward" in studio.log.value and not studio.session.error
    # the main button: every frame between the user's key frames 0 and 9, both ways
    studio.run_tracking(background=False)
    assert all(track.status[f] == FrameStatus.TRACKED for f in range(1, 9))
    assert track.status[0] == track.status[9] == FrameStatus.USER
    assert "between its key frames" in studio.log.value and not studio.session.error
    # from after to: an error in the app's words, no silent flip
    studio.track_from.value, studio.track_to.value = 9, 5
    studio.track_run.click()
    studio.wait(30)
    assert studio.track_direction.value == "backward" and "is after" in studio.errors.value


def test_status_line_is_true_per_frame(studio):
    p = studio.project
    p.new_contour([[60, 120], [100, 80], [140, 120], [150, 130]])
    assert "4 points here" in studio.status.value
    p.set_frame(5)
    assert "not in this frame" in studio.status.value and "4 points" not in studio.status.value
    assert "0 in this frame" in studio.status.value


def test_anchor_list_is_grouped_by_limb_and_side(studio):
    groups = dict(studio.anchor_group.options)
    assert "left fore limb" in groups.values() and "right hind limb" in groups.values()
    studio.anchor_group.value = "left fore limb"
    values = [v for _label, v in studio.anchor_candidates.options]
    assert values and all(v.startswith("segment:LF_") for v in values)


def test_layout_fits_the_output(studio):
    w = studio.canvas.widget
    assert w.layout.width == "100%" and w.layout.height == "auto"
    assert studio.views.layout.flex_flow == "row wrap"
    studio.view3d_place.value = "below"
    assert studio.views.layout.flex_flow == "column"
    studio.view3d_place.value = "hidden"
    assert studio.view3d_box.layout.display == "none"
    studio.view3d_place.value = "auto"
    assert studio.view3d_box.layout.display is None


def test_play_and_pause_from_the_timeline(studio):
    import time

    p = studio.project
    tl = studio.timeline
    tl.player.fps = 200.0
    tl.play_button.value = True
    assert studio.session.playing
    assert studio.view3d.widget.layout.visibility == "hidden"  # waits while playing
    deadline = time.monotonic() + 10
    while p.view.frame < 4 and time.monotonic() < deadline:
        time.sleep(0.01)
    tl.play_button.value = False
    stopped = p.view.frame
    time.sleep(0.1)
    assert p.view.frame == stopped >= 4 and not studio.session.playing
    assert tl.slider.value == stopped and tl.play_button.icon == "play"
    assert studio.view3d.widget.layout.visibility is None
    # the 3D view waited while playing and caught up at the pause
    world = p.world_transforms(stopped)
    np.testing.assert_allclose(
        np.array(studio.view3d._joint_attr.array), world[:, :3, 3].astype(np.float32), atol=1e-6
    )


def test_3d_view_defaults_readable(studio):
    view = studio.view3d
    assert any(m is not None and m.visible for m in view._volumes)
    assert view.controls.rotateSpeed < 1.0
    # the first view aims at the scene's origin, where the model's centre was put
    np.testing.assert_allclose(view.controls.target, [0, 0, 0], atol=1e-9)
    target = np.array(view.controls.target) + view._centre  # back to world coordinates
    joints = studio.project.world_transforms()[:, :3, 3]
    assert np.all(target >= joints.min(axis=0) - 1e-9)
    assert np.all(target <= joints.max(axis=0) + 1e-9)
    view.camera.position = [9.0, 9.0, 9.0]
    studio.reset_3d.click()
    assert list(view.camera.position) != [9.0, 9.0, 9.0]


def test_motion_curves_follow_the_frame_and_a_click_moves_it():
    """The pull panel's curves: marker on the current frame, a click goes to a frame,
    choosing a joint shows its curves."""
    import numpy as np

    import fauna_nb
    from fauna_nb.model import Motion

    frames = np.full((8, 60, 80, 3), 180, np.uint8)
    p = fauna_nb.Project(fauna_nb.open_video(frames))
    st = fauna_nb.Studio(p)
    m = p.initial_motion()
    rot = m.rotations.copy()
    seg = p.skeleton.names[5]
    rot[:, 5, 0] = np.linspace(0.0, 0.5, 8)
    p.motion = Motion(rot, m.root_translation, m.fps)
    st.joint.value = seg  # choosing a joint plots its curves
    assert list(st.plot.lines.labels) == ["flexion", "abduction", "rotation"]
    np.testing.assert_allclose(st.plot.lines.y[0], np.degrees(rot[:, 5, 0]))
    p.set_frame(3)
    assert st.plot.cursor.visible and st.plot.cursor.x[0] == pytest.approx(3 / p.video.fps)
    # what bqplot's front end sends for a click on the 6th sample of the first curve
    st.plot.hits._handle_custom_msgs(None, {"event": "element_click", "data": {"index": 5}})
    assert p.view.frame == 5
