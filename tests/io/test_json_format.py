"""Tests of the JSON documents for skeletons and motions (fauna_nb.io.json_format)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fauna_nb.data import cmu_walk_path
from fauna_nb.io import json_format as jf
from fauna_nb.io.bvh import read_bvh
from fauna_nb.model import BoneVolume, Motion, Segment, Skeleton


class FakeLimits:
    """Stands in for a joint-limit class: anything with to_dict/from_dict."""

    def __init__(self, lo, hi):
        self.lo, self.hi = tuple(lo), tuple(hi)

    def to_dict(self):
        return {"lo": list(self.lo), "hi": list(self.hi)}

    @classmethod
    def from_dict(cls, d):
        return cls(d["lo"], d["hi"])

    def __eq__(self, other):
        return isinstance(other, FakeLimits) and (self.lo, self.hi) == (other.lo, other.hi)


def random_skeleton(seed=0, limits=False):
    """A seeded random tree with full-precision floats, volumes and rich metadata."""
    rng = np.random.default_rng(seed)
    segs = []
    for i in range(15):
        parent = None if i == 0 else f"seg{int(rng.integers(0, i))}"
        vol = None
        if i % 3:
            vol = BoneVolume(
                ["capsule", "ellipsoid"][i % 2],
                *rng.uniform(0.01, 0.2, 2),
                float(rng.uniform(-0.1, 0.2)),
                float(rng.uniform(0.8, 1.3)),
            )
        lim = FakeLimits(rng.uniform(-1, 0, 3), rng.uniform(0, 1, 3)) if limits and i else None
        segs.append(
            Segment(
                f"seg{i}",
                parent,
                tuple(rng.normal(size=3)),
                tuple(rng.uniform(-np.pi, np.pi, 3)),
                float(rng.uniform(0, 1)),
                group=f"g{i % 4}",
                volume=vol,
                limits=lim,
            )
        )
    meta = {
        "species": "test",
        "height": float(rng.uniform()),
        "count": 3,
        "flags": [True, False, None],
        "pair": (1, 2.5, "x"),
        "array": rng.normal(size=(2, 3)),
        "ints": np.arange(4, dtype=np.int32),
        "nan": float("nan"),
        "inf": -np.inf,
        "nested": {"a": {"b": [1.0 / 3.0, (0.1,)]}},
        "np_scalar": np.float64(0.125),
    }
    return Skeleton(segs, name="random", euler_sequence="ZXY", metadata=meta)


def assert_same_skeleton(a: Skeleton, b: Skeleton):
    assert a == b  # names, parents, floats (exact), groups, volumes, limits, sequence
    np.testing.assert_array_equal(a.rest_matrices, b.rest_matrices)
    assert_same_meta(a.metadata, b.metadata)


def assert_same_meta(x, y):
    if isinstance(x, dict):
        assert isinstance(y, dict) and x.keys() == y.keys()
        for k in x:
            assert_same_meta(x[k], y[k])
    elif isinstance(x, np.ndarray):
        assert isinstance(y, np.ndarray) and x.dtype == y.dtype
        np.testing.assert_array_equal(x, y)
    elif isinstance(x, (list, tuple)):
        assert type(x) is type(y) and len(x) == len(y)
        for u, v in zip(x, y, strict=True):
            assert_same_meta(u, v)
    elif isinstance(x, float) and np.isnan(x):
        assert isinstance(y, float) and np.isnan(y)
    elif isinstance(x, np.generic) or isinstance(y, np.generic):
        assert x == y  # numpy scalars come back as Python scalars
    else:
        assert x == y and type(x) is type(y)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_skeleton_round_trip_exact(seed, tmp_path):
    sk = random_skeleton(seed)
    assert_same_skeleton(jf.skeleton_from_dict(jf.skeleton_to_dict(sk)), sk)
    path = jf.save_skeleton(tmp_path / "sk.json", sk)
    assert_same_skeleton(jf.load_skeleton(path), sk)
    # strict JSON: no NaN/Infinity literals
    json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"literal {c} in JSON"))


def test_bvh_skeleton_round_trip(tmp_path):
    sk, mo = read_bvh(cmu_walk_path())
    back = jf.load_skeleton(jf.save_skeleton(tmp_path / "cmu.json", sk))
    assert_same_skeleton(back, sk)
    assert back.metadata["bvh"] == sk.metadata["bvh"]
    small = mo.slice(0, 200)
    m2 = jf.load_motion(jf.save_motion(tmp_path / "walk.json", small, sk), sk)
    assert m2 == small


def test_presets_round_trip(tmp_path):
    from fauna_nb.model.presets import horse, human

    for sk in (horse(), human(1.62)):
        path = jf.save_skeleton(tmp_path / f"{sk.name}.json", sk)
        assert_same_skeleton(jf.load_skeleton(path), sk)


def test_limits_round_trip():
    sk = random_skeleton(4, limits=True)
    d = jf.skeleton_to_dict(sk)
    assert d["segments"][1]["limits"]["class"].endswith("FakeLimits")
    with pytest.raises(ValueError, match="not part of fauna_nb"):
        jf.skeleton_from_dict(d)
    back = jf.skeleton_from_dict(d, limit_classes={"FakeLimits": FakeLimits})
    assert_same_skeleton(back, sk)


def test_real_joint_limits_if_serialisable():
    from fauna_nb.model import limits
    cls = limits.JointLimits
    if not (hasattr(cls, "to_dict") and hasattr(cls, "from_dict")):
        pytest.skip("JointLimits has no to_dict/from_dict yet")
    lim = cls()
    sk = Skeleton([Segment("a", None), Segment("b", "a", limits=lim)])
    back = jf.skeleton_from_dict(json.loads(json.dumps(jf.skeleton_to_dict(sk))))
    assert type(back["b"].limits) is cls
    assert back["b"].limits.to_dict() == lim.to_dict()


def test_unsaveable_limits_and_metadata():
    sk = Skeleton([Segment("a", None), Segment("b", "a", limits=object())])
    with pytest.raises(TypeError, match="to_dict"):
        jf.skeleton_to_dict(sk)
    for bad in ({1: "x"}, {"f": object()}, {"__tuple__": 1}, {"a": np.array(["s"])}):
        with pytest.raises((TypeError, ValueError)):
            jf.skeleton_to_dict(Skeleton([Segment("a", None)], metadata=bad))


@pytest.mark.parametrize("seed", [0, 1])
def test_motion_round_trip_exact(seed, tmp_path):
    rng = np.random.default_rng(seed)
    r = rng.normal(size=(17, 5, 3)) * 10.0 ** rng.integers(-12, 3, size=(17, 5, 3))
    r[3, 2, 1] = np.nan
    t = rng.normal(size=(17, 3))
    mo = Motion(r, t, float(rng.uniform(1, 300)))
    back = jf.motion_from_dict(json.loads(json.dumps(jf.motion_to_dict(mo), allow_nan=False)))
    np.testing.assert_array_equal(back.rotations, mo.rotations)  # NaN == NaN here
    np.testing.assert_array_equal(back.root_translation, mo.root_translation)
    assert back.fps == mo.fps
    path = jf.save_motion(tmp_path / "m.json", mo)
    back = jf.load_motion(path)
    np.testing.assert_array_equal(back.rotations, mo.rotations)
    empty = Motion(np.zeros((0, 5, 3)), np.zeros((0, 3)), 25.0)
    assert jf.motion_from_dict(jf.motion_to_dict(empty)).rotations.shape == (0, 5, 3)


def test_motion_errors():
    mo = Motion(np.zeros((4, 3, 3)), np.zeros((4, 3)), 30.0)
    sk3 = Skeleton([Segment("a", None), Segment("b", "a"), Segment("c", "b")])
    sk2 = Skeleton([Segment("a", None), Segment("b", "a")])
    d = jf.motion_to_dict(mo, sk3)
    assert d["segment_names"] == ["a", "b", "c"]
    with pytest.raises(ValueError, match="segments"):
        jf.motion_to_dict(mo, sk2)
    with pytest.raises(ValueError, match="segments"):
        jf.motion_from_dict(d, sk2)
    renamed = Skeleton([Segment("a", None), Segment("b", "a"), Segment("z", "b")])
    with pytest.raises(ValueError, match="names"):
        jf.motion_from_dict(d, renamed)
    with pytest.raises(ValueError, match="shape"):
        jf.motion_from_dict({**d, "n_frames": 5})
    with pytest.raises(ValueError, match="shape"):
        jf.motion_from_dict({**d, "root_translation": [[0, 0]] * 4})
    with pytest.raises(ValueError, match="format"):
        jf.motion_from_dict({**d, "format": "fauna_nb.skeleton"})
    with pytest.raises(ValueError, match="version"):
        jf.motion_from_dict({**d, "version": 2})
    with pytest.raises(ValueError, match="missing key 'fps'"):
        jf.motion_from_dict({k: v for k, v in d.items() if k != "fps"})
    inf = Motion(np.full((1, 1, 3), np.inf), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="infinite"):
        jf.motion_to_dict(inf)


def test_skeleton_errors(tmp_path):
    d = jf.skeleton_to_dict(random_skeleton())
    with pytest.raises(ValueError, match="format"):
        jf.skeleton_from_dict({**d, "format": "other"})
    with pytest.raises(ValueError, match="version"):
        jf.skeleton_from_dict({**d, "version": 0})
    bad = json.loads(json.dumps(d))
    bad["segments"][2]["rest_translation"] = [1.0, 2.0]
    with pytest.raises(ValueError, match=r"segment 2 .*rest_translation must have shape \(3,\)"):
        jf.skeleton_from_dict(bad)
    bad = json.loads(json.dumps(d))
    del bad["segments"][1]["parent"]
    with pytest.raises(ValueError, match="missing key 'parent'"):
        jf.skeleton_from_dict(bad)
    bad = json.loads(json.dumps(d))
    bad["segments"][1]["volume"] = {"shape": "cube"}
    with pytest.raises(ValueError):
        jf.skeleton_from_dict(bad)
    bad = json.loads(json.dumps(d))
    bad["segments"][1]["parent"] = "nobody"
    with pytest.raises(ValueError, match="parents that do not exist"):
        jf.skeleton_from_dict(bad)
    with pytest.raises(ValueError, match="segments"):
        jf.skeleton_from_dict({**d, "segments": []})
    p = tmp_path / "junk.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        jf.load_skeleton(p)
    p.write_text("[1, 2]")
    with pytest.raises(ValueError, match="JSON object"):
        jf.load_skeleton(p)
    with pytest.raises(TypeError):
        jf.skeleton_to_dict("skeleton")


def test_atomic_overwrite(tmp_path):
    path = tmp_path / "sk.json"
    path.write_text("old contents")
    jf.save_skeleton(path, random_skeleton())
    assert_same_skeleton(jf.load_skeleton(path), random_skeleton())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sk.json"]
    # a failing save leaves the old file untouched and no temporary file behind
    bad = Skeleton([Segment("a", None)], metadata={"x": object()})
    with pytest.raises(TypeError):
        jf.save_skeleton(path, bad)
    assert_same_skeleton(jf.load_skeleton(path), random_skeleton())
    with pytest.raises(FileNotFoundError):
        jf.save_skeleton(tmp_path / "missing" / "sk.json", random_skeleton())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sk.json"]


def test_file_errors_are_json_format_errors_naming_the_file(tmp_path):
    from fauna_nb.io.json_format import JSONFormatError

    sk = Skeleton([Segment("a", None, length=1.0), Segment("b", "a", (0, 0, 1.0))])
    p = jf.save_skeleton(tmp_path / "sk.json", sk)
    doc = json.loads(p.read_text())
    del doc["segments"][1]["parent"]
    p.write_text(json.dumps(doc))
    with pytest.raises(JSONFormatError, match=r"sk\.json: .*missing key 'parent'"):
        jf.load_skeleton(p)
    p.write_bytes(b'{"format": "fauna_nb.skeleton", "name": "\xff"}')
    with pytest.raises(JSONFormatError, match=r"sk\.json: not UTF-8"):
        jf.load_skeleton(p)
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(JSONFormatError, match=r"sk\.json: JSON nested 100000 levels deep"):
        jf.load_skeleton(p)
    doc = json.loads(jf.save_skeleton(tmp_path / "ok.json", sk).read_text())
    doc["name"] = None
    p.write_text(json.dumps(doc))
    with pytest.raises(JSONFormatError, match="name must be a string"):
        jf.load_skeleton(p)
    m = jf.save_motion(tmp_path / "m.json", Motion.rest(sk, 2), sk)
    m.write_text(m.read_text().replace('"fps"', '"fp"'))
    with pytest.raises(JSONFormatError, match=r"m\.json: motion: missing key 'fps'"):
        jf.load_motion(m, sk)
