"""DeepLabCut CSV/H5 reading and writing, checked against plain-text parsing."""

from __future__ import annotations

import csv

import numpy as np
import pandas as pd
import pytest

from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.io.dlc import DLCFormatError, DLCTracks, project_to_dlc, read_dlc, write_dlc
from fauna_nb.model import Motion, Segment, Skeleton


@pytest.fixture
def tracks():
    """Three bodyparts over six frames, one missing point, random likelihoods."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(0, 640, (6, 3, 2))
    pts[2, 1] = np.nan
    lik = rng.uniform(0, 1, (6, 3))
    lik[0, 0] = 0.1
    lik[1, 0] = 0.9
    return DLCTracks(["nose", "withers", "LF_toe"], pts, lik, scorer="DLC_resnet50_test")


def _plain_rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_csv_written_layout_parsed_as_text(tmp_path, tracks):
    p = write_dlc(tmp_path / "t.csv", tracks)
    rows = _plain_rows(p)
    assert rows[0][0] == "scorer" and set(rows[0][1:]) == {"DLC_resnet50_test"}
    assert rows[1][0] == "bodyparts"
    assert rows[1][1:4] == ["nose"] * 3 and rows[1][7:10] == ["LF_toe"] * 3
    assert rows[2] == ["coords"] + ["x", "y", "likelihood"] * 3
    data = rows[3:]
    assert len(data) == 6 and [r[0] for r in data] == [str(i) for i in range(6)]
    # frame 4, withers y: column 1 + 3*1 + 1
    assert float(data[4][5]) == pytest.approx(tracks.points[4, 1, 1], rel=1e-12)
    assert data[2][4] == "" and data[2][5] == ""  # missing point is an empty cell
    assert float(data[3][9]) == pytest.approx(tracks.likelihood[3, 2], rel=1e-12)


def test_csv_readable_by_pandas_like_dlc(tmp_path, tracks):
    p = write_dlc(tmp_path / "t.csv", tracks)
    df = pd.read_csv(p, header=[0, 1, 2], index_col=0)
    assert df.columns.get_level_values(1).unique().tolist() == tracks.bodyparts
    np.testing.assert_allclose(
        df.xs("y", axis=1, level=2).to_numpy(), tracks.points[:, :, 1], rtol=1e-12
    )


@pytest.mark.parametrize("ext", ["csv", "h5"])
def test_round_trip(tmp_path, tracks, ext):
    p = write_dlc(tmp_path / f"t.{ext}", tracks)
    back = read_dlc(p, likelihood_threshold=None)
    assert back.bodyparts == tracks.bodyparts
    assert back.scorer == tracks.scorer
    np.testing.assert_allclose(back.points, tracks.points, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(back.likelihood, tracks.likelihood, rtol=1e-12)
    assert back.frame_labels is None


def test_h5_layout_matches_dlc(tmp_path, tracks):
    p = write_dlc(tmp_path / "t.h5", tracks)
    df = pd.read_hdf(p, key="df_with_missing")
    assert list(df.columns.names) == ["scorer", "bodyparts", "coords"]
    np.testing.assert_allclose(
        df[("DLC_resnet50_test", "LF_toe", "x")].to_numpy(), tracks.points[:, 2, 0]
    )


def test_likelihood_threshold_sets_nan(tmp_path, tracks):
    p = write_dlc(tmp_path / "t.csv", tracks)
    back = read_dlc(p, likelihood_threshold=0.6)
    low = tracks.likelihood < 0.6
    assert np.isnan(back.points[low]).all()
    ok = ~low & np.isfinite(tracks.points).all(axis=2)
    np.testing.assert_allclose(back.points[ok], tracks.points[ok])
    assert np.isnan(back.points[0, 0]).all() and np.isfinite(back.points[1, 0]).all()


def test_reads_handwritten_dlc_csv(tmp_path):
    text = (
        "scorer,net,net,net,net,net,net\n"
        "bodyparts,snout,snout,snout,tail,tail,tail\n"
        "coords,x,y,likelihood,x,y,likelihood\n"
        "0,1.5,2.5,0.99,10,20,0.2\n"
        "1,,,0.0,11,21,0.95\n"
    )
    p = tmp_path / "hand.csv"
    p.write_text(text)
    t = read_dlc(p)
    assert t.bodyparts == ["snout", "tail"] and t.scorer == "net"
    np.testing.assert_array_equal(t.points[0, 0], [1.5, 2.5])
    assert np.isnan(t.points[0, 1]).all()  # likelihood 0.2 < 0.6
    np.testing.assert_array_equal(t.points[1, 1], [11, 21])
    np.testing.assert_allclose(t.likelihood, [[0.99, 0.2], [0.0, 0.95]])


def test_multi_animal_needs_individual(tmp_path):
    text = (
        "scorer,net,net,net,net,net,net\n"
        "individuals,a1,a1,a1,a2,a2,a2\n"
        "bodyparts,snout,snout,snout,snout,snout,snout\n"
        "coords,x,y,likelihood,x,y,likelihood\n"
        "0,1,2,0.9,5,6,0.8\n"
    )
    p = tmp_path / "ma.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match="multi-animal.*individual="):
        read_dlc(p)
    t = read_dlc(p, individual="a2")
    assert t.individual == "a2"
    np.testing.assert_array_equal(t.points[0, 0], [5, 6])
    with pytest.raises(ValueError, match="no individual"):
        read_dlc(p, individual="zebra")


@pytest.mark.parametrize("ext", ["csv", "h5"])
def test_training_labels_layout(tmp_path, tracks, ext):
    labels = [("labeled-data", "clip", f"img{i:03d}.png") for i in range(6)]
    p = write_dlc(
        tmp_path / f"CollectedData_me.{ext}", tracks, scorer="me", frame_labels=labels,
        include_likelihood=False,
    )
    if ext == "csv":
        rows = _plain_rows(p)
        assert rows[2][:3] == ["coords", "", ""] and rows[2][3:5] == ["x", "y"]
        assert rows[3][:3] == ["labeled-data", "clip", "img000.png"]
    back = read_dlc(p)
    assert back.frame_labels == tuple(labels)
    present = np.isfinite(tracks.points).all(axis=2)
    np.testing.assert_array_equal(np.isfinite(back.likelihood), present)


def test_write_array_and_validation(tmp_path):
    pts = np.zeros((3, 2, 2))
    with pytest.raises(ValueError, match="bodyparts are required"):
        write_dlc(tmp_path / "a.csv", pts)
    with pytest.raises(ValueError, match="shape"):
        write_dlc(tmp_path / "a.csv", np.zeros((3, 2)), ["a", "b"])
    with pytest.raises(ValueError, match=r"\.csv or \.h5"):
        write_dlc(tmp_path / "a.txt", pts, ["a", "b"])
    p = write_dlc(tmp_path / "a.csv", pts, ["a", "b"])
    with pytest.raises(FileExistsError):
        write_dlc(p, pts, ["a", "b"], overwrite=False)
    with pytest.raises(ValueError, match="likelihood_threshold"):
        read_dlc(p, likelihood_threshold=2)
    with pytest.raises(FileNotFoundError):
        read_dlc(tmp_path / "none.csv")
    (tmp_path / "bad.csv").write_text("a,b,c\n1,2,3\n")
    with pytest.raises(ValueError, match="not a DLC CSV"):
        read_dlc(tmp_path / "bad.csv")
    with pytest.raises(ValueError, match="points must have shape"):
        DLCTracks(["a"], np.zeros((2, 2, 2)), np.zeros((2, 2)))


def test_truncated_row_rejected(tmp_path, tracks):
    p = write_dlc(tmp_path / "t.csv", tracks)
    text = p.read_text().rstrip("\n")
    p.write_text(text[: text.rfind(",")] + "\n")
    with pytest.raises(ValueError, match="truncated"):
        read_dlc(p)


def _two_segment_skeleton():
    segs = [
        Segment("base", None, length=0.5),
        Segment("tip", "base", rest_translation=(0, 0, 0.5), length=0.3),
    ]
    return Skeleton(segs, name="stick", metadata={"landmarks": {"end": ["tip", [0, 0, 0.3]]}})


def test_project_to_dlc_joints_and_landmarks(tmp_path):
    sk = _two_segment_skeleton()
    rot = np.zeros((4, 2, 3))
    rot[:, 0, 0] = np.linspace(0, np.pi / 2, 4)  # flex the base about x
    trans = np.column_stack([np.arange(4) * 0.1, np.full(4, 1.0), np.zeros(4)])
    motion = Motion(rot, trans, fps=25)
    cam = OrthographicCamera(scale=100, cx=50, cy=200)
    t = project_to_dlc(sk, motion, cam, points="joints")
    assert t.bodyparts == ["base", "tip"] and t.fps == 25
    np.testing.assert_allclose(t.points[:, 0, 0], 50 + 100 * trans[:, 0])
    np.testing.assert_allclose(t.points[:, 0, 1], 200 - 100 * trans[:, 1])
    lm = project_to_dlc(sk, motion, cam, points="landmarks")
    assert lm.bodyparts == ["end"]
    # frame 0 is the rest pose: the end lies 0.8 m along world z -> same pixel as the base
    np.testing.assert_allclose(lm.points[0, 0], t.points[0, 0])
    p = write_dlc(tmp_path / "proj.csv", t)
    np.testing.assert_allclose(read_dlc(p).points, t.points, rtol=1e-12)
    with pytest.raises(ValueError, match="joints' or 'landmarks"):
        project_to_dlc(sk, motion, cam, points="bones")


# ---------------------------------------------------------------------------- safe loading
def _frame(tracks, individuals=None, index=None):
    cols = []
    for ind in individuals or [None]:
        for bp in tracks.bodyparts:
            for c in ("x", "y", "likelihood"):
                cols.append((tracks.scorer, bp, c) if ind is None else (tracks.scorer, ind, bp, c))
    names = ["scorer", "bodyparts", "coords"]
    if individuals:
        names.insert(1, "individuals")
    data = np.stack([tracks.points[..., 0], tracks.points[..., 1], tracks.likelihood], -1)
    data = data.reshape(tracks.n_frames, -1)
    if individuals:
        data = np.concatenate([data + 1000 * k for k in range(len(individuals))], axis=1)
    return pd.DataFrame(data, columns=pd.MultiIndex.from_tuples(cols, names=names), index=index)


@pytest.mark.parametrize("fmt", ["table", "fixed"])
def test_h5_read_with_h5py_equals_pandas(tmp_path, tracks, fmt):
    """DeepLabCut writes format='table'; both pandas layouts read without pandas/PyTables."""
    df = _frame(tracks)
    p = tmp_path / "t.h5"
    df.to_hdf(p, key="df_with_missing", format=fmt, mode="w")
    t = read_dlc(p, likelihood_threshold=None)
    assert t.bodyparts == tracks.bodyparts and t.scorer == tracks.scorer
    np.testing.assert_array_equal(t.points, tracks.points)
    np.testing.assert_array_equal(t.likelihood, tracks.likelihood)
    assert t.frame_labels is None


@pytest.mark.parametrize("fmt", ["table", "fixed"])
def test_h5_multi_animal(tmp_path, tracks, fmt):
    p = tmp_path / "ma.h5"
    _frame(tracks, individuals=["mare", "foal"]).to_hdf(p, key="df_with_missing", format=fmt)
    with pytest.raises(ValueError, match=r"ma\.h5 is a multi-animal.*\['mare', 'foal'\]"):
        read_dlc(p)
    t = read_dlc(p, individual="foal", likelihood_threshold=None)
    assert t.individual == "foal"
    np.testing.assert_array_equal(t.points, tracks.points + 1000)


def test_h5_labelled_data_multiindex_rows(tmp_path, tracks):
    rows = pd.MultiIndex.from_tuples(
        [("labeled-data", "clip", f"img{k:03d}.png") for k in range(tracks.n_frames)]
    )
    p = tmp_path / "CollectedData_me.h5"
    _frame(tracks, index=rows).to_hdf(p, key="df_with_missing", mode="w")
    t = read_dlc(p, likelihood_threshold=None)
    assert t.frame_labels[2] == ("labeled-data", "clip", "img002.png")


class _Payload:
    """Unpickling this creates a file: the proof that a loader ran code from the file."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_h5_pickled_callable_is_not_executed(tmp_path, tracks):
    marker = tmp_path / "pwned.txt"
    df = _frame(tracks)
    df[(tracks.scorer, "evil", "x")] = [_Payload(marker)] * tracks.n_frames
    p = tmp_path / "labels.h5"
    with pytest.warns(pd.errors.PerformanceWarning):
        df.to_hdf(p, key="df_with_missing", mode="w")  # pickles the object column
    pd.read_hdf(p)  # pandas does run it (the hazard) ...
    assert marker.exists()
    marker.unlink()
    with pytest.raises(DLCFormatError, match=r"labels\.h5: holds Python objects"):
        read_dlc(p)  # ... fauna_nb does not
    assert not marker.exists()


