"""The canvas's page-side piece, Python side: messages from the page, streamed playback."""

import time

import numpy as np
import pytest

pytest.importorskip("anywidget")
pytest.importorskip("ipycanvas")

import cv2  # noqa: E402

import fauna_nb  # noqa: E402
from fauna_nb.widgets import Studio  # noqa: E402
from fauna_nb.widgets.canvas_front import CanvasFront  # noqa: E402


class FakePage:
    """Stands in for the page: records what the front sends, acknowledges it at once when
    asked, draws it until :meth:`click_pause`."""

    def __init__(self, front):
        self.front = front
        self.sent = []
        self.drawn = None
        self.drawing = True
        self.messages = 0
        front.send = self.receive
        front._on_front_msg(front, {"event": "ready"}, [])

    def receive(self, content, buffers=None):
        if content.get("event") == "frames":  # a batch: the frames one by one
            self.messages += 1
            for meta, buf in zip(content["frames"], buffers, strict=True):
                self._frame({"event": "frame", **meta}, [buf])
            return
        self.messages += 1
        self._frame(content, buffers)

    def _frame(self, content, buffers):
        self.sent.append((content, buffers))
        if content.get("ack"):
            self.front._on_front_msg(self.front, {"event": "ack", "seq": content["seq"],
                                                  "frame": self.drawn}, [])
        if self.drawing:
            self.drawn = content["frame"]

    def click_pause(self):
        """The page's playing goes off (linked to the button): it stops drawing and says
        which frame it shows."""
        self.drawing = False
        self.front._on_front_msg(self.front, {"event": "stopped", "frame": self.drawn}, [])


