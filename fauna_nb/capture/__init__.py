"""Capture: cameras, key frames, anchoring, pulling the model to contours, occlusion,
camera motion.

The main entry points are :func:`anchor_tracks` (attach contour vertices to
segments in an anchor frame), :func:`interpolate_keyframes` (initial motion)
and :func:`pull` (fit the model to the contours in every other frame; the
frame-to-frame driver lives in :mod:`.pull_driver`, so that no module has the
name of a function here; ``fauna_nb.capture.pull`` from before the rename
still imports, as an alias of that module).
"""

import sys as _sys

from . import pull_driver as _pull_driver
from .anchors import WORLD, Anchors, anchor_points, anchor_tracks, candidate_mask
from .camera import Camera, OrthographicCamera, PerspectiveCamera, camera_from_dict
from .camera_motion import (
    invert_similarity,
    remove_camera_motion,
    similarity_from_points,
    world_motion_from_frames,
    world_motion_from_tracks,
)
from .fit import FitTarget, fit_camera, fit_pose, target_residuals
from .keyframes import KeyFrames, interpolate_keyframes
from .keypoint_pull import KeypointPull, pull_keypoints
from .occlusion import hidden_anchors, volume_arrays
from .pull_driver import PullResult, prepare_problem, pull
from .pull_settings import ADJUST_FLAGS, PullSettings, resolve_settings, segment_chains
from .render import render_frames, segment_colours, visibility, write_video
from .synthetic import GAITS, LIMBS, SyntheticGait, hoof_positions, horse_gait, horse_walk

# imports written before the rename (``from fauna_nb.capture.pull import PullResult``)
_sys.modules.setdefault(__name__ + ".pull", _pull_driver)

__all__ = [
    "ADJUST_FLAGS",
    "FitTarget",
    "GAITS",
    "LIMBS",
    "SyntheticGait",
    "fit_camera",
    "fit_pose",
    "hoof_positions",
    "horse_gait",
    "horse_walk",
    "render_frames",
    "segment_colours",
    "target_residuals",
    "visibility",
    "write_video",
    "WORLD",
    "Anchors",
    "Camera",
    "KeyFrames",
    "KeypointPull",
    "pull_keypoints",
    "OrthographicCamera",
    "PerspectiveCamera",
    "PullResult",
    "PullSettings",
    "anchor_points",
    "anchor_tracks",
    "camera_from_dict",
    "candidate_mask",
    "hidden_anchors",
    "interpolate_keyframes",
    "invert_similarity",
    "prepare_problem",
    "pull",
    "remove_camera_motion",
    "resolve_settings",
    "segment_chains",
    "similarity_from_points",
    "volume_arrays",
    "world_motion_from_frames",
    "world_motion_from_tracks",
]