def test_h5_pickled_attribute_is_not_executed(tmp_path, tracks):
    """A table-layout file whose pickled column labels were replaced by a callable."""
    import pickle

    import h5py

    marker = tmp_path / "pwned.txt"
    p = tmp_path / "t.h5"
    _frame(tracks).to_hdf(p, key="df_with_missing", format="table", mode="w")
    with h5py.File(p, "r+") as f:
        f["df_with_missing"].attrs["non_index_axes"] = np.bytes_(
            pickle.dumps(_Payload(marker), protocol=0)
        )
    with pytest.raises(DLCFormatError, match=r"t\.h5: attribute 'non_index_axes'.*opcode"):
        read_dlc(p)
    assert not marker.exists()


@pytest.mark.parametrize(
    "content, pattern",
    [
        (b"not an hdf5 file at all", r"junk\.h5: not a readable HDF5 file"),
        (b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 4, r"junk\.h5: not a readable HDF5"),
        (b"", r"junk\.h5: not a readable HDF5"),
    ],
)
def test_garbage_h5(tmp_path, content, pattern):
    p = tmp_path / "junk.h5"
    p.write_bytes(content)
    with pytest.raises(DLCFormatError, match=pattern):
        read_dlc(p)


def test_h5_without_dataframe(tmp_path):
    import h5py

    p = tmp_path / "other.h5"
    with h5py.File(p, "w") as f:
        f.create_dataset("x", data=np.arange(3))
        f.create_group("df_with_missing")
    with pytest.raises(DLCFormatError, match=r"other\.h5: key 'df_with_missing' is not a pandas"):
        read_dlc(p)


