"""The studio session, headless: no widget library is needed (or imported) here."""

import sys

import numpy as np
import pytest

import fauna_nb
from fauna_nb.contours.contour_track import FrameStatus
from fauna_nb.widgets.session import (
    FORCE_PRESETS,
    SHORTCUTS,
    StudioSession,
    attention_frames,
    key_span,
    next_attention_frame,
    segment_group,
    track_between_keys,
)


@pytest.fixture
def project():
    frames = np.full((12, 120, 160, 3), 200, np.uint8)
    return fauna_nb.Project(fauna_nb.open_video(frames, fps=25))


def test_session_module_imports_no_widget_library():
    import subprocess

    # fauna_nb.widgets/__init__ imports the widgets: load the module file on its own
    code = (
        "import importlib.util, sys; "
        "import fauna_nb.project; "
        "spec = importlib.util.find_spec('fauna_nb.widgets'); "
        "import types; pkg = types.ModuleType('fauna_nb.widgets'); "
        "pkg.__path__ = spec.submodule_search_locations; sys.modules['fauna_nb.widgets'] = pkg; "
        "import fauna_nb.widgets.session, fauna_nb.widgets.player; "
        "print([m for m in ('ipywidgets', 'ipycanvas', 'pythreejs') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_key_span_uses_user_frames_and_key_frames(project):
    pts = [[10, 10], [50, 20], [90, 40]]
    project.new_contour(pts, frame=2)
    project.set_keyframe(8)
    assert key_span(project, 5) == (2, 8)
    assert key_span(project, 2) == (2, 8)
    assert key_span(project, 9) == (8, 11)  # no key frame after: to the end
    assert key_span(project, 0) == (0, 2)  # none before: from the current frame


def test_press_grabs_a_point_in_add_mode_and_release_merges_undo(project):
    s = StudioSession(project)
    project.new_contour([[10, 10], [50, 20], [90, 40]])
    assert s.mode == "add"
    drag = s.press([51, 21], hit=("contour1", 1))
    assert drag["kind"] == "point" and project.tracks["contour1"].n_points == 3
    np.testing.assert_allclose(drag["offset"], [-1, -1])
    for x in (55, 60):
        project.move_point("contour1", 1, [x, 20], record=False)
    drag["moved"] = True
    s.release()
    assert s.drag is None
    project.undo()
    np.testing.assert_allclose(project.tracks["contour1"].points[0, 1], [50, 20])
    # no point under the pointer: add mode adds
    s.press([120, 60], hit=None)
    assert project.tracks["contour1"].n_points == 4
    assert s.canvas_active
    s.leave()
    assert not s.canvas_active


def test_messages_in_app_words_and_error_cleared_by_success(project, tmp_path):
    s = StudioSession(project, log_size=3)
    project.save(tmp_path / "a.fauna")
    assert s.run(project.save, tmp_path / "a.fauna", action="save") is None
    assert s.error.startswith("The file exists already")
    assert "overwrite=True" not in s.error
    s.run(project.save, tmp_path / "a.fauna", overwrite=True, done="saved")
    assert s.error is None and [m.kind for m in s.messages] == ["error", "info"]
    for k in range(3):
        s.say(f"m{k}")
    assert [m.text for m in s.messages] == ["m0", "m1", "m2"]  # a short log
    assert s.app_words("IndexError: frame 99 is out of range 0..11") == (
        "That frame is outside the clip."
    )
    assert s.app_words("ValueError: something odd", "pull") == "Could not pull: Something odd"


def test_attention_fallback_and_navigation(project):
    s = StudioSession(project)
    track = project.new_contour([[10, 10], [50, 20]], frame=1)
    track.set_frame(6, np.array([[12, 10], [52, 20]], float))
    track.set_frame(2, np.array([[11, 10], [51, 20]], float))
    # frames 3, 4, 5 lie between the contour's frames and have none
    np.testing.assert_array_equal(attention_frames(project), [3, 4, 5])
    project.set_frame(1)
    assert s.go_attention(+1) == 3 and s.frame == 3
    assert next_attention_frame(project, 5, +1) is None
    assert next_attention_frame(project, 5, -1) == 4
    assert s.go_keyframe(+1) == 6 and s.go_keyframe(-1) == 2


class _NewApiProject:
    """A stand-in for a Project that has the between-key-frames API."""

    n_frames = 4
    tracks: dict = {}

    def __init__(self):
        self.calls = []

    def track(self, names=None, *, start=None, stop=None, between_keys=False, **kw):
        self.calls.append(("track", names, start, stop, between_keys, kw))
        return "result"

    def needs_attention(self):
        return np.array([False, True, False, True])

    def next_attention_frame(self, frame, direction=1):
        return 3 if direction > 0 else 1


def test_adapter_prefers_the_between_keys_api():
    p = _NewApiProject()
    result, used = track_between_keys(p, ["a"], start=2, stop=9, direction="forward")
    assert used and result == "result" and p.calls[0][4] is True
    np.testing.assert_array_equal(attention_frames(p), [1, 3])
    assert next_attention_frame(p, 2, -1) == 1


def test_adapter_falls_back_to_plain_track(project):
    ang = np.linspace(-0.5, 0.5, 5)
    project.new_contour(np.c_[80 + 30 * np.cos(ang), 60 + 30 * np.sin(ang)], frame=6)
    _, used = track_between_keys(project, None, start=3, stop=6, direction="backward",
                                 between=False, predict="copy", progress=False)
    assert not used
    status = project.tracks["contour1"].status
    assert all(status[f] != FrameStatus.ABSENT for f in (3, 4, 5)) and status[2] == 0
    with pytest.raises(ValueError, match="after 'to' frame"):
        track_between_keys(project, None, start=7, stop=3, direction="forward")
    with pytest.raises(ValueError, match="direction"):
        track_between_keys(project, None, start=1, stop=3, direction="sideways")


def test_shortcuts_presets_and_groups():
    s = StudioSession.__new__(StudioSession)
    assert s.action_for_key("f", shift=True) == "previous_keyframe"
    assert s.action_for_key("g") == "next_attention"
    assert s.action_for_key("w") == "save"
    assert s.action_for_key("unknown") is None
    one_hand = {k for k, (a, _t) in SHORTCUTS.items() if a in
                ("next_frame", "previous_frame", "next_keyframe", "next_attention", "save")}
    assert {"d", "s", "f", "g", "w"} <= one_hand
    assert set(FORCE_PRESETS) == {"outline", "leg", "stiff"}
    fauna_nb.contours.forces.Forces(**FORCE_PRESETS["stiff"])  # valid weights
    assert segment_group("LF_fetlock") == "left fore limb"
    assert segment_group("RH_hock") == "right hind limb"
    assert segment_group("C3") == "neck" and segment_group("T12") == "back"
    assert segment_group("Cd4") == "tail" and segment_group("skull") == "head & trunk"
    assert segment_group("l_knee") == "left side"
