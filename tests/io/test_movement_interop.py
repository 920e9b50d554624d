"""movement interop: datasets movement accepts, and a DLC -> movement -> pull -> movement trip.

movement is an optional extra (``pip install 'fauna_nb[movement]'``); CI installs it
(see .ci/run), so these tests run there.
"""

import numpy as np
import pytest

import fauna_nb
from fauna_nb.capture import OrthographicCamera
from fauna_nb.contours import ContourTrack
from fauna_nb.io import (
    CMU_SCALE,
    DLCTracks,
    project_to_dlc,
    read_bvh,
    read_dlc,
    write_bvh,
    write_dlc,
)
from fauna_nb.io.movement_interop import from_movement, points_from_movement, to_movement
from fauna_nb.model import Motion, joint_positions

xr = pytest.importorskip("xarray")
movement = pytest.importorskip("movement")
from movement.io import load_poses  # noqa: E402
from movement.kinematics import compute_velocity  # noqa: E402
from movement.validators.datasets import ValidPosesInputs  # noqa: E402


@pytest.fixture(scope="module")
def take():
    """30 frames of the bundled CMU take at 30 fps, metres."""
    sk, mo = read_bvh(fauna_nb.data.cmu_walk_path(), scale=CMU_SCALE)
    idx = np.arange(800, 920, 4)
    return sk, Motion(mo.rotations[idx].copy(), mo.root_translation[idx].copy(), 30.0)


@pytest.fixture(scope="module")
def camera(take):
    sk, mo = take
    return OrthographicCamera(200.0, 480.0, 500.0)


def test_2d_tracks_match_movements_own_constructor(take, camera):
    sk, mo = take
    tracks = project_to_dlc(sk, mo, camera)
    tracks.likelihood[3, 2] = 0.25
    ds = to_movement(tracks)
    ValidPosesInputs.validate(ds)
    ref = load_poses.from_numpy(
        position_array=tracks.points.transpose(0, 2, 1)[..., None],
        confidence_array=tracks.likelihood[..., None],
        keypoint_names=tracks.bodyparts,
        individual_names=["id_0"],
        fps=30.0,
        source_software="fauna_nb",
    )
    xr.testing.assert_allclose(ds["position"], ref["position"])
    xr.testing.assert_allclose(ds["confidence"], ref["confidence"])
    for key in ("fps", "time_unit", "source_software", "ds_type"):
        assert ds.attrs[key] == ref.attrs[key]
    assert list(ds["space"].values) == ["x", "y"]


def test_contour_vertices_become_keypoints():
    t = ContourTrack.from_points("belly", 5, 2, [[10, 20], [30, 40], [50, 45]])
    ds = to_movement([t], fps=25.0)
    ValidPosesInputs.validate(ds)
    assert list(ds["keypoints"].values) == ["belly_0", "belly_1", "belly_2"]
    assert np.allclose(ds["position"].sel(time=2 / 25.0, individuals="id_0").values.T, t.points[2])
    # absent frames are NaN with NaN confidence
    assert np.isnan(ds["position"].isel(time=0).values).all()
    assert np.isnan(ds["confidence"].isel(time=0).values).all()


def test_3d_motion_and_movement_kinematics(take):
    sk, mo = take
    ds = to_movement(mo, skeleton=sk, points="all")
    ValidPosesInputs.validate(ds)
    assert list(ds["space"].values) == ["x", "y", "z"]
    assert ds.sizes["keypoints"] == sk.n_segments + len(sk.metadata.get("landmarks", {}))
    vel = compute_velocity(ds["position"])
    jp = joint_positions(sk, mo)
    expect = np.gradient(jp, 1 / 30.0, axis=0)
    got = vel.sel(keypoints=sk.names, individuals="id_0").transpose("time", "keypoints", "space")
    assert np.allclose(got.values, expect, atol=1e-9)
    back = points_from_movement(ds)
    assert np.allclose(back.positions[:, : sk.n_segments], jp)
    with pytest.raises(ValueError, match="3D"):
        from_movement(ds)


