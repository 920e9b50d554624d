"""File formats: BVH, fauna_nb JSON, DeepLabCut keypoints, OpenSim TRC/MOT,
C3D marker trajectories, movement datasets, CSV/Parquet motion tables and the
project-file container."""

from .bvh import (
    CMU_SCALE,
    BVHError,
    read_bvh,
    read_bvh_skeleton,
    rebase_motion,
    world_rest_orientations,
    write_bvh,
)
from .c3d import C3DError, read_c3d
from .dlc import DLCFormatError, DLCTracks, project_to_dlc, read_dlc, write_dlc
from .json_format import (
    JSONFormatError,
    load_motion,
    load_skeleton,
    motion_from_dict,
    motion_to_dict,
    save_motion,
    save_skeleton,
    skeleton_from_dict,
    skeleton_to_dict,
)
from .keypoint_maps import keypoint_map, keypoint_points, segment_map
from .movement_interop import from_movement, points_from_movement, to_movement
from .opensim import (
    OpenSimFormatError,
    mot_columns_from_dataframe,
    read_mot,
    read_trc,
    write_mot,
    write_trc,
)
from .project_file import (
    Autosaver,
    ProjectFileError,
    ProjectFileVersionError,
    inspect_project_file,
    load_project_file,
    save_project_file,
)
from .tables import TableFormatError, read_table, write_table

__all__ = [
    "CMU_SCALE",
    "Autosaver",
    "C3DError",
    "BVHError",
    "DLCFormatError",
    "DLCTracks",
    "JSONFormatError",
    "OpenSimFormatError",
    "TableFormatError",
    "ProjectFileError",
    "ProjectFileVersionError",
    "inspect_project_file",
    "from_movement",
    "keypoint_map",
    "keypoint_points",
    "load_motion",
    "load_project_file",
    "load_skeleton",
    "mot_columns_from_dataframe",
    "motion_from_dict",
    "motion_to_dict",
    "points_from_movement",
    "project_to_dlc",
    "read_bvh",
    "read_bvh_skeleton",
    "read_c3d",
    "read_dlc",
    "read_mot",
    "read_table",
    "read_trc",
    "rebase_motion",
    "save_motion",
    "save_project_file",
    "save_skeleton",
    "segment_map",
    "skeleton_from_dict",
    "skeleton_to_dict",
    "to_movement",
    "world_rest_orientations",
    "write_bvh",
    "write_dlc",
    "write_mot",
    "write_table",
    "write_trc",
]
