"""The :class:`VideoSource` interface shared by every kind of frame source."""

from __future__ import annotations

import abc
import operator
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from fauna_nb.video.cache import CacheInfo, FrameCache, bytes_from_mb

__all__ = ["VideoSource", "check_fps", "check_frame_index"]


def check_frame_index(index, n_frames: int, *, negative: bool = True,
                      slices: bool = False) -> int:
    """The one frame-index check of the package: ``index`` as an int in ``0..n_frames-1``.

    Parameters
    ----------
    index : int
        Frame index (any integer type; not a bool).
    n_frames : int
        Number of frames.
    negative : bool
        Accept ``-n_frames..-1``, counted from the end (sequence indexing: videos,
        processed videos). Frames of the work (a Project's, a track's) pass False.
    slices : bool
        Only for the error message: the caller also takes slices.

    Raises
    ------
    TypeError
        ``index`` is not an integer.
    IndexError
        ``index`` is out of range; the message names the valid range.
    """
    kinds = "an int or a slice" if slices else "an int"
    if isinstance(index, (bool, np.bool_)):
        raise TypeError(f"frame index must be {kinds}, got {type(index).__name__}")
    try:
        i = operator.index(index)
    except TypeError:
        raise TypeError(f"frame index must be {kinds}, got {type(index).__name__}") from None
    lo = -n_frames if negative else 0
    if not lo <= i < n_frames:
        valid = f"0..{n_frames - 1}" + (f", or -{n_frames}..-1 from the end" if negative else "")
        raise IndexError(
            f"frame index {i} is out of range for a video of {n_frames} frames (valid: {valid})"
        )
    return i + n_frames if i < 0 else i


def check_fps(fps, *, what: str = "fps") -> float:
    """Validate a frame rate in frames per second and return it as a float."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)):
        raise TypeError(f"{what} must be a number of frames per second, got {type(fps).__name__}")
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"{what} must be a finite number > 0, got {fps!r}")
    return fps


class VideoSource(abc.ABC):
    """A sequence of RGB frames with a frame rate.

    Frames are ``(height, width, 3)`` ``uint8`` arrays in RGB order. Pixel
    ``frame[y, x]`` covers the square from ``(x, y)`` to ``(x + 1, y + 1)``;
    x grows to the right and y downwards from the top-left corner.

    Indexing accepts ints (negative counts from the end) and slices (a slice
    returns a stacked ``(k, height, width, 3)`` copy). Returned frames are
    **read-only** because the same array may be held by the frame cache; use
    ``frame.copy()`` to draw on one.

    Subclasses implement :meth:`_read` (decode frame ``i``) and set
    ``_n``, ``_fps``, ``_width``, ``_height`` and ``_path``.
    """

    _n: int
    _fps: float
    _width: int
    _height: int
    _path: Path | None

    def __init__(self, *, cache_mb: float = 256):
        self._cache = FrameCache(bytes_from_mb(cache_mb))
        self._closed = False

    # -- to be provided by subclasses ------------------------------------
    @abc.abstractmethod
    def _read(self, index: int) -> np.ndarray:
        """Decode frame ``index`` (``0 <= index < len(self)``) as RGB uint8."""

    def _release(self) -> None:  # noqa: B027 - optional hook
        """Free decoder resources (called once by :meth:`close`)."""

    def _recycle(self, arrays: list[np.ndarray]) -> None:  # noqa: B027 - optional hook
        """Frames that left the cache; a subclass may reuse their memory."""

    # -- properties --------------------------------------------------------
    @property
    def fps(self) -> float:
        """Frame rate in frames per second."""
        return self._fps

    @property
    def width(self) -> int:
        """Frame width in pixels."""
        return self._width

    @property
    def height(self) -> int:
        """Frame height in pixels."""
        return self._height

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """``(n_frames, height, width, 3)``."""
        return (len(self), self._height, self._width, 3)

    @property
    def dtype(self) -> np.dtype:
        """Always ``uint8``."""
        return np.dtype(np.uint8)

    @property
    def path(self) -> Path | None:
        """The file or folder read from, or None for in-memory frames."""
        return self._path

    @property
    def duration(self) -> float:
        """Length in seconds, ``len(self) / fps``."""
        return len(self) / self._fps

    @property
    def timestamps(self) -> np.ndarray:
        """Time of every frame in seconds from the first, float64 ``(n,)``: ``i / fps``.

        Video files with a variable frame rate override this with their
        container's time stamps; motion tables should take their times from here.
        """
        return np.arange(len(self)) / self._fps

    @property
    def times(self) -> np.ndarray:
        """Same as :attr:`timestamps`."""
        return self.timestamps

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed

    @property
    def cache(self) -> FrameCache:
        """The LRU frame cache (see :class:`FrameCache`)."""
        return self._cache

    def cache_info(self) -> CacheInfo:
        """Hit/miss counters and memory use of the frame cache."""
        return self._cache.info()

    def __len__(self) -> int:
        return self._n

    # -- access ------------------------------------------------------------
    def _check_index(self, index) -> int:
        return check_frame_index(index, len(self), slices=True)

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{type(self).__name__} is closed")

    def __getitem__(self, index):
        self._check_open()
        if isinstance(index, slice):
            indices = range(*index.indices(len(self)))
            out = np.empty((len(indices), self._height, self._width, 3), np.uint8)
            for k, i in enumerate(indices):
                out[k] = self._get(i)
            return out
        return self._get(self._check_index(index))

    def _get(self, i: int) -> np.ndarray:
        frame = self._cache.get(i)
        if frame is None:
            frame = self._read(i)
            frame.setflags(write=False)
            self._recycle(self._cache.put(i, frame))
        return frame

    def __iter__(self) -> Iterator[np.ndarray]:
        self._check_open()
        i = 0
        while i < len(self):  # len may shrink if the real end is found early
            yield self._get(i)
            i += 1

    def read_all(self) -> np.ndarray:
        """Every frame as one ``(n_frames, height, width, 3)`` uint8 array (a copy).

        This holds the whole clip in memory; prefer indexing or iteration.
        """
        self._check_open()
        out = np.empty(self.shape, np.uint8)
        count = 0
        for frame in self:
            out[count] = frame
            count += 1
        return out[:count]

    def distinct_frames(self, threshold: float = 10.0, **kwargs):
        """Group repeated frames (see :func:`fauna_nb.video.distinct.distinct_frames`)."""
        from fauna_nb.video.distinct import distinct_frames

        return distinct_frames(self, threshold, **kwargs)

    def time(self, index: int) -> float:
        """Time of frame ``index`` in seconds from the start, ``index / fps``."""
        return self._check_index(index) / self._fps

    # -- lifetime ----------------------------------------------------------
    def close(self) -> None:
        """Release the decoder and drop cached frames. Safe to call twice."""
        if not self._closed:
            self._closed = True
            self._release()
            self._cache.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - never raise from a finaliser
            pass

    def __repr__(self) -> str:
        where = f" {self._path.name!r}" if self._path is not None else ""
        state = ", closed" if self._closed else ""
        return (
            f"<{type(self).__name__}{where}: {len(self)} frames, {self._width}x{self._height}, "
            f"{self._fps:g} fps{state}>"
        )
