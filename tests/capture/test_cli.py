"""The command line: ``fauna-nb pull`` on the CMU walk, end to end."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.cli import main


@pytest.mark.parametrize("method", ["torque", "lsq"])
def test_cli_pull_cmu_walk(tmp_path, cmu_walk_side, method, capsys):
    """Model = the true pose of frame 0 (BVH); keypoints = projected joints (DLC CSV).

    The initial motion is frame 0 copied (no key frames): every frame starts
    from its pulled neighbour.
    """
    from fauna_nb.io.bvh import CMU_SCALE, read_bvh, write_bvh
    from fauna_nb.io.dlc import read_dlc, write_dlc
    from fauna_nb.model import joint_positions

    skeleton, truth, cam = cmu_walk_side
    model = tmp_path / "model.bvh"
    write_bvh(model, skeleton, truth.slice(0, 1))
    jp = joint_positions(skeleton, truth)
    csv = tmp_path / "tracks.csv"
    write_dlc(csv, cam.project(jp), skeleton.names)
    assert read_dlc(csv).bodyparts == skeleton.names
    out = tmp_path / "out.bvh"
    code = main([
        "pull", "--model", str(model), "--keypoints", str(csv), "--anchor-frame", "0",
        "--camera", "ortho", "--scale", str(cam.scale), "--center", f"{cam.cx},{cam.cy}",
        "--method", method, "--out", str(out), "--bvh-scale", repr(CMU_SCALE),
    ])
    assert code == 0
    assert "mean residual" in capsys.readouterr().out
    sk2, m2 = read_bvh(out, scale=CMU_SCALE)
    assert m2.n_frames == truth.n_frames
    jp2 = joint_positions(sk2, m2)
    height = np.ptp(jp[0, :, 1])
    err = 100 * np.linalg.norm(jp2[1:] - jp[1:], axis=-1).mean() / height
    assert err <= 3.0
    res = np.linalg.norm(cam.project(jp2) - cam.project(jp), axis=-1).mean()
    assert res <= 1.0


def test_cli_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["pull", "--model", "m.bvh"])  # missing required options
    assert main([]) == 2


def test_cli_pull_options(tmp_path, cmu_walk_side, capsys):
    """--limits auto, --keyframes from MODEL.bvh, --iterations/--tolerance, --center=-X,Y."""
    from fauna_nb.capture import OrthographicCamera
    from fauna_nb.io.bvh import CMU_SCALE, read_bvh, write_bvh
    from fauna_nb.io.dlc import write_dlc
    from fauna_nb.model import Motion, joint_positions

    skeleton, truth, _ = cmu_walk_side
    truth = Motion(truth.rotations[:20], truth.root_translation[:20], truth.fps)
    cam = OrthographicCamera(330.0, -150.0, 600.0)  # negative centre X
    model = tmp_path / "model.bvh"
    write_bvh(model, skeleton, truth)  # every frame: --keyframes picks from them
    csv = tmp_path / "tracks.csv"
    write_dlc(csv, cam.project(joint_positions(skeleton, truth)), skeleton.names)
    out = tmp_path / "out.bvh"
    args = ["pull", "--model", str(model), "--keypoints", str(csv), "--scale", "330",
            "--center=-150,600", "--out", str(out), "--bvh-scale", repr(CMU_SCALE),
            "--limits", "auto", "--keyframes", "0,10", "--iterations", "50",
            "--tolerance", "1e-6"]
    assert main(args) == 0
    assert "pulled 18 frames" in capsys.readouterr().out  # 20 frames minus 2 key frames
    _, m2 = read_bvh(out, scale=CMU_SCALE)
    jp, jp2 = joint_positions(skeleton, truth), joint_positions(skeleton, m2)
    assert np.abs(jp2[10] - jp[10]).max() < 1e-3  # the key frame is held
    lim = tmp_path / "bad.json"
    lim.write_text('{"NoSuchJoint": null}')
    with pytest.raises(SystemExit, match="NoSuchJoint"):
        main(args[:-8] + ["--limits", str(lim)])
    with pytest.raises(SystemExit, match="keyframes 99"):
        main(args[:-6] + ["--keyframes", "99"])
