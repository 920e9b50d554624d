"""MotionCurves: curves, the frame marker, and clicks that pick a frame (headless)."""

import numpy as np
import pytest

from fauna_nb.widgets.curves import MotionCurves


def _click(curves, index):
    # what bqplot's front end sends when a scatter marker is clicked
    curves.hits._handle_custom_msgs(None, {"event": "element_click",
                                           "data": {"index": index, "x": 0, "y": 0}})


def test_click_on_a_sample_goes_to_its_frame():
    got = []
    c = MotionCurves(on_frame=got.append)
    t = np.arange(10, 20) / 24.0
    c.set_curves(t, {"flexion": np.linspace(0, 90, 10), "abduction": np.zeros(10)},
                 frames=np.arange(10, 20))
    _click(c, 3)                 # 4th sample of the first curve
    _click(c, 10 + 7)            # 8th sample of the second curve
    assert got == [13, 17]
    assert c.frame == 17 and c.cursor.visible and c.cursor.x[0] == pytest.approx(t[7])


def test_background_clicks_and_gaps_are_ignored():
    got = []
    c = MotionCurves(on_frame=got.append)
    y = np.array([1.0, np.nan, 3.0, 4.0])
    c.set_curves(np.arange(4) / 10, {"a": y})
    assert len(c.hits.x) == 3    # no marker where the curve has a gap
    _click(c, 1)                 # the second marker is frame 2 (frame 1 is a gap)
    c.hits._handle_custom_msgs(None, {"event": "element_click", "data": None})
    c.hits._handle_custom_msgs(None, {"event": "background_click", "data": None})
    assert got == [2]


def test_axes_fit_the_data_and_the_marker_follows_the_frame():
    c = MotionCurves()
    t = np.linspace(0.0, 1.0, 25)
    c.set_curves(t, {"knee": 20 + 40 * np.sin(t * 6)})
    assert c.x_scale.min == 0.0 and c.x_scale.max == 1.0
    y = 20 + 40 * np.sin(t * 6)
    assert c.y_scale.min < y.min() and c.y_scale.max > y.max()
    assert c.y_scale.max - c.y_scale.min < 1.2 * np.ptp(y)
    c.set_frame(12)
    assert c.cursor.visible and c.cursor.x[0] == pytest.approx(t[12])
    c.set_frame(99)              # no sample there
    assert not c.cursor.visible
    c.set_curves(np.zeros(0), {})
    assert "pull the model" in c.message.value


def test_bad_input():
    c = MotionCurves()
    with pytest.raises(ValueError, match="one value per time"):
        c.set_curves(np.arange(3), {"a": np.arange(4)})
    with pytest.raises(ValueError, match="integers"):
        c.set_curves(np.arange(3), {"a": np.arange(3)}, frames=np.array([0.5, 1.5, 2.5]))