def test_dlc_to_movement_to_pull_to_movement(take, camera, tmp_path):
    """The whole trip, values checked at each step."""
    sk, mo = take
    # 1. a DeepLabCut file of the take's joints
    tracks = project_to_dlc(sk, mo, camera)
    csv = write_dlc(tmp_path / "walk.csv", tracks)
    # 2. movement loads it with its own DeepLabCut reader
    ds = movement.io.load_dataset(csv, source_software="DeepLabCut", fps=30.0)
    got = ds["position"].sel(individuals=ds["individuals"].values[0])
    assert np.allclose(got.transpose("time", "keypoints", "space").values, tracks.points, atol=1e-6)
    # 3. back into fauna_nb
    back = from_movement(ds)
    assert back.bodyparts == tracks.bodyparts and back.fps == 30.0
    assert np.allclose(back.points, tracks.points, atol=1e-6)
    # 4. pulled by the command line from the anchor frame's pose
    kp = write_dlc(tmp_path / "from_movement.csv", back)
    first = Motion(mo.rotations[:1], mo.root_translation[:1], 30.0)
    model = write_bvh(tmp_path / "model.bvh", sk, first)
    out = tmp_path / "pulled.bvh"
    from fauna_nb.cli import main

    s, (cx, cy) = camera.scale, (camera.cx, camera.cy)
    bvh_scale = sk.metadata["bvh"]["unit_scale"]
    rc = main(["pull", "--model", str(model), "--keypoints", str(kp), "--anchor-frame", "0",
               "--camera", "ortho", "--scale", repr(s), f"--center={cx!r},{cy!r}",
               "--bvh-scale", repr(bvh_scale), "--out", str(out)])
    assert rc == 0
    sk2, pulled = read_bvh(out, scale=bvh_scale)
    assert pulled.n_frames == mo.n_frames
    # the pull reproduces the 2D keypoints
    reproj = project_to_dlc(sk2, pulled, camera)
    assert np.nanmean(np.linalg.norm(reproj.points - tracks.points, axis=-1)) < 2.0
    # 5. and its 3D joints go back to movement, where kinematics run on them
    ds3 = to_movement(pulled, skeleton=sk2, points="joints")
    ValidPosesInputs.validate(ds3)
    speed = movement.kinematics.compute_speed(ds3["position"].sel(keypoints="Hips"))
    hips = joint_positions(sk2, pulled)[:, 0]
    expect = np.linalg.norm(np.gradient(hips, 1 / 30.0, axis=0), axis=-1)
    assert np.allclose(speed.values.ravel(), expect, atol=1e-9)


def test_multi_individual_datasets():
    a = DLCTracks(["nose", "tail"], np.arange(12.0).reshape(3, 2, 2), np.ones((3, 2)))
    b = DLCTracks(["nose", "tail"], 100 + np.arange(12.0).reshape(3, 2, 2), np.ones((3, 2)))
    ds = to_movement([a, b], individuals=["mare", "foal"], fps=10.0)
    ValidPosesInputs.validate(ds)
    with pytest.raises(ValueError, match="individual="):
        from_movement(ds)
    foal = from_movement(ds, individual="foal")
    assert np.allclose(foal.points, b.points) and foal.individual == "foal"
    with pytest.raises(ValueError, match="no individual"):
        from_movement(ds, individual="stallion")
    with pytest.raises(ValueError, match="same keypoints"):
        to_movement([a, DLCTracks(["nose"], np.zeros((3, 1, 2)), np.ones((3, 1)))])


def test_confidence_threshold_and_missing_scores(tmp_path):
    pts = np.arange(12.0).reshape(3, 2, 2)
    ds = load_poses.from_numpy(position_array=pts.transpose(0, 2, 1)[..., None],
                               keypoint_names=["a", "b"], fps=5.0)
    tr = from_movement(ds)  # movement fills absent scores with NaN: present points count as 1
    assert np.all(tr.likelihood == 1.0)
    conf = np.array([[0.9, 0.1], [0.9, 0.9], [0.2, 0.9]])[..., None]
    ds = load_poses.from_numpy(position_array=pts.transpose(0, 2, 1)[..., None],
                               confidence_array=conf, keypoint_names=["a", "b"], fps=5.0)
    tr = from_movement(ds, likelihood_threshold=0.5)
    assert np.isnan(tr.points[0, 1]).all() and np.isnan(tr.points[2, 0]).all()
    assert np.isfinite(tr.points[1]).all()
    # and the file written from it is read back by fauna_nb with the same values
    p = write_dlc(tmp_path / "t.csv", tr)
    again = read_dlc(p)
    assert np.allclose(again.likelihood, tr.likelihood)


def test_bad_input():
    with pytest.raises(TypeError, match="expected DLCTracks"):
        to_movement(42)
    with pytest.raises(TypeError, match="xarray.Dataset"):
        from_movement({"position": 1})
    with pytest.raises(ValueError, match="needs its skeleton"):
        to_movement(Motion(np.zeros((2, 1, 3)), np.zeros((2, 3)), 30.0))
