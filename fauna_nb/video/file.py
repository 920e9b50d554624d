"""`FileVideo`: a video file, decoded by PyAV (default) or OpenCV.

``FileVideo(path)`` returns a :class:`~fauna_nb.video.pyav_file.PyAVVideo`;
``FileVideo(path, backend="opencv")`` an
:class:`~fauna_nb.video.opencv_file.OpenCVVideo`. Both are ``FileVideo`` instances.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from fauna_nb.video.base import VideoSource

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "FileVideo", "check_file"]

#: Decoding back ends for video files.
BACKENDS = ("pyav", "opencv")
#: The back end used when none is named.
DEFAULT_BACKEND = "pyav"


def check_file(path, max_chunk) -> tuple[Path, int]:
    """Validate a video path and the ``max_chunk`` option; return them normalised."""
    path = Path(path).expanduser()
    if not path.exists():
        raise FileNotFoundError(f"video file not found: {str(path)!r}")
    if not path.is_file():
        raise ValueError(f"expected a video file, got a folder or special file: {str(path)!r}")
    if isinstance(max_chunk, bool) or not isinstance(max_chunk, (int, np.integer)):
        raise TypeError(f"max_chunk must be an int, got {type(max_chunk).__name__}")
    if max_chunk < 1:
        raise ValueError(f"max_chunk must be >= 1, got {max_chunk}")
    return path, int(max_chunk)


def _backend_class(backend):
    if backend is None:
        backend = DEFAULT_BACKEND
    if not isinstance(backend, str) or backend.lower() not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    backend = backend.lower()
    if backend == "pyav":
        try:
            import av  # noqa: F401
        except ImportError:
            warnings.warn("PyAV ('pip install av') is not installed: reading video with OpenCV, "
                          "whose frame seek is not exact on every codec", stacklevel=3)
            backend = "opencv"
    if backend == "pyav":
        from fauna_nb.video.pyav_file import PyAVVideo

        return PyAVVideo
    from fauna_nb.video.opencv_file import OpenCVVideo

    return OpenCVVideo


class FileVideo(VideoSource):
    """Frames of a video file (mp4, mov, m4v, avi, mkv, webm, gif, ...).

    Parameters
    ----------
    path : str or os.PathLike
        The video file.
    backend : {"pyav", "opencv"}, optional
        Decoder. Default ``"pyav"`` (frame-exact, see
        :class:`~fauna_nb.video.pyav_file.PyAVVideo`); ``"opencv"`` gives
        :class:`~fauna_nb.video.opencv_file.OpenCVVideo`.
    **options
        ``fps``, ``cache_mb``, ``max_chunk`` and back-end options (see the classes).
    """

    #: Name of the decoding back end.
    backend: str = ""
    #: the last frame index that missed the cache (a walk backwards reads ahead of it)
    _last_miss: int | None = None

    def _read(self, index: int) -> np.ndarray:
        """A cached frame, else :meth:`_decode_missed` (under the lock).

        The miss is read as part of a walk backwards (keep the frames before it)
        when the next frame is cached or the previous miss lies just ahead.
        """
        with self._lock:
            self._check_open()
            frame = self._cache.peek(index)
            if frame is not None:
                return frame
            chunk = self._chunk()
            backward = (index + 1) in self._cache or (
                self._last_miss is not None and index < self._last_miss <= index + chunk
            )
            self._last_miss = index
            return self._decode_missed(index, chunk, backward)

    def _chunk(self) -> int:
        """Frames decoded ahead of a miss (bounded by the cache)."""
        raise NotImplementedError

    def _decode_missed(self, index: int, chunk: int, backward: bool) -> np.ndarray:
        raise NotImplementedError

    def __new__(cls, *args, backend: str | None = None, **options):
        if cls is FileVideo:
            cls = _backend_class(backend)
        return super().__new__(cls)
