"""fauna_nb: 3D articulated motion of animals and people from monocular video, in Jupyter.

The top-level names are imported lazily, so ``import fauna_nb`` is cheap and
never loads the widget libraries unless a widget is asked for.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    # model
    "Skeleton": "fauna_nb.model",
    "Segment": "fauna_nb.model",
    "BoneVolume": "fauna_nb.model",
    "Pose": "fauna_nb.model",
    "Motion": "fauna_nb.model",
    "forward_kinematics": "fauna_nb.model",
    "joint_positions": "fauna_nb.model",
    "horse": "fauna_nb.model.presets",
    "human": "fauna_nb.model.presets",
    "read_bvh": "fauna_nb.io.bvh",
    "write_bvh": "fauna_nb.io.bvh",
    # video and images
    "open_video": "fauna_nb.video",
    "Pipeline": "fauna_nb.image",
    "edge_pipeline": "fauna_nb.image",
    "hue_pipeline": "fauna_nb.image",
    # contours
    "Contour": "fauna_nb.contours",
    "ContourTrack": "fauna_nb.contours",
    "FrameStatus": "fauna_nb.contours",
    "Forces": "fauna_nb.contours",
    "track": "fauna_nb.contours",
    # capture
    "OrthographicCamera": "fauna_nb.capture",
    "PerspectiveCamera": "fauna_nb.capture",
    "pull": "fauna_nb.capture",
    # motion tables
    "motion_to_dataframe": "fauna_nb.motion",
    "butterworth": "fauna_nb.motion",
    "compute_stride_table": "fauna_nb.motion",
    "detect_hoof_events": "fauna_nb.motion",
    "compare": "fauna_nb.motion",
    "read_dlc": "fauna_nb.io.dlc",
    "write_dlc": "fauna_nb.io.dlc",
    "write_trc": "fauna_nb.io.opensim",
    "write_mot": "fauna_nb.io.opensim",
    # project and widgets
    "Project": "fauna_nb.project",
    "Studio": "fauna_nb.widgets",
}

__all__ = sorted(_LAZY) + ["__version__", "data"]


def __getattr__(name: str):
    if name == "data":
        return importlib.import_module("fauna_nb.data")
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'fauna_nb' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
