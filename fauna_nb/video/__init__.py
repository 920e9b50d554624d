"""Frame sources: video files, image sequences, GIFs and arrays, with an LRU frame cache.

Use :func:`open_video`; it picks the right :class:`VideoSource` for its argument.
Video files are decoded by PyAV (default, frame-exact) or OpenCV (``backend="opencv"``).
"""

from fauna_nb.video.array import DEFAULT_FPS, ArrayVideo
from fauna_nb.video.base import VideoSource
from fauna_nb.video.cache import CacheInfo, FrameCache
from fauna_nb.video.dispatch import open_video
from fauna_nb.video.file import BACKENDS, DEFAULT_BACKEND, FileVideo
from fauna_nb.video.opencv_file import OpenCVVideo
from fauna_nb.video.sequence import IMAGE_SUFFIXES, ImageSequence, natural_key

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "DEFAULT_FPS",
    "IMAGE_SUFFIXES",
    "ArrayVideo",
    "CacheInfo",
    "FileVideo",
    "FrameCache",
    "ImageSequence",
    "OpenCVVideo",
    "VideoSource",
    "natural_key",
    "open_video",
]
