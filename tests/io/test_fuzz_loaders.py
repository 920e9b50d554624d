"""Fuzzing the BVH, DeepLabCut and project loaders: only the format's own error escapes.

Every example feeds a damaged or made-up file to a loader; the loader must
either return or raise its format's error type (:class:`BVHError`,
:class:`DLCFormatError`, :class:`ProjectFileError`), never anything else
(``KeyError``, ``IndexError``, ``RecursionError``, a raw HDF5 or numpy error
...). Hypothesis runs derandomized (a fixed seed) without an example database,
so the suite is reproducible. The outcome counts per loader are collected in
``OUTCOMES`` and checked at the end (``test_outcome_counts``).
"""

from __future__ import annotations

import collections
import copy
import io
import json
import zipfile

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fauna_nb.io.bvh import BVHError, read_bvh
from fauna_nb.io.dlc import DLCFormatError, read_dlc
from fauna_nb.io.project_file import ProjectFileError, load_project_file, save_project_file

OUTCOMES: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
FUZZ = settings(
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                           HealthCheck.data_too_large],
)


def _run(loader: str, allowed: type, fn):
    """Call ``fn``; record the outcome; fail on any exception other than ``allowed``."""
    try:
        fn()
    except allowed as exc:
        OUTCOMES[loader][type(exc).__name__] += 1
        assert str(exc), "an error without a message"
    except Exception as exc:  # noqa: BLE001 - this is the point of the fuzz test
        OUTCOMES[loader][f"UNHANDLED {type(exc).__name__}"] += 1
        raise
    else:
        OUTCOMES[loader]["ok"] += 1


# ---------------------------------------------------------------------------- byte mutations
@st.composite
def mutated(draw, seed: bytes, tokens: list[bytes]):
    """``seed`` with a few edits: cut, delete, insert, replace a byte, swap in a token."""
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        if not data:
            break
        op = draw(st.sampled_from(["cut", "delete", "insert", "byte", "token", "dup"]))
        i = draw(st.integers(0, len(data) - 1))
        if op == "cut":
            del data[i:]
        elif op == "delete":
            del data[i : i + draw(st.integers(1, 16))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "byte":
            data[i] = draw(st.integers(0, 255))
        elif op == "token":
            data[i:i] = draw(st.sampled_from(tokens))
        else:
            j = draw(st.integers(i, min(len(data), i + 80)))
            data[i:i] = data[i:j]
    return bytes(data)


# ---------------------------------------------------------------------------- BVH
BVH_SEED = b"""HIERARCHY
ROOT reference
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Hips
  {
    OFFSET 0 90 0
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    JOINT Leg
    {
      OFFSET 5 -40 0
      CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 -40 2
      }
    }
    JOINT Arm
    {
      OFFSET 20 30 0
      CHANNELS 2 Zrotation Xrotation
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 0 0 0 0 0 0 90 0 1 2 3 5 -40 0 4 5 6 7 8
0 0 0 0 0 0 10 91 0 1 2 3 5 -40 0 4 5 6 7 8
0 0 0 0 0 0 20 92 1 1 2 3 5 -40 0 4 5 6 7 8
"""
BVH_TOKENS = [b"nan", b"inf", b"1e999", b"-", b"{", b"}", b"ROOT ", b"JOINT X", b"End Site",
              b"CHANNELS 9", b"OFFSET", b"MOTION\n", b"Frames: 99999999999", b"Frame Time: 0",
              b"Xposition ", b"\x00", b"\xff\xfe", b"\r", b"9" * 400, b"1e308 1e308",
              b"Frames: -1"]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def test_bvh_seed_reads(folder):
    p = folder / "seed.bvh"
    p.write_bytes(BVH_SEED)
    sk, mo = read_bvh(p)
    assert sk.metadata["bvh"]["translation_joint"] == "Hips" and mo.n_frames == 3


@settings(FUZZ, max_examples=850)
@given(data=mutated(BVH_SEED, BVH_TOKENS))
def test_fuzz_bvh_bytes(folder, data):
    p = folder / "m.bvh"
    p.write_bytes(data)
    _run("bvh", BVHError, lambda: read_bvh(p))


@st.composite
def bvh_documents(draw):
    """Random hierarchies (any channels, any depth up to 6) with random frame values."""
    names = iter(f"j{k}" for k in range(100))
    chans_all = ["Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"]
    lines = ["HIERARCHY"]
    n_channels = 0

    def joint(depth, kw):
        nonlocal n_channels
        chans = draw(st.lists(st.sampled_from(chans_all), max_size=6, unique=True))
        n_channels += len(chans)
        off = draw(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=3))
        lines.append(f"{kw} {next(names)}\n{{\nOFFSET {' '.join(map(repr, off))}")
        lines.append(f"CHANNELS {len(chans)} {' '.join(chans)}")
        for _ in range(draw(st.integers(0, 2 if depth < 6 else 0))):
            if draw(st.booleans()):
                joint(depth + 1, "JOINT")
            else:
                lines.append("End Site\n{\nOFFSET 0 1 0\n}")
        lines.append("}")

    joint(0, "ROOT")
    n_frames = draw(st.integers(0, 4))
    values = st.floats(allow_nan=False, allow_infinity=False, width=32) | st.sampled_from(
        [0.0, 90.0, -90.0, 180.0, 1e30, -1e30])
    lines += ["MOTION", f"Frames: {n_frames}", "Frame Time: 0.01"]
    for _ in range(n_frames):
        lines.append(" ".join(repr(v) for v in draw(st.lists(values, min_size=n_channels,
                                                             max_size=n_channels))))
    return ("\n".join(lines) + "\n").encode()