def _wait(pred, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not pred() and time.monotonic() < deadline:
        time.sleep(0.01)
    return pred()


@pytest.fixture
def studio():
    frames = np.full((120, 120, 160, 3), 200, np.uint8)
    for i in range(120):
        cv2.circle(frames[i], (40 + i % 40, 60), 20, (30, 30, 30), -1)
    project = fauna_nb.Project(fauna_nb.open_video(frames, fps=100), name="front")
    project.new_contour([[20, 60], [40, 40], [60, 60]], name="disc", frame=0)
    for f in range(1, 120):
        project.tracks["disc"].set_frame(f, project.tracks["disc"].points[0] + [2 * (f % 20), 0])
    return Studio(project, canvas_width=160, show_3d=False)


def test_front_counts_frames_in_flight_and_remembers_the_drawn_one():
    front = CanvasFront("fauna-fc-test")
    sent = []
    front.send = lambda content, buffers=None: sent.append((content, buffers))
    front.ack_every = 2
    front.send_frame(3, b"\xff\xd8a")
    assert front.lag == 0 and not front.streaming  # no page yet
    front._on_front_msg(front, {"event": "ready"}, [])
    s1 = front.send_frame(4, b"\xff\xd8b", [{"op": "lines"}])
    s2 = front.send_frame(5, b"\xff\xd8c")
    assert front.lag == 2 and s2 == s1 + 1
    assert [c["ack"] for c, _ in sent] == [False, True, False]  # every 2nd frame
    assert sent[-1][0] == {"event": "frame", "seq": s2, "frame": 5, "items": [], "ack": False,
                           "run": 0, "k": 2, "fps": 24.0}
    assert sent[-1][1] == [b"\xff\xd8c"]
    shown = []
    front.on_shown = shown.append
    front._on_front_msg(front, {"event": "ack", "seq": s1, "frame": 4}, [])
    assert front.lag == 1 and front.drawn_frame is None
    assert front.shown_frame == 4 and shown == [4]
    # a new run (play click): frames timed from its first one; what was in flight is dropped
    assert front.start_run(12.5) == 1 and front.lag == 0
    front.send_frame(9, b"\xff\xd8e")
    assert {k: sent[-1][0][k] for k in ("run", "k", "fps", "frame")} == {
        "run": 1, "k": 0, "fps": 12.5, "frame": 9}
    with pytest.raises(ValueError, match="fps"):
        front.start_run(0)
    front._on_front_msg(front, {"event": "stopped", "frame": 4}, [])
    assert front.drawn_frame == 4
    front.send_frame(6, b"\xff\xd8d")
    front._on_front_msg(front, {"event": "ready"}, [])  # a reloaded page: nothing in flight
    assert front.lag == 0
    front.stream = False
    assert not front.streaming


def test_frames_go_in_batches_and_flush_sends_the_rest():
    front = CanvasFront("fauna-fc-batch")
    sent = []
    front.send = lambda content, buffers=None: sent.append((content, buffers))
    front._on_front_msg(front, {"event": "ready"}, [])
    front.start_run(24.0)
    for f in range(5):
        front.send_frame(f, bytes([f]), batch=3)
    assert len(sent) == 1 and sent[0][0]["event"] == "frames"
    assert [m["frame"] for m in sent[0][0]["frames"]] == [0, 1, 2]
    assert [m["k"] for m in sent[0][0]["frames"]] == [0, 1, 2]
    assert sent[0][1] == [b"\x00", b"\x01", b"\x02"]
    assert front.lag == 5  # kept frames count as in flight
    front.flush()
    assert [c["event"] for c, _ in sent] == ["frames", "frames"] and len(sent[1][1]) == 2
    front.send_frame(7, b"\x07", batch=3)
    front.flush()  # a single frame goes as a plain frame message
    assert sent[-1][0]["event"] == "frame" and sent[-1][0]["frame"] == 7
    front.flush()
    assert len(sent) == 3  # nothing kept: nothing sent


def test_front_needs_a_css_class():
    with pytest.raises(ValueError, match="CSS class"):
        CanvasFront("")


def test_wheel_from_the_page_zooms_about_the_pointer(studio):
    canvas = studio.canvas
    front = canvas.front
    assert canvas.css_class in canvas.widget._dom_classes
    at = canvas.viewport.to_image([100.0, 50.0])
    front._on_front_msg(front, {"event": "wheel", "dy": -100, "x": 100.0, "y": 50.0}, [])
    assert canvas.wheel_events == 1
    assert canvas.viewport.zoom == pytest.approx(canvas.viewport.base_zoom * 1.25)  # a notch
    np.testing.assert_allclose(canvas.viewport.to_image([100.0, 50.0]), at, atol=1e-9)
    front._on_front_msg(front, {"event": "wheel", "dy": -10, "x": 100.0, "y": 50.0}, [])
    assert canvas.viewport.zoom == pytest.approx(canvas.viewport.base_zoom * 1.25**1.1)
    front._on_front_msg(front, {"event": "wheel", "dy": 500, "x": 100.0, "y": 50.0}, [])
    assert canvas.viewport.zoom == pytest.approx(canvas.viewport.base_zoom)  # not below fit
    assert studio.view.errors == []


def test_overlay_items_hold_the_contour_and_go_to_the_page_as_flat_lists(studio):
    canvas = studio.canvas
    items = canvas.overlay_items(2)
    lines = [it for it in items if it["op"] == "lines"]
    assert len(lines) == 1 and lines[0]["color"] == studio.project.tracks["disc"].color
    np.testing.assert_allclose(lines[0]["points"], [[24, 60], [44, 40], [64, 60]])
    flat = canvas.overlay_items(2, json=True)
    assert [it["op"] for it in flat] == [it["op"] for it in items]
    assert flat[[it["op"] for it in flat].index("lines")]["points"] == [24, 60, 44, 40, 64, 60]


def test_playing_streams_frames_and_a_pause_stays_on_the_frame_the_page_shows(studio):
    page = FakePage(studio.canvas.front)
    tl = studio.timeline
    p = studio.project
    tl.play_button.value = True
    assert _wait(lambda: len(page.sent) >= 8)
    page.click_pause()  # the page draws nothing from here on
    last_drawn = page.drawn
    assert _wait(lambda: len(page.sent) >= 11)  # the kernel has not heard of the click yet
    tl.play_button.value = False
    assert not tl.player.playing and not studio.session.playing
    assert p.view.frame == last_drawn
    content, buffers = page.sent[0]
    assert content["frame"] == 1 and buffers[0][:2] == b"\xff\xd8"  # a JPEG
    assert [c["frame"] for c, _ in page.sent[:4]] == [1, 2, 3, 4]
    assert [c["k"] for c, _ in page.sent[:4]] == [0, 1, 2, 3]  # timed from the run's start
    assert page.messages < len(page.sent)  # several frames to a message
    assert any(it["op"] == "lines" for it in content["items"])
    assert p.view.errors == []


def test_streamed_view_follows_the_page_and_ends_on_the_last_frame(studio):
    page = FakePage(studio.canvas.front)
    tl = studio.timeline
    p = studio.project
    n = len(p.video)
    studio.view.set_frame(n - 40)
    tl.play_button.value = True
    # the view follows the page's acknowledgements while playing
    assert _wait(lambda: p.view.frame > n - 40 and studio.session.playing)
    assert _wait(lambda: not tl.player.playing and not tl.play_button.value)
    assert p.view.frame == n - 1 and page.sent[-1][0]["frame"] == n - 1
    assert p.view.errors == []
