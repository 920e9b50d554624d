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
