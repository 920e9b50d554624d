"""Project-file container: exact round trips, rejection of damaged files, atomic saves."""

from __future__ import annotations

import json
import os
import threading
import time
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fauna_nb.io import project_file as pf
from fauna_nb.io.project_file import (
    SCHEMA_VERSION,
    Autosaver,
    ProjectFileError,
    ProjectFileVersionError,
    load_project_file,
    save_project_file,
)

# ---------------------------------------------------------------------- strategies
json_leaf = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**63), max_value=2**63)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20)
)
json_value = st.recursive(
    json_leaf,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                 max_size=4),
    max_leaves=20,
)
manifests = st.dictionaries(st.text(max_size=10), json_value, max_size=6)

dtypes = (
    hnp.floating_dtypes(endianness="=")
    | hnp.integer_dtypes(endianness="=")
    | hnp.unsigned_integer_dtypes(endianness="=")
    | hnp.boolean_dtypes()
    | hnp.complex_number_dtypes(endianness="=")
    | st.just(np.dtype("<U4"))
)
one_array = dtypes.flatmap(
    lambda dt: hnp.arrays(dt, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5))
)
names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789/", min_size=1, max_size=12).filter(
    lambda s: not s.startswith("/") and not s.endswith("/") and "//" not in s
)
array_dicts = st.dictionaries(names, one_array, max_size=5)


def _same_array(a: np.ndarray, b: np.ndarray) -> bool:
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind in "fc":  # bitwise, so NaN and -0.0 count
        return a.tobytes() == b.tobytes()
    return np.array_equal(a, b)


def _lists(x):
    """JSON normalisation of the expected manifest (tuples become lists)."""
    return json.loads(json.dumps(x))


@settings(max_examples=60, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(manifest=manifests, arrays=array_dicts)
def test_round_trip_exact(tmp_path, manifest, arrays):
    p = tmp_path / "p.fauna"
    save_project_file(p, manifest, arrays, overwrite=True)
    m, a = load_project_file(p)
    assert m == _lists(manifest)
    # floats compare exactly (bitwise: -0.0 and NaN payloads too)
    assert json.dumps(m, sort_keys=True) == json.dumps(_lists(manifest), sort_keys=True)
    assert set(a) == set(arrays)
    for k, v in arrays.items():
        assert _same_array(np.asarray(v), a[k]), k


def test_container_layout(tmp_path):
    p = save_project_file(tmp_path / "p.fauna", {"video": {"path": "clip.mp4"}},
                          {"motion/rotations": np.zeros((3, 2, 3))})
    with zipfile.ZipFile(p) as zf:
        assert set(zf.namelist()) == {"manifest.json", "arrays.npz"}
        doc = json.loads(zf.read("manifest.json"))
        npz = zf.read("arrays.npz")
    assert doc["format"] == "fauna_nb.project"
    assert doc["schema_version"] == SCHEMA_VERSION
    import hashlib

    assert doc["members"]["arrays.npz"]["sha256"] == hashlib.sha256(npz).hexdigest()
    assert doc["content"] == {"video": {"path": "clip.mp4"}}
    assert doc["arrays"]["motion/rotations"] == {"dtype": "<f8", "shape": [3, 2, 3]}
    info = pf.inspect_project_file(p)
    assert info["schema_version"] == SCHEMA_VERSION and info["arrays"] == doc["arrays"]


def test_bad_inputs_write_nothing(tmp_path):
    p = tmp_path / "p.fauna"
    with pytest.raises(TypeError, match="Python objects"):
        save_project_file(p, {}, {"o": np.array([{"a": 1}], dtype=object)})
    with pytest.raises(ValueError, match="finite"):
        save_project_file(p, {"x": float("nan")}, {})
    with pytest.raises(TypeError, match="keys must be str"):
        save_project_file(p, {1: 2}, {})
    with pytest.raises(TypeError, match="put arrays in"):
        save_project_file(p, {"a": np.zeros(3)}, {})
    with pytest.raises(ValueError, match="safe relative"):
        save_project_file(p, {}, {"../x": np.zeros(1)})
    assert list(tmp_path.iterdir()) == []


def test_refuses_overwrite_and_keeps_backup(tmp_path):
    p = tmp_path / "p.fauna"
    save_project_file(p, {"v": 1}, {"a": np.arange(3)})
    with pytest.raises(FileExistsError, match="overwrite=True"):
        save_project_file(p, {"v": 2}, {})
    assert load_project_file(p)[0] == {"v": 1}
    save_project_file(p, {"v": 2}, {"b": np.ones(2)}, overwrite=True)
    assert load_project_file(p)[0] == {"v": 2}
    m, a = load_project_file(p.with_name("p.fauna.bak"))
    assert m == {"v": 1} and np.array_equal(a["a"], np.arange(3))
    assert sorted(x.name for x in tmp_path.iterdir()) == ["p.fauna", "p.fauna.bak"]


@pytest.fixture
def saved(tmp_path):
    """A valid project file with one float array of 1000 values."""
    p = save_project_file(tmp_path / "p.fauna", {"name": "horse"},
                          {"x": np.linspace(0, 1, 1000)})
    return p


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.9, 0.99])
def test_truncated_file_rejected(saved, keep):
    data = saved.read_bytes()
    saved.write_bytes(data[: int(len(data) * keep)])
    before = saved.read_bytes()
    with pytest.raises(ProjectFileError):
        load_project_file(saved)
    assert saved.read_bytes() == before  # loading never writes


