"""compare(): alignment, lag search, per-point errors, angles and Bland-Altman."""

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

import fauna_nb
from fauna_nb.io.bvh import read_bvh
from fauna_nb.model import Motion
from fauna_nb.motion import (
    PointSeries,
    bland_altman,
    compare,
    motion_to_dataframe,
    plot_bland_altman,
    point_series,
    umeyama,
)


@pytest.fixture(scope="module")
def take():
    """120 frames (1 s) of the bundled CMU take, in metres (CMU unit scale)."""
    sk, mo = read_bvh(fauna_nb.data.cmu_walk_path(), scale=fauna_nb.io.CMU_SCALE)
    sl = slice(600, 720)
    return sk, Motion(mo.rotations[sl].copy(), mo.root_translation[sl].copy(), mo.fps)


@pytest.mark.parametrize("seed", range(5))
def test_umeyama_recovers_a_similarity(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(40, 3))
    R = Rotation.random(random_state=seed).as_matrix()
    t = rng.normal(size=3)
    s = float(rng.uniform(0.5, 2.0))
    y = s * x @ R.T + t
    r2, t2, s2 = umeyama(x, y, scale=True)
    assert np.allclose(r2, R, atol=1e-10) and np.allclose(t2, t) and abs(s2 - s) < 1e-10
    assert np.linalg.det(r2) == pytest.approx(1.0)
    r3, t3, s3 = umeyama(x, s * x @ R.T + t, scale=False)
    assert s3 == 1.0 and np.allclose(r3, R, atol=1e-6)


def test_umeyama_never_returns_a_reflection():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(30, 3))
    y = x * np.array([1.0, 1.0, -1.0])  # a mirror image
    r, _, _ = umeyama(x, y)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_self_comparison_is_zero(take):
    sk, mo = take
    res = compare(mo, mo, skeleton=sk, align="none")
    assert res.mean_error == pytest.approx(0.0, abs=1e-12)
    assert (res.per_point["max"] < 1e-12).all()
    assert res.lag == 0 and len(res.points) == sk.n_segments


def test_rigid_alignment_removes_a_world_transform(take):
    sk, mo = take
    R = Rotation.from_euler("y", 25, degrees=True).as_matrix()
    ps = point_series(mo, sk)
    ref = PointSeries(ps.names, ps.positions @ R.T + np.array([0.3, 0.0, -1.2]), ps.fps)
    unaligned = compare(mo, ref, skeleton=sk, align="none")
    aligned = compare(mo, ref, skeleton=sk, align="rigid")
    scaled = PointSeries(ps.names, 1.1 * ref.positions, ps.fps)
    assert compare(mo, scaled, skeleton=sk, align="rigid").mean_error > 0.01
    assert compare(mo, scaled, skeleton=sk, align="similarity").mean_error < 1e-9
    assert unaligned.mean_error > 0.3
    assert aligned.mean_error < 1e-9
    assert np.allclose(aligned.transform["R"], R, atol=1e-8)


def test_lag_search_finds_the_shift(take):
    sk, mo = take
    lag = 4
    ref = Motion(mo.rotations[lag:], mo.root_translation[lag:], mo.fps)
    est = Motion(mo.rotations[:-lag], mo.root_translation[:-lag], mo.fps)
    # estimate frame i is reference frame i - lag
    res = compare(est, ref, skeleton=sk, align="translation", max_lag=8)
    assert res.lag == -lag
    assert res.mean_error < 1e-9
    assert compare(est, ref, skeleton=sk, align="translation").mean_error > 0.005


def test_depth_alignment_is_the_accuracy_benchmark_metric(take):
    """compare(align="depth", points="ends") equals the benchmark's rule, computed here
    independently: every joint and segment end, each frame's mean depth aligned, mean
    Euclidean error in % of body height."""
    sk, mo = take
    rng = np.random.default_rng(3)
    rots = mo.rotations + rng.normal(0, 0.05, mo.rotations.shape)
    trans = mo.root_translation + np.array([0.0, 0.0, 1.0]) * rng.normal(0, 0.3, (mo.n_frames, 1))
    est = Motion(rots, trans, mo.fps)
    start_t, end_t = fauna_nb.model.segment_endpoints(sk, mo)
    start_e, end_e = fauna_nb.model.segment_endpoints(sk, est)
    leaves = [i for i, s in enumerate(sk.names) if not sk.children(s) and sk.lengths[i] > 0]
    truth = np.concatenate([start_t, end_t[:, leaves]], axis=1)
    guess = np.concatenate([start_e, end_e[:, leaves]], axis=1)
    guess[..., 2] += (truth[..., 2].mean(axis=1) - guess[..., 2].mean(axis=1))[:, None]
    height = float(np.ptp(truth[0, :, 1]))
    expected = np.linalg.norm(guess - truth, axis=-1).mean() / height * 100
    res = compare(est, mo, skeleton=sk, points="ends", align="depth", height=height)
    assert res.mean_error_pct == pytest.approx(expected, rel=1e-12)
    assert res.mean_error_pct > 1.0  # the perturbation is really there
    # a pure depth offset per frame costs nothing under this rule
    dz = np.c_[np.zeros((mo.n_frames, 2)), rng.normal(0, 1, mo.n_frames)]
    shifted = Motion(mo.rotations, mo.root_translation + dz, mo.fps)
    assert compare(shifted, mo, skeleton=sk, points="ends", align="depth").mean_error < 1e-9


