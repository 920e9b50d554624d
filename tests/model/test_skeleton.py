"""Skeleton validation, ordering and chain queries."""

import numpy as np
import pytest

from fauna_nb.model import BoneVolume, Motion, Pose, Segment, Skeleton


def _tree():
    """A small tree: root -> (a -> a2, b); given out of order on purpose."""
    return Skeleton(
        [
            Segment("a2", "a", (0, 0, 1), length=0.5),
            Segment("b", "root", (0, 1, 0), length=1.0),
            Segment("a", "root", (0, 0, 1), length=1.0),
            Segment("root", None, length=1.0),
        ],
        name="tree",
    )


def test_topological_order_and_parents():
    sk = _tree()
    assert sk.names[0] == "root"
    for i, p in enumerate(sk.parents):
        assert p < i
    assert sk.parents[sk.index("a2")] == sk.index("a")
    assert sk.root.name == "root"
    assert list(sk.depths) == [len(sk.path_from_root(n)) - 1 for n in sk.names]


def test_queries():
    sk = _tree()
    assert sorted(sk.children("root")) == ["a", "b"]
    assert sk.path_from_root("a2") == ["root", "a", "a2"]
    assert sk.distal("a") == ["a2"]
    assert sk.distal("root") == [n for n in sk.names if n != "root"]
    assert sk.distal("a", include_self=True) == ["a", "a2"]
    mask = sk.descendant_mask("a")
    assert [sk.names[i] for i in np.flatnonzero(mask)] == ["a", "a2"]
    assert "a" in sk and "zz" not in sk


def test_arrays_read_only_and_consistent():
    sk = _tree()
    assert sk.rest_matrices.shape == (4, 4, 4)
    np.testing.assert_array_equal(sk.rest_matrices[sk.index("b"), :3, 3], [0, 1, 0])
    with pytest.raises(ValueError):
        sk.rest_translations[0, 0] = 1.0


def test_with_segment_returns_new_skeleton():
    sk = _tree()
    sk2 = sk.with_segment("a", length=2.0)
    assert sk["a"].length == 1.0 and sk2["a"].length == 2.0


@pytest.mark.parametrize(
    "segments, message",
    [
        ([Segment("r", None), Segment("r", "r")], "unique"),
        ([Segment("r", None), Segment("a", "nope")], "do not exist"),
        ([Segment("r", None), Segment("s", None)], "exactly one root"),
        ([Segment("r", None), Segment("a", "b"), Segment("b", "a")], "reachable"),
        ([], "at least one"),
    ],
)
def test_malformed_skeletons(segments, message):
    with pytest.raises(ValueError, match=message):
        Skeleton(segments)


def test_bad_segment_fields():
    with pytest.raises(ValueError, match="rest_translation"):
        Segment("a", None, (0, 0))
    with pytest.raises(ValueError, match="length"):
        Segment("a", None, length=-1)
    with pytest.raises(ValueError, match="non-empty"):
        Segment("", None)
    with pytest.raises(ValueError, match="shape"):
        BoneVolume(shape="cube")
    with pytest.raises(TypeError, match="Segment"):
        Skeleton(["root"])
    with pytest.raises(KeyError, match="no segment named"):
        _tree().index("zz")


def test_pose_and_motion_validation():
    sk = _tree()
    m = Motion.rest(sk, 5, fps=50)
    assert m.n_frames == 5 and m.n_segments == 4
    np.testing.assert_allclose(m.times, np.arange(5) / 50)
    assert m.pose(2) == Pose.rest(sk)
    with pytest.raises(ValueError, match="n_frames, n_segments, 3"):
        Motion(np.zeros((5, 4)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="root_translation"):
        Motion(np.zeros((5, 4, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="fps"):
        Motion(np.zeros((5, 4, 3)), np.zeros((5, 3)), fps=0)
    with pytest.raises(IndexError, match="out of range"):
        m.pose(5)


def test_bone_volume_scaled_keeps_the_span_and_deprecates_along():
    from fauna_nb.model.skeleton import BoneVolume

    v = BoneVolume("ellipsoid", 0.1, 0.2, start=0.1, end=0.9)
    w = v.scaled(2.0)
    assert (w.radius_x, w.radius_y, w.start, w.end) == (0.2, 0.4, 0.1, 0.9)
    with pytest.warns(DeprecationWarning, match="along"):
        assert v.scaled(2.0, 3.0) == w


def test_state_round_trip_and_errors():
    import json

    from fauna_nb.model.limits import default_horse_limits, with_limits
    from fauna_nb.model.presets import horse

    sk = with_limits(horse(), default_horse_limits(), strict=False)
    meta, arrays = sk.to_state()
    assert arrays == {} and meta["format"] == "fauna_nb.skeleton" and meta["version"] == 1
    back = Skeleton.from_state(json.loads(json.dumps(meta, allow_nan=False)))
    assert back == sk and back.names == sk.names
    assert back["LF_elbow"].limits == sk["LF_elbow"].limits
    assert back.to_state()[0] == meta
    with pytest.raises(ValueError, match="expected format 'fauna_nb.skeleton'"):
        Skeleton.from_state({**meta, "format": "fauna_nb.motion"})
    with pytest.raises(TypeError, match="expected a dict"):
        Skeleton.from_state([meta])
    bad = json.loads(json.dumps(meta))
    bad["segments"][1]["rest_translation"] = [0.0, 1.0]
    with pytest.raises(ValueError, match=r"segment 1 .*rest_translation must have shape \(3,\)"):
        Skeleton.from_state(bad)
