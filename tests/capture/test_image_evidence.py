"""Image evidence: silhouettes of a rendered horse compared with the model that made them."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.capture.image_evidence import (
    OutsideTerm,
    image_residual,
    image_silhouette,
    model_silhouette,
    silhouette_scores,
)
from fauna_nb.capture.render import render_frames
from fauna_nb.model import Motion, Pose
from fauna_nb.model.presets import horse

CAM = OrthographicCamera(120.0, 180.0, 230.0)
SIZE = (360, 260)


@pytest.fixture(scope="module")
def scene():
    sk = horse()
    pose = Pose.rest(sk)
    frame, _, _ = render_frames(sk, pose, CAM, size=SIZE, shading=False,
                                colours=np.full((sk.n_segments, 3), 0.15))
    return sk, pose, frame[0]


def test_rendered_horse_matches_its_own_silhouette(scene):
    sk, pose, img = scene
    mine = model_silhouette(sk, pose, CAM, SIZE)
    seen = image_silhouette(img)
    s = silhouette_scores(mine, seen)
    assert s["iou"] > 0.97 and s["outside"] < 0.02 and s["chamfer_px"] < 1.0


def test_a_shifted_model_scores_worse_and_the_outside_term_sees_it(scene):
    sk, pose, img = scene
    moved = Pose(pose.rotations.copy(), pose.root_translation + [0.25, 0.0, 0.0])
    s = silhouette_scores(model_silhouette(sk, moved, CAM, SIZE), image_silhouette(img))
    assert s["iou"] < 0.8 and s["chamfer_px"] > 3.0
    term = OutsideTerm.from_image(sk, img)
    inside = term.residuals(sk, pose, CAM)
    bent = pose.rotations.copy()
    bent[sk.index("RF_shoulder"), 0] = 0.8  # the fore leg swung forward, out of the image
    out = term.residuals(sk, Pose(bent, pose.root_translation), CAM)
    assert np.percentile(inside, 90) < 1.0
    assert out.max() > 10.0


def test_image_residual_per_frame(scene):
    sk, pose, img = scene
    m = Motion(np.stack([pose.rotations] * 2), np.stack([pose.root_translation,
                                                         pose.root_translation + [0.3, 0, 0]]),
               30.0)
    r = image_residual(sk, m, CAM, [img, img])
    assert r["frames"].tolist() == [0, 1]
    assert r["iou"][0] > r["iou"][1] and r["chamfer_px"][0] < r["chamfer_px"][1]
    with pytest.raises(ValueError, match="uint8"):
        image_silhouette(np.zeros((4, 4), float))
    with pytest.raises(ValueError, match="one shape"):
        silhouette_scores(np.zeros((3, 3), bool), np.zeros((4, 4), bool))
