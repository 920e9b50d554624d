"""read_c3d: marker trajectories from files written by an independent C3D writer (the
pure-Python ``c3d`` package), units, axes, invalid samples, bad files, and compare()."""

import numpy as np
import pytest

import fauna_nb
from fauna_nb.io import CMU_SCALE, read_bvh
from fauna_nb.io.c3d import C3DError, read_c3d
from fauna_nb.model import Motion, joint_positions
from fauna_nb.motion import compare

c3d = pytest.importorskip("c3d")
pytest.importorskip("ezc3d")

pytestmark = pytest.mark.filterwarnings("ignore:No analog data found:UserWarning")


def _write(path, labels, xyz, *, rate=100.0, units="mm", invalid=(), first_frame=1):
    """xyz (F, M, 3) in the file's units and axes; invalid: (frame, marker) pairs."""
    w = c3d.Writer(point_rate=rate, point_units=units)
    w.set_point_labels(labels)
    if first_frame != 1:
        w.set_start_frame(first_frame)
    for f in range(xyz.shape[0]):
        pts = np.zeros((len(labels), 5), dtype=np.float32)
        pts[:, :3] = xyz[f]
        for ff, m in invalid:
            if ff == f:
                pts[m, 3] = -1.0
        w.add_frames([(pts, np.zeros((0, 0)))])
    with open(path, "wb") as h:
        w.write(h)
    return path


@pytest.fixture(scope="module")
def take():
    sk, mo = read_bvh(fauna_nb.data.cmu_walk_path(), scale=CMU_SCALE)
    idx = np.arange(900, 960)
    return sk, Motion(mo.rotations[idx].copy(), mo.root_translation[idx].copy(), 120.0)


def _xyz(df, name):
    return df[[(name, "position", k) for k in "xyz"]].to_numpy()


def _z_up(p):
    """fauna_nb (Y up, Z toward camera) -> a laboratory's Z-up axes: (x, y, z) -> (x, -z, y)."""
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def test_markers_read_in_metres_and_fauna_axes(take, tmp_path):
    sk, mo = take
    jp = joint_positions(sk, mo)
    path = _write(tmp_path / "walk.c3d", sk.names, _z_up(jp) * 1000.0, rate=120.0)
    df = read_c3d(path)
    assert df.attrs["fps"] == 120.0 and df.attrs["file_units"] == "mm"
    assert df.attrs["labels"] == sk.names and df.attrs["source_file"] == "walk.c3d"
    got = np.stack([_xyz(df, n) for n in sk.names], axis=1)
    assert np.abs(got - jp).max() < 1e-5  # float32 millimetres
    assert np.allclose(df[("time", "", "")].to_numpy(), np.arange(len(df)) / 120.0)
    # the same file with its own axes kept
    raw = read_c3d(path, up="y")
    assert np.abs(raw[(sk.names[3], "position", "z")].to_numpy() - jp[:, 3, 1]).max() < 1e-5


@pytest.mark.parametrize("units, factor", [("m", 1.0), ("cm", 100.0), ("mm", 1000.0)])
def test_units(tmp_path, units, factor):
    xyz = np.array([[[0.1, 0.2, 0.3]], [[0.4, 0.5, 0.6]]])
    df = read_c3d(_write(tmp_path / "u.c3d", ["m1"], xyz * factor, units=units), up="y")
    assert np.allclose(_xyz(df, "m1"), xyz[:, 0], atol=1e-6)


def test_invalid_samples_become_nan_and_first_frame(tmp_path):
    xyz = np.arange(4 * 2 * 3, dtype=float).reshape(4, 2, 3) + 1.0
    df = read_c3d(_write(tmp_path / "g.c3d", ["a", "b"], xyz, invalid=[(2, 1)], first_frame=10),
                  up="y")
    assert list(df.index) == [10, 11, 12, 13]
    assert np.isnan(_xyz(df, "b")[2]).all()
    assert np.isnan(df.loc[12, ("b", "residual", "")])
    assert np.isfinite(_xyz(df, "a")[2]).all()
    sub = read_c3d(tmp_path / "g.c3d", markers=["b"], up="y")
    assert sub.attrs["labels"] == ["b"] and ("a", "position", "x") not in sub.columns
    with pytest.raises(C3DError, match="no markers"):
        read_c3d(tmp_path / "g.c3d", markers=["c"])


def test_bad_files(tmp_path):
    with pytest.raises(C3DError, match="no such file"):
        read_c3d(tmp_path / "missing.c3d")
    junk = tmp_path / "junk.c3d"
    junk.write_bytes(b"\x00\x01not a c3d file" * 10)
    with pytest.raises(C3DError, match="junk.c3d"):
        read_c3d(junk)
    empty = tmp_path / "empty.c3d"
    empty.write_bytes(b"")
    with pytest.raises(C3DError, match="empty.c3d"):
        read_c3d(empty)
    good = _write(tmp_path / "ok.c3d", ["a"], np.ones((2, 1, 3)))
    with pytest.raises(C3DError, match="POINT:UNITS"):
        read_c3d(good, units="furlong")
    with pytest.raises(ValueError, match="up must be"):
        read_c3d(good, up="x")
    with pytest.raises(TypeError):
        read_c3d(42)


def test_compare_a_motion_with_c3d_markers(take, tmp_path):
    """The validation workflow: markers of the truth in a C3D file, a perturbed motion
    compared with them after rigid alignment; the figure matches the direct computation."""
    sk, mo = take
    jp = joint_positions(sk, mo)
    # the laboratory's frame is turned and shifted against fauna_nb's
    lab = _z_up(jp) * 1000.0 + np.array([1500.0, -300.0, 0.0])
    ref = read_c3d(_write(tmp_path / "truth.c3d", sk.names, lab, rate=120.0))
    rng = np.random.default_rng(0)
    est = Motion(mo.rotations + rng.normal(0, 0.03, mo.rotations.shape), mo.root_translation, 120.0)
    res = compare(est, ref, skeleton=sk, align="rigid")
    # direct: rigid alignment of the estimate's joints onto the truth's (same frame, so the
    # alignment is the identity up to the small fit of the noise)
    direct = compare(est, mo, skeleton=sk, align="rigid")
    assert res.mean_error == pytest.approx(direct.mean_error, abs=2e-5)
    assert res.mean_error > 0.005
    assert set(res.per_point.index) == set(sk.names)
