"""The torque pull's exact rotation step about an axis tilted to the image."""

import numpy as np
import pytest

from fauna_nb.capture.pull_torque import _axis_step


def _rotate(u, b, q):
    u = u / np.linalg.norm(u)
    return (q * np.cos(b) + np.cross(u, q) * np.sin(b) + u * (u @ q) * (1.0 - np.cos(b)))


@pytest.mark.parametrize("tilt", [0.0, 30.0, 60.0])
def test_axis_step_recovers_a_rotation_about_a_tilted_axis(tilt):
    rng = np.random.default_rng(3)
    m = 6
    world = np.zeros((1, 4, 4))
    world[0] = np.eye(4)
    plocal = rng.normal(size=(m, 3))
    pseg = np.zeros(m, dtype=np.int64)
    t = np.radians(tilt)
    u = np.array([np.sin(t), 0.0, np.cos(t)])  # the image normal turned about Y
    truth = 0.3
    moved = np.array([_rotate(u, truth, p) for p in plocal])
    target0 = moved[:, :2].copy()  # orthographic: the image is X, Y
    cam = np.array([1.0, 0.0, 0.0, np.inf])
    idx = np.arange(m, dtype=np.int64)
    b = _axis_step(world, pseg, plocal, target0, np.ones(m), cam, idx, np.zeros(3), u, 0.5,
                   np.empty(3), np.empty(3), np.empty(4))
    assert abs(b - truth) < 1e-8
    # clipped to the largest step, and no step when the vertices already fit
    b = _axis_step(world, pseg, plocal, target0, np.ones(m), cam, idx, np.zeros(3), u, 0.1,
                   np.empty(3), np.empty(3), np.empty(4))
    assert abs(b - 0.1) < 1e-12
    b = _axis_step(world, pseg, plocal, plocal[:, :2].copy(), np.ones(m), cam, idx,
                   np.zeros(3), u, 0.5, np.empty(3), np.empty(3), np.empty(4))
    assert abs(b) < 1e-12


def _horse_frame(seed, sigma):
    """The horse at rest anchored at its joints, and the joints' image after random joint
    rotations of ``sigma`` rad: (problem, rest angles, target px)."""
    import fauna_nb
    from fauna_nb.capture import OrthographicCamera, anchor_points, prepare_problem
    from fauna_nb.model import forward_kinematics

    sk = fauna_nb.horse()
    rot0 = np.zeros((sk.n_segments, 3))
    rot1 = rot0 + np.random.default_rng(seed).normal(0.0, sigma, rot0.shape)
    cam = OrthographicCamera(300.0, 400.0, 300.0)
    w0 = forward_kinematics(sk, (rot0, np.zeros(3)))
    anchors = anchor_points(sk, (rot0, np.zeros(3)), cam.project(w0[:, :3, 3]), cam,
                            candidates=[f"segment:{s}" for s in sk.names], frame=0)
    target = cam.project(anchors.world_points(forward_kinematics(sk, (rot1, np.zeros(3)))))
    return prepare_problem(sk, anchors, cam), rot0, target


def test_polish_finishes_what_the_sweeps_leave():
    """One sweep leaves a residual; the LM polish from its result brings it down."""
    from fauna_nb.capture.pull_torque import torque_pull_frame

    prob, rot0, target = _horse_frame(0, 0.05)
    weight = np.ones(target.shape[0])
    res = []
    for polish in (np.inf, 0.0):
        a, t = rot0.copy(), np.zeros(3)
        _, r = torque_pull_frame(prob, a, t, target, weight, n_iterations=1, tolerance=0.0,
                                 max_step=0.5, polish=polish)
        res.append(r)
    assert res[0] > 0.05
    assert res[1] < 0.5 * res[0]


def test_sweeps_stop_relative_to_the_residual():
    """The sweeps stop once the residual levels off (changes by less than 1 % of itself)
    instead of creeping on: fewer sweeps, within 5 % of the residual of the absolute stop."""
    from fauna_nb.capture.pull_torque import torque_pull_frame

    prob, rot0, exact = _horse_frame(1, 0.03)
    noisy = exact + np.random.default_rng(1).normal(0.0, 1.0, exact.shape)
    weight = np.ones(exact.shape[0])
    out = {}
    for name, target in (("exact", exact), ("noisy", noisy)):
        for rel in (0.0, None):
            a, t = rot0.copy(), np.zeros(3)
            out[name, rel] = torque_pull_frame(prob, a, t, target, weight, n_iterations=300,
                                               tolerance=1e-4, max_step=0.5, rel_tolerance=rel)
    for name in ("exact", "noisy"):
        assert out[name, None][0] < out[name, 0.0][0]  # fewer sweeps
        assert out[name, None][1] < 1.05 * out[name, 0.0][1]  # about the same residual


def test_gallop_torque_pull_is_nearly_deterministic():
    """One anchor frame on the galloping horse, keypoints moved by up to 1e-4 px: the 3D error
    changes by less than 0.05 % of the height (the issue's measure). Single joints still move
    by up to ~0.15 % (start-dependent end points along the spine's nearly flat directions),
    so the joint bound here is looser than the lsq pull's 0.05 % (test_pull_keypoints.py)."""
    from test_pull_keypoints import _error, _scene  # the same scene (tests/capture on sys.path)

    from fauna_nb.capture.keypoint_pull import pull_keypoints
    from fauna_nb.model import forward_kinematics

    sk, m, jp, height, cam, xy = _scene("gallop", n=20)
    xy2 = xy + np.random.default_rng(3).uniform(-1e-4, 1e-4, xy.shape)
    xy2[0] = xy[0]
    a = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method="torque")
    b = pull_keypoints(sk, m.pose(0), xy2, cam, bodyparts=sk.names, method="torque")
    pa = forward_kinematics(sk, a.motion)[:, :, :3, 3]
    pb = forward_kinematics(sk, b.motion)[:, :, :3, 3]
    moved = np.linalg.norm(pa - pb, axis=-1).max() / height * 100
    ea, eb = _error(sk, a.motion, jp, height), _error(sk, b.motion, jp, height)
    assert abs(ea - eb) < 0.05 and moved < 0.3, (moved, ea, eb)
