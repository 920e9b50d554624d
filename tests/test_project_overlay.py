"""Project.fit_keyframe_multistart and Project.overlay on the bundled race horse."""

from __future__ import annotations

import numpy as np

import fauna_nb
from fauna_nb.capture.fit import starting_poses
from fauna_nb.capture.landmark_maps import with_keypoint_landmarks
from fauna_nb.demo import build_skeleton


def test_landmark_key_frame_and_overlay(tmp_path):
    tr = fauna_nb.data.race_horse_landmarks()
    targets = {n: tr.points[0, j] for j, n in enumerate(tr.bodyparts)}
    sk = with_keypoint_landmarks(build_skeleton())
    project = fauna_nb.Project(fauna_nb.data.race_horse(), skeleton=sk)
    before = project.camera
    fit = project.fit_keyframe_multistart(targets, frame=0, warn_px=None,
                                          starts=starting_poses(sk, gaits=["gallop"]))
    assert project.keyframe_frames() == [0]
    assert project.camera is not before and project.camera.scale == fit.camera.scale
    assert fit.mean_px < 15.0  # by-eye labels on a blurred frame: measured ~11 px
    np.testing.assert_allclose(project.pose(0).rotations, fit.pose.rotations)
    path = project.overlay([0, 3], truth={0: targets}, path=tmp_path / "o.png", ncols=2)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig = project.overlay(0)
    assert len(fig.axes) == 1