@settings(FUZZ, max_examples=150)
@given(data=bvh_documents())
def test_fuzz_bvh_generated(folder, data):
    p = folder / "g.bvh"
    p.write_bytes(data)
    _run("bvh", BVHError, lambda: read_bvh(p, joint_positions="error"))


# ---------------------------------------------------------------------------- DLC
def _dlc_frame(n=4, individuals=None):
    cols = []
    for ind in individuals or [None]:
        for bp in ("Nose", "Wither", "Nearfrontfoot"):
            for c in ("x", "y", "likelihood"):
                cols.append(("DLC_net", bp, c) if ind is None else ("DLC_net", ind, bp, c))
    names = ["scorer", "bodyparts", "coords"] if not individuals else [
        "scorer", "individuals", "bodyparts", "coords"]
    data = np.round(np.random.default_rng(0).uniform(0, 999, (n, len(cols))), 3)
    return pd.DataFrame(data, columns=pd.MultiIndex.from_tuples(cols, names=names))


DLC_CSV_SEED = _dlc_frame().to_csv().encode()
DLC_TOKENS = [b",", b"\n", b"nan", b"inf", b"1e999", b"scorer", b"individuals,a,b",
              b"bodyparts", b"coords,x,y", b"likelihood", b"\xe9", b"\x00", b'"', b"\r\n",
              b"-"]


@settings(FUZZ, max_examples=760)
@given(data=mutated(DLC_CSV_SEED, DLC_TOKENS))
def test_fuzz_dlc_csv_bytes(folder, data):
    p = folder / "m.csv"
    p.write_bytes(data)
    _run("dlc", DLCFormatError, lambda: read_dlc(p, likelihood_threshold=None))


@pytest.fixture(scope="module")
def h5_seeds(folder):
    seeds = {}
    for fmt in ("table", "fixed"):
        for multi in (False, True):
            p = folder / f"seed_{fmt}_{multi}.h5"
            df = _dlc_frame(individuals=["a", "b"] if multi else None)
            df.to_hdf(p, key="df_with_missing", format=fmt, mode="w")
            seeds[(fmt, multi)] = p.read_bytes()
    return seeds


