"""Active contours: data, edits, propagation, forces, relaxation and tracking.

See ``docs/contours.md`` for the conventions and a worked example. The
function :func:`track` (from :mod:`.tracker`) is not shadowed by a module:
``ContourTrack`` lives in :mod:`.contour_track` and the relaxation in
:mod:`.relaxation`; the module paths from before the rename
(``fauna_nb.contours.track``, ``fauna_nb.contours.relax``) still import, as
aliases.
"""

import sys as _sys

from . import contour_track as _contour_track
from . import relaxation as _relaxation
from .contour import Contour
from .contour_track import ContourTrack, FrameStatus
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
from .relaxation import RelaxResult, relax, relax_many
from .silhouette import SilhouetteEdges, foreground_mask
from .tracker import Tracker, TrackResult, track

# imports written before the rename (``from fauna_nb.contours.track import ContourTrack``)
_sys.modules.setdefault(__name__ + ".track", _contour_track)
_sys.modules.setdefault(__name__ + ".relax", _relaxation)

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
