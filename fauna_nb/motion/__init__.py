"""Motion tables, filters, gait analysis and plots (see ``docs/motion_tables.md``).

Plots are imported lazily (``fauna_nb.motion.plot_motion_curves`` loads
matplotlib only when first used).
"""

from __future__ import annotations

import importlib
import sys as _sys

from . import comparison as _comparison
from .comparison import (
    CompareResult,
    PointSeries,
    bland_altman,
    compare,
    plot_bland_altman,
    point_series,
    umeyama,
)
from .filters import (
    ResidualAnalysis,
    butterworth,
    fill_gaps,
    find_valid_runs,
    median,
    residual_analysis,
    savgol,
    winter_cutoff_correction,
)
from .gait import (
    QUADRUPED_LIMBS,
    classify_gait,
    compute_footfall_sequence,
    compute_limb_phases,
    compute_range_of_motion,
    compute_stride_table,
    detect_hoof_events,
    detect_zeni_events,
    normalize_cycles,
)
from .table import (
    AXIS_COMPONENTS,
    COLUMN_LEVELS,
    TABLE_SCHEMA,
    angles_from_dataframe,
    append_provenance,
    compute_landmark_positions,
    motion_from_dataframe,
    motion_to_dataframe,
    signal_columns,
    to_long,
)

_PLOTS = (
    "plot_angle_angle",
    "plot_cycles",
    "plot_footfall_diagram",
    "plot_motion_curves",
    "plot_residual_analysis",
)

__all__ = [
    "AXIS_COMPONENTS",
    "COLUMN_LEVELS",
    "QUADRUPED_LIMBS",
    "TABLE_SCHEMA",
    "CompareResult",
    "PointSeries",
    "ResidualAnalysis",
    "angles_from_dataframe",
    "bland_altman",
    "compare",
    "append_provenance",
    "butterworth",
    "classify_gait",
    "compute_footfall_sequence",
    "compute_landmark_positions",
    "compute_limb_phases",
    "compute_range_of_motion",
    "compute_stride_table",
    "detect_hoof_events",
    "detect_zeni_events",
    "fill_gaps",
    "find_valid_runs",
    "median",
    "motion_from_dataframe",
    "motion_to_dataframe",
    "normalize_cycles",
    "plot_bland_altman",
    "point_series",
    "residual_analysis",
    "savgol",
    "signal_columns",
    "to_long",
    "umeyama",
    "winter_cutoff_correction",
    *_PLOTS,
]


# imports written before the rename (``from fauna_nb.motion.compare import point_series``)
_sys.modules.setdefault(__name__ + ".compare", _comparison)


def __getattr__(name: str):
    if name in _PLOTS:
        return getattr(importlib.import_module(".plots", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
