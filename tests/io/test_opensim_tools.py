"""fauna_nb's TRC and MOT files read by OpenSim itself, and OpenSim's inverse kinematics
run on fauna_nb's exported markers compared with fauna_nb's own joint angles.

What agrees and why: a small OpenSim model is built from the CMU skeleton's rest pose
(pelvis on a free joint, the right hip a ball joint, knee and ankle pin joints about the
segments' local X axes, whose frames are fauna_nb's segment frames). OpenSim's hip
coordinates are then a body-fixed X-Y-Z triple relative to the rest orientation, the same
as fauna_nb's intrinsic XYZ Euler angles, and its knee pin coordinate is fauna_nb's knee
flexion: both agree to hundredths of a degree. The ankle does not: CMU's foot has a second
degree of freedom (up to ~20 degrees about Z in this take) that a pin cannot follow, so the
pin angle differs by degrees wherever the foot turns about Z.
"""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import fauna_nb
from fauna_nb.io import CMU_SCALE, read_bvh, write_mot, write_trc
from fauna_nb.model import Motion, forward_kinematics, joint_positions
from fauna_nb.motion import motion_to_dataframe

osim = pytest.importorskip("opensim")
osim.Logger.setLevelString("error")


@pytest.fixture(scope="module")
def take():
    """2 s of the bundled CMU take (squats and jumps: knee flexion 20-80 deg) at 30 fps."""
    sk, mo = read_bvh(fauna_nb.data.cmu_walk_path(), scale=CMU_SCALE)
    idx = np.arange(1200, 1440, 4)
    return sk, Motion(mo.rotations[idx].copy(), mo.root_translation[idx].copy(), 30.0)


def _vec3_rows(table):
    rows = []
    for i in range(table.getNumRows()):
        r = table.getRowAtIndex(i)
        rows.append([[r[j].get(k) for k in range(3)] for j in range(table.getNumColumns())])
    return np.array(rows)


@pytest.mark.parametrize("units, factor", [("mm", 1000.0), ("m", 1.0), ("cm", 100.0)])
def test_trc_opens_in_opensim_with_the_same_values(take, tmp_path, units, factor):
    sk, mo = take
    df = motion_to_dataframe(sk, mo, positions="joints")
    df.loc[df.index[5], ("LeftFoot", "position", "x")] = np.nan  # a gap
    path = write_trc(tmp_path / "walk.trc", df, units=units)
    table = osim.TimeSeriesTableVec3(str(path))
    assert list(table.getColumnLabels()) == sk.names
    assert table.getTableMetaDataAsString("Units") == units
    assert float(table.getTableMetaDataAsString("DataRate")) == 30.0
    assert np.allclose(np.array(table.getIndependentColumn()), np.arange(mo.n_frames) / 30.0,
                       atol=1e-6)
    got = _vec3_rows(table)
    expect = joint_positions(sk, mo) * factor
    expect[5, sk.index("LeftFoot"), 0] = np.nan
    ok = np.isfinite(expect)
    assert np.all(np.isnan(got[~ok]))
    assert np.abs(got[ok] - expect[ok]).max() <= 5e-7 + 1e-12 * factor  # 6 decimals in the file


def test_mot_opens_in_opensim_with_the_same_values(take, tmp_path):
    sk, mo = take
    df = motion_to_dataframe(sk, mo, positions="none")
    path = write_mot(tmp_path / "angles.mot", df)
    table = osim.TimeSeriesTable(str(path))
    labels = list(table.getColumnLabels())
    assert labels[:3] == ["root_tx", "root_ty", "root_tz"]
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    for seg in ("RightLeg", "LeftUpLeg", "Head"):
        col = table.getDependentColumn(f"{seg}_flexion").to_numpy()
        assert np.abs(col - df[(seg, "angle", "flexion")].to_numpy()).max() <= 5e-7
    tx = table.getDependentColumn("root_tx").to_numpy()
    assert np.abs(tx - mo.root_translation[:, 0]).max() <= 5e-7
    storage = osim.Storage(str(path))
    assert storage.getSize() == mo.n_frames and storage.isInDegrees()


