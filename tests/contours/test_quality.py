"""Quality per frame, the attention list, the next-attention frame and the warning."""

import numpy as np
import pytest

from fauna_nb.contours import ContourTrack, FrameStatus
from fauna_nb.contours.contour import self_crossings
from fauna_nb.contours.keypoints import KeypointTrack
from fauna_nb.contours.quality import (
    TrackingQualityWarning,
    attention_summary,
    contour_confidence,
    needs_attention,
    next_attention_frame,
    warn_attention,
)


def _tracks():
    c = ContourTrack.from_points("leg", 10, 0, [[0, 0], [5, 5], [10, 0]])
    for f in range(1, 10):
        c.set_frame(f, [[0, 0], [5, 5], [10, 0]], FrameStatus.TRACKED)
    c.quality.set(range(1, 10), converged=1.0, confidence=0.9)
    c.quality.set([3, 4], converged=0.0)  # did not converge, confidence still high
    k = KeypointTrack.from_points("hoof", 10, 0, (1.0, 1.0))
    k._write_frames(range(1, 10), np.ones((9, 2)), FrameStatus.TRACKED, "track",
                    confidence=np.r_[np.full(6, 0.9), 0.1, 0.2, 0.9])
    return c, k


def test_needs_attention_flags_every_non_converged_and_low_confidence_frame():
    c, k = _tracks()
    t = needs_attention([c, k])
    assert list(zip(t["name"], t["frame"], strict=True)) == [
        ("leg", 3), ("leg", 4), ("hoof", 7), ("hoof", 8)]
    assert t.loc[0, "reason"] == "not converged" and t.loc[2, "reason"] == "low confidence"
    c.set_frame(3, [[0, 0], [5, 5], [10, 0]])  # the user fixed frame 3: no longer flagged
    assert 3 not in needs_attention({"leg": c})["frame"].tolist()


def test_next_attention_frame_wraps():
    c, k = _tracks()
    assert next_attention_frame([c, k], 0) == 3
    assert next_attention_frame([c, k], 4) == 7
    assert next_attention_frame([c, k], 8) == 3
    assert next_attention_frame([c, k], 8, wrap=False) is None
    assert next_attention_frame([ContourTrack.from_points("x", 3, 0, [[0, 0], [1, 1]])], 0) \
        is None


def test_warning_names_tracks_and_frames():
    c, k = _tracks()
    with pytest.warns(TrackingQualityWarning, match=r"contour 'leg': frames 3-4") as rec:
        warn_attention([c, k])
    assert "keypoint 'hoof': frames 7-8" in str(rec[0].message)
    assert attention_summary(needs_attention([])) == ""


def test_contour_confidence():
    c = contour_confidence([1, 0, 1, 1], [1.0, 1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 4.0])
    assert c[0] > 0.99 and 0.55 < c[1] < 0.61 and c[2] == 0 and c[3] < 0.2
    assert ((c >= 0) & (c <= 1)).all()


def test_self_crossings():
    assert not self_crossings([[0, 0], [1, 0], [2, 1], [3, 0]]).size
    bow = [[0, 0], [2, 2], [2, 0], [0, 2]]
    assert self_crossings(bow).tolist() == [[0, 2]]
    assert self_crossings(bow, closed=True).size
    assert not self_crossings([[0, 0], [2, 0], [2, 2], [0, 2]], closed=True).size


def test_tracker_records_quality_and_never_writes_a_crossing():
    from contour_scenes import edge_image, render

    from fauna_nb.contours import track

    square = np.array([[60, 60], [140, 60], [140, 140], [60, 140]], float)
    frames = np.stack([render(square + [2 * i, 0], shape=(200, 220)) for i in range(4)])
    edges = np.stack([edge_image(f) for f in frames])
    pts = np.array([[60, 60], [100, 58], [140, 60], [142, 100], [140, 140], [100, 142],
                    [60, 140], [58, 100]], float)
    c = ContourTrack.from_points("sq", 4, 0, pts, closed=True)
    res = track(frames, c, range(4), edges=edges, progress=False)
    assert {"edge", "untangled"} <= set(res.table.columns)
    q = c.quality
    assert np.isfinite(q.edge[1:]).all() and (q.edge[1:] > 0).all()
    assert set(np.unique(q.converged[1:])) <= {0.0, 1.0}
    assert ((q.confidence[1:] >= 0) & (q.confidence[1:] <= 1)).all()
    for f in range(4):
        assert not self_crossings(c.points[f], closed=True).size


def test_untangle_fallbacks():
    from fauna_nb.contours.keyframes import _untangled
    from fauna_nb.contours.tracker import _untangle

    bow = np.array([[0, 0], [2, 2], [2, 0], [0, 2]], float)
    good = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    np.testing.assert_array_equal(_untangle(bow, good, good - 1, True), good)
    out = _untangle(bow, bow, good, True)  # prediction crosses too: previous + shift
    assert not self_crossings(out, closed=True).size
    blended = np.stack([bow, good])
    fixed = _untangled(blended, np.stack([good + 1, good]), np.stack([bow, bow]), good, good,
                       True)
    np.testing.assert_array_equal(fixed[0], good + 1)  # the forward run (nearer in time)
    np.testing.assert_array_equal(fixed[1], good)


def test_compiled_crossing_check_agrees_with_self_crossings():
    from fauna_nb.contours.tracker import _crosses

    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(300):
        q = rng.uniform(0, 10, (int(rng.integers(3, 9)), 2))
        closed = bool(rng.integers(0, 2))
        want = bool(self_crossings(q, closed=closed).size)
        seen.add(want)
        assert _crosses(q, closed) == want
    assert seen == {True, False}
