"""Ground truth for both pull methods: known motion -> 2D tracks -> pull -> 3D errors.

Recipe (:func:`fauna_nb.capture.groundtruth.ground_truth_pull`): joints and
points at 1/3 and 2/3 of every bone are projected into 2D tracks, anchored in
frame 0 with the true pose to their own segment; the initial motion
interpolates the true pose at key frames every 10 frames (slerp per joint,
spline for the root); every other frame is pulled. The issue's thresholds:
mean 3D joint error <= 3 % of body height with exact 2D input, <= 5 % with
1 px Gaussian noise, and a 2D residual <= 1 px with exact input.
"""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture.groundtruth import ground_truth_pull

HUMAN_ANGLES = ("LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot",
                "LeftArm", "LeftForeArm", "RightArm", "RightForeArm")
HORSE_ANGLES = tuple(
    [f"{leg}_{j}" for leg in ("LF", "RF") for j in ("shoulder", "elbow", "carpus", "fetlock")]
    + [f"{leg}_{j}" for leg in ("LH", "RH") for j in ("hip", "stifle", "hock", "fetlock")]
)


#: subject -> (fixture, segments whose angles are scored, segment count of its model)
SUBJECTS = {
    "human": ("cmu_walk_side", HUMAN_ANGLES, 38),
    "horse": ("horse_walk_side", HORSE_ANGLES, 83),
}


@pytest.mark.parametrize("method", ["torque", "lsq"])
@pytest.mark.parametrize("subject", sorted(SUBJECTS))
def test_exact(request, subject, method):
    fixture, angles, n_segments = SUBJECTS[subject]
    skeleton, truth, camera = request.getfixturevalue(fixture)
    assert skeleton.n_segments == n_segments
    r = ground_truth_pull(skeleton, truth, camera, method=method, angle_segments=angles)
    assert r.residual_px <= 1.0
    assert r.joint_error_pct <= 3.0
    assert r.angle_rms_deg < 1.0
    # the pull must improve on its initialisation
    assert r.joint_error_pct < r.init_joint_error_pct
    assert r.angle_rms_deg < 0.25 * r.init_angle_rms_deg


@pytest.mark.parametrize("method", ["torque", "lsq"])
@pytest.mark.parametrize("subject", sorted(SUBJECTS))
def test_noisy(request, subject, method):
    fixture, angles, _ = SUBJECTS[subject]
    skeleton, truth, camera = request.getfixturevalue(fixture)
    seed = {"human": 1, "horse": 2}[subject]
    r = ground_truth_pull(skeleton, truth, camera, method=method, noise_px=1.0,
                          angle_segments=angles, seed=seed)
    assert r.joint_error_pct <= 5.0
    assert r.residual_px < 2.5
    assert r.angle_rms_deg < r.init_angle_rms_deg


def test_pulled_frames_exclude_anchor_frame(horse_walk_side):
    skeleton, truth, camera = horse_walk_side
    short = truth.slice(0, 12)
    r = ground_truth_pull(skeleton, short, camera, method="torque", key_every=6)
    assert 0 not in r.result.frames
    assert sorted(r.result.frames.tolist()) == list(range(1, 12))
    np.testing.assert_array_equal(r.result.motion.rotations[0], short.rotations[0])
