"""`open_video`: one entry point for every kind of frame source."""

from __future__ import annotations

import glob
import os
from pathlib import Path

import cv2
import numpy as np

from fauna_nb.video.array import DEFAULT_FPS, ArrayVideo
from fauna_nb.video.base import VideoSource
from fauna_nb.video.file import FileVideo
from fauna_nb.video.sequence import IMAGE_SUFFIXES, ImageSequence

__all__ = ["open_video"]


def _gif_fallback(path: Path, fps, cache_mb) -> VideoSource:
    """Read an animated GIF whole with ``cv2.imreadanimation`` (when FFmpeg cannot)."""
    if not hasattr(cv2, "imreadanimation"):
        raise ValueError(f"cannot read GIF {str(path)!r}: this OpenCV build has no GIF reader")
    ok, anim = cv2.imreadanimation(str(path))
    if not ok or len(anim.frames) == 0:
        raise ValueError(f"GIF {str(path)!r} is corrupt or has zero frames")
    frames = np.stack([cv2.cvtColor(f, cv2.COLOR_BGR2RGB if f.shape[2] == 3
                                    else cv2.COLOR_BGRA2RGB) for f in anim.frames])
    if fps is None:
        durations = np.asarray(anim.durations, float)
        durations = durations[durations > 0]
        fps = 1000.0 / float(np.median(durations)) if durations.size else DEFAULT_FPS
    video = ArrayVideo(frames, fps=fps, cache_mb=cache_mb)
    video._path = path
    return video


def open_video(source, *, fps: float | None = None, cache_mb: float = 256,
               **options) -> VideoSource:
    """Open frames from a video file, image sequence, animated GIF or array.

    Parameters
    ----------
    source : str, os.PathLike, sequence of paths, numpy.ndarray or VideoSource
        * a video file (mp4, mov, avi, mkv, webm, ... anything FFmpeg decodes),
          read frame-exactly with PyAV, or an animated GIF;
        * a folder of images, a glob pattern (``"shots/*.png"``), a single
          image, or a list of image files -- see :class:`ImageSequence`;
        * an ``(n_frames, height, width, 3)`` (or ``(n, h, w)`` grey) uint8
          array -- see :class:`ArrayVideo`;
        * an already open :class:`VideoSource`, returned unchanged.
    fps : float, optional
        Frame rate in frames per second. Default: the container's rate for
        video files and GIFs, and 25 for image sequences and arrays.
    cache_mb : float, default 256
        Memory budget of the LRU cache of decoded frames, in MiB.
    **options
        Passed to the source class. For video files: ``backend`` (``"pyav"``,
        the default, or ``"opencv"``), ``max_chunk``, and for PyAV ``index``
        (``"auto"`` or ``"decode"``); see :class:`FileVideo`.

    Returns
    -------
    VideoSource
        ``len(v)`` frames; ``v[i]`` is frame ``i`` as read-only RGB uint8
        ``(height, width, 3)``; ``v.fps``, ``v.width``, ``v.height``,
        ``v.shape == (n_frames, height, width, 3)``.

    Raises
    ------
    FileNotFoundError
        If a path, folder or pattern matches nothing.
    ValueError
        If a file cannot be decoded, has zero frames, or an array has the
        wrong shape.
    TypeError
        If ``source`` is none of the kinds above.

    Examples
    --------
    >>> import fauna_nb
    >>> with fauna_nb.open_video(fauna_nb.data.race_horse_path()) as video:
    ...     frame = video[10]          # (540, 960, 3) uint8
    """
    if isinstance(source, VideoSource):
        if fps is not None or options:
            raise ValueError("an open VideoSource is returned as it is; do not pass fps or options")
        return source
    if isinstance(source, np.ndarray):
        return ArrayVideo(source, fps=fps, cache_mb=cache_mb, **options)
    if isinstance(source, (list, tuple)):
        if not all(isinstance(p, (str, os.PathLike)) for p in source):
            raise TypeError(
                "a list source must hold image file paths; stack in-memory frames into one "
                "(n_frames, height, width, 3) uint8 array instead"
            )
        return ImageSequence(list(source), fps=fps, cache_mb=cache_mb, **options)
    if isinstance(source, (str, os.PathLike)):
        text = os.fspath(source)
        if not isinstance(text, str):
            text = os.fsdecode(text)
        path = Path(text).expanduser()
        if path.is_dir() or (not path.exists() and glob.has_magic(text)):
            return ImageSequence(text, fps=fps, cache_mb=cache_mb, **options)
        if not path.exists():
            raise FileNotFoundError(f"no such video file, folder or pattern: {text!r}")
        if path.suffix.lower() in IMAGE_SUFFIXES:
            return ImageSequence(path, fps=fps, cache_mb=cache_mb, **options)
        try:
            return FileVideo(path, fps=fps, cache_mb=cache_mb, **options)
        except ValueError:
            if path.suffix.lower() == ".gif":
                return _gif_fallback(path, fps, cache_mb)
            raise
    raise TypeError(
        "source must be a path to a video, a folder, a glob pattern, a list of image paths, "
        f"an (n, h, w, 3) uint8 array or a VideoSource; got {type(source).__name__}"
    )
