"""The overlay: stick figure lines of a posed horse and a contact sheet written to PNG."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.capture.overlay import contact_sheet, draw_overlay, skeleton_lines
from fauna_nb.model import Pose
from fauna_nb.model.presets import horse

CAM = OrthographicCamera(100.0, 160.0, 200.0)


def test_skeleton_lines_project_every_drawn_segment():
    sk = horse()
    lines, sides, names = skeleton_lines(sk, Pose.rest(sk), CAM)
    assert lines.shape == (len(names), 2, 2)
    assert "nose" not in names and "RF_carpus" in names
    i = names.index("RF_carpus")
    assert sides[i] == "R" and sides[names.index("LH_hock")] == "L"
    assert sides[names.index("T10")] is None
    # the carpus segment (the cannon) hangs straight down at rest: x constant, y grows
    a, b = lines[i]
    assert a[0] == pytest.approx(b[0], abs=1e-6) and b[1] > a[1]


def test_contact_sheet_writes_a_png_and_reports_residuals(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sk = horse()
    img = np.full((240, 320, 3), 200, np.uint8)
    pose = Pose.rest(sk)
    fig, ax = plt.subplots()
    from fauna_nb.model.geometry import landmark_positions

    w = landmark_positions(sk, pose, ["withers"])["withers"]
    withers = CAM.project(np.asarray(w)[None])[0]
    out = draw_overlay(ax, img, skeleton=sk, pose=pose, camera=CAM,
                       contours={"c": np.array([[10.0, 10.0], [50.0, 20.0], [np.nan, np.nan]])},
                       truth={"withers": withers + [0.0, 7.0]})
    plt.close(fig)
    assert out["residuals"]["withers"] == pytest.approx(7.0, abs=1e-6)
    p = contact_sheet([img, img, img], skeleton=sk, poses=[pose, None, pose], camera=CAM,
                      titles=["a", "b", "c"], ncols=2, path=tmp_path / "sheet.png",
                      suptitle="test")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="one entry per image"):
        contact_sheet([img, img], poses=[pose])
    # one skeleton per panel (each fit's own): the second panel's model is drawn from its own
    from fauna_nb.capture.subject_fit import with_landmark_offsets

    moved = with_landmark_offsets(sk, {"withers": [0.0, 0.0, 0.02]})
    fig = contact_sheet([img, img], skeleton=[sk, moved], poses=[pose, pose], camera=CAM,
                        truth=[{"withers": withers}] * 2)
    plt.close(fig)
    with pytest.raises(ValueError, match="skeleton must have one entry"):
        contact_sheet([img, img], skeleton=[sk], poses=[pose, pose], camera=CAM)
    with pytest.raises(ValueError, match="at least one"):
        contact_sheet([])