def test_corrupted_bytes_rejected(saved):
    data = bytearray(saved.read_bytes())
    rng = np.random.default_rng(3)
    n_rejected = 0
    for pos in rng.integers(0, len(data), 40):
        bad = bytearray(data)
        bad[pos] ^= 0xFF
        saved.write_bytes(bytes(bad))
        try:
            load_project_file(saved)
        except ProjectFileError:
            n_rejected += 1
        else:  # a flip in unused header fields (timestamps ...) may be harmless: data intact
            m, a = load_project_file(saved)
            assert m == {"name": "horse"} and np.array_equal(a["x"], np.linspace(0, 1, 1000))
    assert n_rejected >= 30


def _rewrite(path, manifest_doc=None, npz=None, drop=None):
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    if manifest_doc is not None:
        members["manifest.json"] = json.dumps(manifest_doc).encode()
    if npz is not None:
        members["arrays.npz"] = npz
    if drop:
        members.pop(drop)
    with zipfile.ZipFile(path, "w") as zf:
        for n, b in members.items():
            zf.writestr(n, b)


def _doc(path):
    with zipfile.ZipFile(path) as zf:
        return json.loads(zf.read("manifest.json"))


def test_checksum_mismatch_rejected(saved):
    import io

    buf = io.BytesIO()
    np.savez(buf, x=np.linspace(0, 2, 1000))  # valid zip, valid npz, wrong content
    _rewrite(saved, npz=buf.getvalue())
    with pytest.raises(ProjectFileError, match="SHA-256"):
        load_project_file(saved)


def test_missing_member_rejected(saved):
    _rewrite(saved, drop="arrays.npz")
    with pytest.raises(ProjectFileError, match="missing members"):
        load_project_file(saved)


def test_newer_schema_rejected_clearly(saved):
    doc = _doc(saved)
    doc["schema_version"] = SCHEMA_VERSION + 1
    _rewrite(saved, manifest_doc=doc)
    with pytest.raises(ProjectFileVersionError, match="written by a newer fauna_nb"):
        load_project_file(saved)


def test_wrong_format_and_not_zip(saved, tmp_path):
    doc = _doc(saved)
    doc["format"] = "something.else"
    _rewrite(saved, manifest_doc=doc)
    with pytest.raises(ProjectFileError, match="not a fauna_nb project"):
        load_project_file(saved)
    other = tmp_path / "text.fauna"
    other.write_text("hello")
    with pytest.raises(ProjectFileError, match="truncated or corrupt"):
        load_project_file(other)
    with pytest.raises(FileNotFoundError):
        load_project_file(tmp_path / "absent.fauna")


def test_crash_mid_save_leaves_previous_file(saved, monkeypatch):
    before = saved.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("simulated power cut")

    monkeypatch.setattr(pf.os, "replace", boom)
    with pytest.raises(OSError, match="power cut"):
        save_project_file(saved, {"name": "new"}, {"x": np.zeros(10)}, overwrite=True)
    monkeypatch.undo()
    assert saved.read_bytes() == before
    assert load_project_file(saved)[0] == {"name": "horse"}
    leftovers = [p.name for p in saved.parent.iterdir() if p.name.endswith(".tmp")]
    assert leftovers == []


def test_crash_while_writing_zip(saved, monkeypatch):
    before = saved.read_bytes()
    real = pf._write_zip

    def half(fh, manifest_bytes, npz):
        fh.write(b"PK\x03\x04partial")  # some bytes reach the temp file, then the crash
        raise KeyboardInterrupt

    monkeypatch.setattr(pf, "_write_zip", half)
    with pytest.raises(KeyboardInterrupt):
        save_project_file(saved, {"name": "new"}, {}, overwrite=True)
    monkeypatch.setattr(pf, "_write_zip", real)
    assert saved.read_bytes() == before
    assert sorted(p.name for p in saved.parent.iterdir()) == ["p.fauna"]


