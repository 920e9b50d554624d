"""Cameras' save protocol (fauna_nb.capture.camera): to_state / from_state and the old to_dict."""

from __future__ import annotations

import json

import pytest

from fauna_nb.capture import Camera, OrthographicCamera, PerspectiveCamera, camera_from_dict

CAMERAS = [OrthographicCamera(330.0, 100.0, 600.0), PerspectiveCamera(900.0, 41.5, 29.0, 6.0)]


@pytest.mark.parametrize("camera", CAMERAS, ids=lambda c: c.kind)
def test_state_round_trip(camera):
    meta, arrays = camera.to_state()
    assert arrays == {} and meta["version"] == 1 and meta["kind"] == camera.kind
    back = Camera.from_state(json.loads(json.dumps(meta)), {})
    assert back == camera and type(back) is type(camera)
    assert type(camera).from_state(meta) == camera
    # the older form (no version) still reads, both ways
    assert camera_from_dict(camera.to_dict()) == camera == Camera.from_state(camera.to_dict())


def test_state_errors():
    ortho, persp = (c.to_state()[0] for c in CAMERAS)
    with pytest.raises(ValueError, match="kind 'orthographic', got 'perspective'"):
        OrthographicCamera.from_state(persp)
    with pytest.raises(ValueError, match="kind in"):
        Camera.from_state({"kind": "fisheye", "focal": 1.0})
    with pytest.raises(ValueError, match="orthographic camera parameters"):
        Camera.from_state({**ortho, "scale": "wide"})
    with pytest.raises(ValueError, match="orthographic camera parameters"):
        Camera.from_state({**ortho, "zoom": 2.0})