def _leg_model(sk):
    """OpenSim model of the pelvis and right leg with fauna_nb's segment frames."""
    zero = Motion(np.zeros((1, sk.n_segments, 3)), np.zeros((1, 3)), 30.0)
    world = forward_kinematics(sk, zero)[0]

    def rot(n):
        return world[sk.index(n), :3, :3]

    def pos(n):
        return world[sk.index(n), :3, 3]

    def euler(m):
        # a +-90 degree middle angle is "gimbal lock" for scipy, yet the triple still
        # composes back to the same matrix, which is all an offset frame needs
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return osim.Vec3(*Rotation.from_matrix(m).as_euler("XYZ"))

    def rel(a, b):
        return rot(a).T @ rot(b), osim.Vec3(*(rot(a).T @ (pos(b) - pos(a))))

    ry90 = Rotation.from_euler("y", 90, degrees=True).as_matrix()  # pin's Z -> segment's X
    model = osim.Model()
    model.setName("fauna_leg")
    bodies = {}
    for name in ("pelvis", "thigh_r", "shank_r", "foot_r"):
        bodies[name] = osim.Body(name, 1.0, osim.Vec3(0), osim.Inertia(0.01, 0.01, 0.01))
        model.addBody(bodies[name])
    v0 = osim.Vec3(0)
    model.addJoint(osim.FreeJoint("ground_pelvis", model.getGround(), v0, euler(rot("Hips")),
                                  bodies["pelvis"], v0, v0))
    m, t = rel("Hips", "RightUpLeg")
    model.addJoint(osim.BallJoint("hip_r", bodies["pelvis"], t, euler(m),
                                  bodies["thigh_r"], v0, v0))
    m, t = rel("RightUpLeg", "RightLeg")
    model.addJoint(osim.PinJoint("knee_r", bodies["thigh_r"], t, euler(m @ ry90),
                                 bodies["shank_r"], v0, euler(ry90)))
    m, t = rel("RightLeg", "RightFoot")
    model.addJoint(osim.PinJoint("ankle_r", bodies["shank_r"], t, euler(m @ ry90),
                                 bodies["foot_r"], v0, euler(ry90)))
    markers = {  # marker (a joint centre of fauna_nb's skeleton) -> (body, its segment)
        "Hips": ("pelvis", "Hips"), "RightUpLeg": ("pelvis", "Hips"),
        "LeftUpLeg": ("pelvis", "Hips"), "RightLeg": ("thigh_r", "RightUpLeg"),
        "RightFoot": ("shank_r", "RightLeg"), "RightToeBase": ("foot_r", "RightFoot"),
    }
    for name, (body, seg) in markers.items():
        local = rot(seg).T @ (pos(name) - pos(seg))
        model.addMarker(osim.Marker(name, bodies[body], osim.Vec3(*local)))
    model.finalizeConnections()
    model.initSystem()
    return model, list(markers)


def test_opensim_inverse_kinematics_on_fauna_markers(take, tmp_path):
    sk, mo = take
    model, names = _leg_model(sk)
    trc = write_trc(tmp_path / "markers.trc", joint_positions(sk, mo)[:, sk.indices(names)],
                    names, fps=30.0, units="mm")
    ik = osim.InverseKinematicsTool()
    ik.setModel(model)
    ik.setMarkerDataFileName(str(trc))
    ik.setStartTime(0.0)
    ik.setEndTime((mo.n_frames - 1) / 30.0)
    tasks = ik.getIKTaskSet()
    for n in names:  # the toe only steers the ankle pin (the foot has 2 DOF in the data)
        task = osim.IKMarkerTask()
        task.setName(n)
        task.setWeight(1e-3 if n == "RightToeBase" else 1.0)
        task.setApply(True)
        tasks.cloneAndAppend(task)
    ik.set_results_directory(str(tmp_path))
    ik.setOutputMotionFileName(str(tmp_path / "ik.mot"))
    assert ik.run()
    out = osim.TimeSeriesTable(str(tmp_path / "ik.mot"))
    assert out.getNumRows() == mo.n_frames

    def coord(n):
        return out.getDependentColumn(n).to_numpy()

    ours = np.rad2deg(mo.rotations)
    knee = ours[:, sk.index("RightLeg"), 0]
    assert np.ptp(knee) > 40  # a real range of motion, not a standing still
    assert np.sqrt(np.mean((coord("knee_r_coord_0") - knee) ** 2)) < 0.1
    for k in range(3):
        hip = ours[:, sk.index("RightUpLeg"), k]
        assert np.sqrt(np.mean((coord(f"hip_r_coord_{k}") - hip) ** 2)) < 0.1
    # the ankle pin cannot follow CMU's second foot rotation: it differs where that moves
    foot = ours[:, sk.index("RightFoot")]
    assert np.abs(foot[:, 1:]).max() > 10
    ankle_rms = np.sqrt(np.mean((coord("ankle_r_coord_0") - foot[:, 0]) ** 2))
    assert 1.0 < ankle_rms < 15.0
