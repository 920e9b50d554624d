"""The results cache: computed once, read back equal, missed on any change of key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fauna_nb import results_cache
from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.demo import build_skeleton
from fauna_nb.model.motion import Motion

CALLS: list = []


def stride_like(out_dir=None, *, every: int = 4, scale: float = 1.0) -> dict:
    """A stand-in of the demo's stride: every kind of value the cache stores."""
    CALLS.append(every)
    sk = build_skeleton()
    n = len(sk.segments)
    rng = np.random.default_rng(every)
    table = pd.DataFrame(
        {"limb": ["LF", "LF", "RH"], "duration": [0.3, np.nan, 0.31],
         "n": np.array([1, 2, 3]), "stance": [True, False, True]},
        index=pd.MultiIndex.from_tuples([("LF", 0), ("LF", 1), ("RH", 0)],
                                        names=["limb", "stride"]))
    table.attrs["units"] = {"duration": "s"}
    out = {
        "frames": [0, 4, 8], "mean_px": 3.5 * scale, "nan": float("nan"),
        "landmark_px": rng.normal(size=7), "contacts": {"LF": np.array([True, False])},
        "ranges": {"LF_carpus": (-3.0, 95.5)}, "stride_table": table,
        "motion": Motion(rng.normal(size=(5, n, 3)), rng.normal(size=(5, 3)), fps=24.0),
        "skeleton": sk, "camera": OrthographicCamera(300.0, 480.0, 270.0),
        "cameras": [OrthographicCamera(1.0, 2.0, 3.0)], "label": "gallop",
    }
    if out_dir is not None:
        p = Path(out_dir) / "sheet.png"
        p.write_bytes(bytes(range(256)) * 10)
        out["contact_sheet"] = str(p)
    return out


@pytest.fixture(autouse=True)
def _reset(monkeypatch):
    CALLS.clear()
    monkeypatch.delenv(results_cache.ENV_VAR, raising=False)


def _folder(p: Path) -> Path:
    p.mkdir()
    return p


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if k == "stride_table":
            pd.testing.assert_frame_equal(x, y)
            assert x.attrs == y.attrs
        elif k == "motion":
            np.testing.assert_array_equal(x.rotations, y.rotations)
            np.testing.assert_array_equal(x.root_translation, y.root_translation)
            assert x.fps == y.fps
        elif k == "skeleton":
            assert x.names == y.names
            np.testing.assert_array_equal(
                [s.rest_translation for s in x.segments], [s.rest_translation for s in y.segments])
        elif k == "contact_sheet":
            assert Path(x).read_bytes() == Path(y).read_bytes()
        elif k == "contacts":
            np.testing.assert_array_equal(x["LF"], y["LF"])
            assert y["LF"].dtype == bool
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
            assert x.dtype == y.dtype
        elif k == "nan":
            assert np.isnan(y)
        else:
            assert x == y, k


def test_without_a_folder_it_just_calls(tmp_path):
    fn = results_cache.cached(stride_like)
    fn(tmp_path)
    fn(tmp_path)
    assert CALLS == [4, 4]
    assert results_cache.last_use()["status"] == "no cache"


def test_read_back_equal_and_files_restored(tmp_path):
    cache = tmp_path / "cache"
    fn = results_cache.cached(stride_like, cache_dir=cache)
    first = fn(_folder(tmp_path / "a"))
    assert results_cache.last_use()["status"] == "computed and stored"
    second = fn(_folder(tmp_path / "b"))
    assert CALLS == [4]
    use = results_cache.last_use()
    assert use["status"] == "read" and use["key"] in use["entry"]
    assert Path(second["contact_sheet"]).parent == tmp_path / "b"
    _same(first, second)
    # JSON and the kept files only: nothing a loader could run
    kept = sorted(p.name for p in cache.rglob("*") if p.is_file())
    assert kept == ["result.json", "sheet.png"]
    doc = json.loads(next(cache.rglob("result.json")).read_text())
    assert doc["function"].endswith("stride_like") and doc["compute_seconds"] >= 0


def test_key_changes_with_arguments_source_and_output_presence(tmp_path, monkeypatch):
    fn = results_cache.cached(stride_like, cache_dir=tmp_path / "c")
    fn(None, every=4)
    fn(None, every=4)
    fn(None, every=2)  # other arguments
    fn(None, every=2, scale=1.0)  # the default spelled out: same key
    assert CALLS == [4, 2]
    fn(tmp_path)  # with an output folder: the files are part of the result
    assert CALLS == [4, 2, 4]
    monkeypatch.setattr(results_cache, "source_hash", lambda: "another fauna_nb")
    fn(None, every=4)  # any change of the package's files misses
    assert CALLS == [4, 2, 4, 4]


def test_environment_variable_names_the_folder(tmp_path, monkeypatch):
    monkeypatch.setenv(results_cache.ENV_VAR, str(tmp_path / "env"))
    fn = results_cache.cached(stride_like)
    fn()
    fn()
    assert CALLS == [4]
    assert (tmp_path / "env").is_dir()


def test_a_broken_entry_is_computed_again(tmp_path):
    fn = results_cache.cached(stride_like, cache_dir=tmp_path / "c")
    fn()
    entry = Path(results_cache.last_use()["entry"])
    (entry / "result.json").write_text('{"format": "fauna_nb.results_cache", "key": "x"}')
    with pytest.warns(UserWarning, match="unreadable"):
        again = fn()
    assert CALLS == [4, 4] and again["mean_px"] == 3.5
    fn()  # the new entry is good
    assert CALLS == [4, 4]


def test_a_file_name_leaving_the_output_folder_is_refused(tmp_path):
    fn = results_cache.cached(stride_like, cache_dir=tmp_path / "c")
    fn(tmp_path)
    entry = Path(results_cache.last_use()["entry"])
    doc = json.loads((entry / "result.json").read_text())
    doc["result"]["contact_sheet"]["__file__"] = "../../outside.png"
    (entry / "result.json").write_text(json.dumps(doc))
    with pytest.warns(UserWarning, match="leaves the output folder"):
        fn(_folder(tmp_path / "o"))
    assert CALLS == [4, 4]
    assert not (tmp_path.parent / "outside.png").exists()


def test_unstorable_results_and_arguments_are_not_cached(tmp_path):
    def thing(out_dir=None, k=1):
        CALLS.append(k)
        return {"obj": object()} if not isinstance(k, set) else 1

    fn = results_cache.cached(thing, cache_dir=tmp_path)
    with pytest.warns(UserWarning, match="not stored"):
        fn()
    with pytest.warns(UserWarning, match="not stored"):
        fn()
    assert CALLS == [1, 1]
    assert results_cache.last_use()["status"] == "computed, not stored"
    with pytest.warns(UserWarning, match="cannot be part of a cache key"):
        assert fn(k={1}) == 1


def test_wrong_output_parameter_is_an_error():
    with pytest.raises(ValueError, match="no parameter 'folder'"):
        results_cache.cached(stride_like, out="folder")


def test_source_hash_ignores_caches_and_is_stable():
    h = results_cache.source_hash()
    assert len(h) == 64 and h == results_cache.source_hash()