def test_h5_seeds_read(folder, h5_seeds):
    for (fmt, multi), raw in h5_seeds.items():
        p = folder / "s.h5"
        p.write_bytes(raw)
        t = read_dlc(p, individual="b" if multi else None)
        assert t.bodyparts == ["Nose", "Wither", "Nearfrontfoot"], fmt


@settings(FUZZ, max_examples=190)
@given(which=st.integers(0, 3), cut=st.floats(0, 1), flips=st.lists(
    st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=3))
def test_fuzz_dlc_h5_bytes(folder, h5_seeds, which, cut, flips):
    """Truncated and byte-flipped .h5 files (anywhere, the superblock included)."""
    raw = bytearray(list(h5_seeds.values())[which])
    for pos, b in flips:
        raw[int(pos * (len(raw) - 1))] = b
    raw = raw[: max(1, int(cut * len(raw)))] if cut < 0.95 else raw
    p = folder / "m.h5"
    p.write_bytes(bytes(raw))
    _run("dlc", DLCFormatError, lambda: read_dlc(p, individual=None))


_H5_EDITS = ["drop_dataset", "drop_attr", "object_attr", "garbage_attr", "codes_out",
             "shape", "dtype_str", "nlevels", "pickle_global", "pickle_junk"]

#: HDF5 edit -> (which dataset, its new contents from the old and the fuzz pick)
_REWRITES = {
    "codes_out": (lambda d: "label" in d, lambda v, pick: v + (pick % 7) - 3),
    "shape": (lambda d: d.endswith("values"),
              lambda v, pick: v.reshape(-1)[: max(1, v.size - pick % 5)]),
    "dtype_str": (lambda d: d.endswith("values"), lambda v, pick: v.astype("S8")),
}


@settings(FUZZ, max_examples=50)
@given(which=st.integers(0, 3), edits=st.lists(st.sampled_from(_H5_EDITS), min_size=1,
                                                  max_size=3), pick=st.integers(0, 10**6))
def test_fuzz_dlc_h5_structure(folder, h5_seeds, which, edits, pick):
    """Valid HDF5 files whose pandas structure was damaged with h5py."""
    import pickle

    import h5py

    p = folder / "e.h5"
    p.write_bytes(list(h5_seeds.values())[which])
    with h5py.File(p, "r+") as f:
        g = f["df_with_missing"]
        dsets = []
        g.visititems(lambda n, o: dsets.append(n) if isinstance(o, h5py.Dataset) else None)
        nodes = [g] + [g[d] for d in dsets]
        for e in edits:
            node = nodes[pick % len(nodes)]
            attrs = sorted(node.attrs)
            if e == "drop_dataset" and dsets:
                name = dsets[pick % len(dsets)]
                if name in g:
                    del g[name]
            elif e == "drop_attr" and attrs:
                del node.attrs[attrs[pick % len(attrs)]]
            elif e in ("object_attr", "pickle_global") and attrs:
                node.attrs[attrs[pick % len(attrs)]] = np.bytes_(pickle.dumps(print, protocol=0))
            elif e == "garbage_attr" and attrs:
                node.attrs[attrs[pick % len(attrs)]] = np.bytes_(b"(lp0\n(I1\n" * (pick % 5))
            elif e == "pickle_junk" and attrs:
                node.attrs[attrs[pick % len(attrs)]] = np.arange(pick % 4)
            elif e in _REWRITES:  # the first matching dataset, rewritten
                wanted, rewrite = _REWRITES[e]
                d = next((d for d in dsets if wanted(d) and d in g), None)
                if d is not None:
                    v = g[d][()]
                    del g[d]
                    g[d] = rewrite(v, pick)
            elif e == "nlevels":
                g.attrs["axis0_nlevels"] = pick % 40 - 5
    _run("dlc", DLCFormatError, lambda: read_dlc(p, individual="a" if which % 2 else None))