def test_csv_non_utf8_names_the_file(tmp_path, tracks):
    p = write_dlc(tmp_path / "latin.csv", tracks)
    p.write_bytes(p.read_bytes().replace(b"withers", b"w\xe9thers"))
    with pytest.raises(DLCFormatError, match=r"latin\.csv: not UTF-8 text \(byte 0xe9 at line 2\)"):
        read_dlc(p)


def test_csv_cut_inside_last_number_is_detected(tmp_path):
    p = tmp_path / "cut.csv"
    full = (
        "scorer,s,s,s\nbodyparts,a,a,a\ncoords,x,y,likelihood\n0,1.5,2.5,0.9\n"
        "1,3.5,424.788,0.9\n"
    )
    p.write_text(full.replace("424.788,0.9\n", "42"))
    with pytest.raises(DLCFormatError, match=r"cut\.csv: the last line \(5\) does not end"):
        read_dlc(p)
    p.write_text(full.rstrip("\n"))  # complete but without the final newline
    assert read_dlc(p, incomplete_last_line="keep").points[1, 0, 1] == 424.788
    assert read_dlc(p, incomplete_last_line="drop").n_frames == 1


def test_csv_every_cut_point_errors_or_reads_a_true_prefix(tmp_path, tracks):
    """A file cut at any byte never reads a wrong number (the issue counted 17 of 241 wrong)."""
    p = write_dlc(tmp_path / "t.csv", tracks)
    raw = p.read_bytes()
    ref = read_dlc(p, likelihood_threshold=None)
    header = raw.index(b"\n0,")
    silent = errors = 0
    for cut in range(header, len(raw)):
        q = tmp_path / "c.csv"
        q.write_bytes(raw[:cut])
        try:
            t = read_dlc(q, likelihood_threshold=None)
        except DLCFormatError:
            errors += 1
            continue
        n = t.n_frames
        same = np.array_equal(t.points, ref.points[:n], equal_nan=True) and np.array_equal(
            t.likelihood, ref.likelihood[:n], equal_nan=True
        )
        silent += not same
    assert silent == 0
    assert errors > 0.9 * (len(raw) - header)


def test_dlc_error_is_a_value_error():
    assert issubclass(DLCFormatError, ValueError)
