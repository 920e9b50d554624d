"""Notebook widgets: frame canvas (ipycanvas), 3D skeleton view (pythreejs), timeline, studio.

Widgets view a :class:`fauna_nb.Project` and call its methods; the studio's own
state (playback, drag, canvas focus, messages) lives in a :class:`StudioSession`
(``widgets/session.py``, importable without widget libraries). See docs/studio.md.
"""

from .frame_canvas import FrameCanvas
from .player import Player
from .session import StudioSession
from .skeleton_view import SkeletonView
from .studio import Studio
from .timeline import Timeline, marks_svg
from .viewport import Viewport

__all__ = [
    "FrameCanvas",
    "Player",
    "SkeletonView",
    "Studio",
    "StudioSession",
    "Timeline",
    "Viewport",
    "marks_svg",
]