# ---------------------------------------------------------------------------- project
@pytest.fixture(scope="module")
def project_state():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from test_project_io import small_project

    from fauna_nb.project_io import project_to_state

    p = small_project()
    manifest, arrays = project_to_state(p)
    return p, manifest, arrays


#: replacement values: every JSON type, edge numbers, empty and nested containers
JSON_VALUES = [None, True, False, 0, -1, 1, 2**40, -(2**70), 0.5, -1e308, 1e308, "", "x",
               "\u00e9\u0000", [], {}, [None], [1, 2, 3], {"a": None}, {"": []}, [[[[]]]],
               {"format": "fauna_nb.project"}, [0.0] * 7, "nan"]


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


@settings(FUZZ, max_examples=800)
@given(data=st.data())
def test_fuzz_project_manifest(project_state, data):
    """A valid manifest with 1-3 values replaced, keys dropped or arrays removed/reshaped."""
    from fauna_nb.project import Project
    from fauna_nb.project_io import project_from_state

    p, manifest, arrays = project_state
    m = copy.deepcopy(manifest)
    a = dict(arrays)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = [q for q in _paths(m) if q]
        path = data.draw(st.sampled_from(paths))
        parent = m
        for k in path[:-1]:
            parent = parent[k]
        op = data.draw(st.sampled_from(["replace", "delete", "array"]))
        if op == "replace":
            parent[path[-1]] = copy.deepcopy(data.draw(st.sampled_from(JSON_VALUES)))
        elif op == "delete":
            del parent[path[-1]]
        else:
            k = data.draw(st.sampled_from(sorted(a)))
            if data.draw(st.booleans()):
                del a[k]
            else:
                a[k] = np.asarray(a[k]).reshape(-1)[: data.draw(st.integers(0, 3))]
    _run("project", ProjectFileError,
         lambda: project_from_state(m, a, path="p.fauna", video=p.video,
                                           project_class=Project))


@pytest.fixture(scope="module")
def container_bytes(project_state, folder):
    _, manifest, arrays = project_state
    p = save_project_file(folder / "seed.fauna", manifest, arrays, overwrite=True)
    return p.read_bytes()


@settings(FUZZ, max_examples=200)
@given(data=st.data())
def test_fuzz_project_container(folder, container_bytes, data):
    """Damaged zips, and zips whose manifest.json text was damaged (re-zipped, CRCs fine)."""
    if data.draw(st.booleans()):
        raw = data.draw(mutated(container_bytes, [b"PK", b"\x00" * 8]))
    else:
        with zipfile.ZipFile(io.BytesIO(container_bytes)) as z:
            members = {n: z.read(n) for n in z.namelist()}
        members["manifest.json"] = data.draw(mutated(
            members["manifest.json"], [b"null", b"[", b"]", b"{", b'"format"', b"1e999",
                                       b"[" * 3000, b'"schema_version": 99']))
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            for n, b in members.items():
                z.writestr(n, b)
        raw = buf.getvalue()
    p = folder / "m.fauna"
    p.write_bytes(raw)
    _run("project", ProjectFileError, lambda: load_project_file(p))


# ---------------------------------------------------------------------------- summary
def test_outcome_counts():
    """>= 1000 examples per loader, and no exception type but the format's own."""
    if len(OUTCOMES) < 3:
        pytest.skip("run with the fuzz tests above (the counts are theirs)")
    allowed = {"bvh": {"ok", "BVHError"}, "dlc": {"ok", "DLCFormatError"},
               "project": {"ok", "ProjectFileError", "ProjectFileVersionError"}}
    report = {k: dict(v) for k, v in OUTCOMES.items()}
    print("fuzz outcomes:", json.dumps(report, sort_keys=True))
    for loader, counts in OUTCOMES.items():
        assert sum(counts.values()) >= 1000, (loader, dict(counts))
        assert set(counts) <= allowed[loader], (loader, dict(counts))
        assert counts["ok"] > 0 and sum(counts.values()) - counts["ok"] > 0