def test_tables_and_angles(take):
    sk, mo = take
    rng = np.random.default_rng(7)
    noisy = mo.rotations.copy()
    j = sk.index("LeftUpLeg") if "LeftUpLeg" in sk else 2
    noise = rng.normal(0, np.deg2rad(2.0), mo.n_frames)
    noisy[:, j, 0] += noise
    est_df = motion_to_dataframe(sk, Motion(noisy, mo.root_translation, mo.fps), positions="joints")
    ref_df = motion_to_dataframe(sk, mo, positions="joints")
    res = compare(est_df, ref_df, align="none")
    row = res.angles.loc[f"{sk.names[j]}/flexion"]
    assert row["rmse"] == pytest.approx(np.sqrt(np.mean(np.rad2deg(noise) ** 2)), rel=1e-9)
    assert row["bias"] == pytest.approx(np.rad2deg(noise).mean(), abs=1e-9)
    others = res.angles.drop(index=f"{sk.names[j]}/flexion")
    assert (others["rmse"] < 1e-9).all()
    # a reference table in millimetres is converted
    mm = ref_df.copy()
    pos = [c for c in mm.columns if c[1] == "position"]
    mm[pos] = mm[pos] * 1000.0
    mm.attrs = dict(ref_df.attrs, units=dict(ref_df.attrs["units"], position="mm"))
    assert compare(ref_df, mm, align="none").mean_error < 1e-12


def test_angle_differences_wrap_at_180(take):
    sk, mo = take
    a = motion_to_dataframe(sk, mo, positions="joints")
    b = a.copy()
    col = [c for c in a.columns if c[1] == "angle"][0]
    a[col] = 179.0
    b[col] = -179.0
    res = compare(a, b, align="none")
    assert res.angles.loc[f"{col[0]}/{col[2]}", "rmse"] == pytest.approx(2.0)


def test_bland_altman_values():
    a = np.array([10.0, 12.0, 14.0, 16.0, np.nan])
    b = np.array([9.0, 12.5, 13.0, 15.0, 3.0])
    ba = bland_altman(a, b)
    d = np.array([1.0, -0.5, 1.0, 1.0])
    assert ba["n"] == 4
    assert ba["bias"] == pytest.approx(d.mean())
    assert ba["sd"] == pytest.approx(d.std(ddof=1))
    assert ba["loa_high"] == pytest.approx(d.mean() + 1.96 * d.std(ddof=1))
    assert np.allclose(ba["mean"], (a[:4] + b[:4]) / 2)


def test_plot_bland_altman_draws_bias_and_limits():
    import matplotlib

    matplotlib.use("Agg")
    ax = plot_bland_altman([1.0, 2.0, 3.0], [1.5, 2.0, 2.0], label="knee flexion")
    assert len(ax.lines) == 3
    ys = sorted(line.get_ydata()[0] for line in ax.lines)
    ba = bland_altman([1.0, 2.0, 3.0], [1.5, 2.0, 2.0])
    assert ys == pytest.approx(sorted([ba["loa_low"], ba["bias"], ba["loa_high"]]))


def test_rename_and_names(take):
    sk, mo = take
    ps = point_series(mo, sk)
    ref = PointSeries([f"m_{n}" for n in ps.names], ps.positions, ps.fps)
    with pytest.raises(ValueError, match="share no point names"):
        compare(ps, ref)
    res = compare(ps, ref, rename={n: f"m_{n}" for n in ps.names}, names=["m_Hips", "m_Head"],
                  align="none")
    assert res.points == ["m_Hips", "m_Head"] and res.mean_error == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"align": "affine"}, "align must be one of"),
        ({"max_lag": -1}, "max_lag"),
        ({"height": 0.0}, "height"),
        ({"names": ["nope"]}, "not in both"),
    ],
)
def test_bad_arguments(take, kwargs, match):
    sk, mo = take
    with pytest.raises(ValueError, match=match):
        compare(mo, mo, skeleton=sk, **kwargs)


def test_bad_inputs(take):
    sk, mo = take
    with pytest.raises(ValueError, match="needs its skeleton"):
        compare(mo, mo)
    with pytest.raises(TypeError, match="expected a PointSeries"):
        compare([1, 2], mo, skeleton=sk)
    with pytest.raises(ValueError, match="no 'position' columns"):
        compare(motion_to_dataframe(sk, mo, positions="none"), mo, skeleton=sk)
    with pytest.raises(ValueError, match="shape"):
        PointSeries(["a"], np.zeros((3, 2, 3)))
    with pytest.raises(ValueError, match="at least 3"):
        umeyama(np.zeros((2, 3)), np.zeros((2, 3)))
    flat = pd.DataFrame({"a": [1.0]})
    with pytest.raises(ValueError, match="column level"):
        point_series(flat)
