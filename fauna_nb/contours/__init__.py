"""Active contours: data, edits, propagation, forces, relaxation and tracking.

See ``docs/contours.md`` for the conventions and a worked example.
"""

from .contour import Contour
from .forces import (
    ForceField,
    Forces,
    RestShape,
    angle_force,
    edge_force,
    gravity_force,
    hue_force,
    length_force,
    prepare_field,
    rest_shape,
    sample_hue,
)
from .keyframes import BetweenKeysResult, track_between_keys
from .keypoints import KEYPOINT_FLOW, KeypointResult, KeypointTrack, track_keypoints
from .propagate import (
    FAST_FLOW,
    TRACKER_FLOW,
    copy_frame,
    extrapolate,
    extrapolate_points,
    interpolate,
    predict_optical_flow,
    predict_optical_flow_many,
    to_grey_uint8,
)
from .quality import (
    FrameQuality,
    TrackingQualityWarning,
    needs_attention,
    next_attention_frame,
)
from .relax import RelaxResult, relax, relax_many
from .silhouette import SilhouetteEdges, foreground_mask
from .track import ContourTrack, FrameStatus
from .tracker import Tracker, TrackResult, track

__all__ = [
    "BetweenKeysResult",
    "FAST_FLOW",
    "FrameQuality",
    "KEYPOINT_FLOW",
    "KeypointResult",
    "KeypointTrack",
    "SilhouetteEdges",
    "TrackingQualityWarning",
    "foreground_mask",
    "needs_attention",
    "next_attention_frame",
    "track_between_keys",
    "track_keypoints",
    "Contour",
    "ContourTrack",
    "ForceField",
    "Forces",
    "FrameStatus",
    "RelaxResult",
    "RestShape",
    "TRACKER_FLOW",
    "TrackResult",
    "Tracker",
    "angle_force",
    "copy_frame",
    "edge_force",
    "extrapolate",
    "extrapolate_points",
    "gravity_force",
    "hue_force",
    "interpolate",
    "length_force",
    "predict_optical_flow",
    "predict_optical_flow_many",
    "prepare_field",
    "relax",
    "relax_many",
    "rest_shape",
    "sample_hue",
    "to_grey_uint8",
    "track",
]