def test_autosaver_saves_and_records_errors(tmp_path):
    calls = []
    fail = threading.Event()

    def save():
        calls.append(time.monotonic())
        if fail.is_set():
            raise OSError("disk full")
        save_project_file(tmp_path / "auto.fauna", {"n": len(calls)}, {}, overwrite=True)

    seen = []
    saver = Autosaver(save, 0.05, on_error=seen.append)
    try:
        deadline = time.monotonic() + 5
        while saver.n_saves < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert saver.n_saves >= 3 and saver.running
        saver.check()  # no error yet
        fail.set()
        while not saver.errors and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        saver.stop()
    assert not saver.running
    assert isinstance(saver.last_error, OSError) and seen and isinstance(seen[0], OSError)
    with pytest.raises(RuntimeError, match="disk full"):
        saver.check()
    n = len(calls)
    time.sleep(0.15)
    assert len(calls) == n  # stopped means stopped
    assert load_project_file(tmp_path / "auto.fauna")[0]["n"] >= 3


def test_autosaver_validation_and_final_save():
    with pytest.raises(ValueError, match="interval_s"):
        Autosaver(lambda: None, 0)
    with pytest.raises(TypeError, match="callable"):
        Autosaver("save", 1.0)
    calls = []
    s = Autosaver(lambda: calls.append(1), 3600, start=False)
    assert not s.running
    s.stop(final_save=True)
    assert calls == [1] and s.n_saves == 1 and s.errors == []


def test_no_temp_files_after_success(tmp_path):
    for i in range(3):
        save_project_file(tmp_path / "p.fauna", {"i": i}, {"a": np.arange(i)}, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.fauna", "p.fauna.bak"]
    assert not any(name.startswith(".") for name in os.listdir(tmp_path))


# ---------------------------------------------------------------------- orphans of killed saves
_KILLED_SAVE = r"""
import os, sys, time
import numpy as np
from fauna_nb.io.project_file import save_project_file

target = sys.argv[1]
def stall(*a, **k):  # the save has written and verified its temporary file: stop here
    print("ready", flush=True)
    time.sleep(600)
os.replace = stall
save_project_file(target, {"round": 2}, {"a": np.arange(100000.0)}, overwrite=True)
"""


def test_sigkilled_save_orphan_is_removed_by_the_next_save(tmp_path):
    import signal
    import subprocess
    import sys

    target = tmp_path / "p.fauna"
    save_project_file(target, {"round": 1}, {"a": np.arange(3.0)})
    before = target.read_bytes()
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_SAVE, str(target)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        live = sorted(p for p in tmp_path.iterdir() if p.name.endswith(".tmp"))
        # stalled in os.replace: the backup's staging link and the new file's temporary file
        bak = [p for p in live if p.name.startswith(".p.fauna.bak.")]
        new = [p for p in live if p not in bak]
        assert len(bak) == 1 and len(new) == 1 and new[0].stat().st_size > 100000
        # while its writer lives, another save leaves the temporary file alone
        save_project_file(tmp_path / "other.fauna", {}, {})
        save_project_file(target, {"round": 1.5}, {}, overwrite=True)
        assert all(p.exists() for p in live)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert all(p.exists() for p in live)  # the killed save's orphans
    assert load_project_file(target)[0] == {"round": 1.5}  # nothing lost
    user = [tmp_path / n for n in (".p.fauna.tmp", "p.fauna.abcdefgh.tmp", ".p.fauna.mine.tmp",
                                   ".q.fauna.abcdefgh.tmp")]
    for u in user:
        u.write_text("the user's")
    save_project_file(target, {"round": 3}, {"a": np.arange(4.0)}, overwrite=True)
    assert not any(p.exists() for p in live)
    assert all(u.read_text() == "the user's" for u in user)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")) == sorted(
        u.name for u in user)
    assert load_project_file(target)[0] == {"round": 3}
    assert before  # the first version went to .bak and was then replaced by later saves


def test_text_writers_remove_orphans(tmp_path):
    """BVH and JSON saves (atomic text writes) remove a simulated orphan of their own target."""
    from fauna_nb.io import save_skeleton
    from fauna_nb.io._tempfiles import locked_temp
    from fauna_nb.model import Segment, Skeleton

    sk = Skeleton([Segment("a", None, length=1.0)])
    target = tmp_path / "s.json"
    fd, orphan = locked_temp(tmp_path, target.name)
    os.close(fd)  # its writer is gone
    fd2, live = locked_temp(tmp_path, target.name)  # a writer still at work
    try:
        save_skeleton(target, sk)
        assert not orphan.exists() and live.exists()
    finally:
        os.close(fd2)
        live.unlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]
