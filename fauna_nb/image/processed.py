"""A pipeline applied lazily to a video, with a cache of processed frames."""

from __future__ import annotations

import operator

import numpy as np

from fauna_nb.video import DEFAULT_FPS, FrameCache, VideoSource, open_video
from fauna_nb.video.base import check_frame_index
from fauna_nb.video.cache import CacheInfo, bytes_from_mb

__all__ = ["ProcessedVideo", "as_video", "check_frame_index", "frame_indices"]


class _FrameSequence:
    """Adapter giving any ``len()``/``[i]`` sequence of image arrays the frame-source API."""

    def __init__(self, frames):
        self._frames = frames
        self.fps = float(getattr(frames, "fps", DEFAULT_FPS))
        if len(frames) == 0:
            raise ValueError("expected at least one frame, got an empty sequence")

    def __len__(self) -> int:
        return len(self._frames)

    def __getitem__(self, index) -> np.ndarray:
        frame = self._frames[check_frame_index(index, len(self))]
        if not isinstance(frame, np.ndarray):
            raise TypeError(f"frames must be numpy arrays, got {type(frame).__name__}")
        return frame

    def __repr__(self) -> str:
        return f"<{len(self)} frames of {type(self._frames).__name__}>"


def as_video(video):
    """Frames to process: a VideoSource as it is, anything else as a frame sequence.

    Accepts a :class:`~fauna_nb.video.VideoSource`, an ``(n, h, w, 3)`` / ``(n, h, w)``
    uint8 array (wrapped by :func:`~fauna_nb.video.open_video`), or any object with
    ``len()`` and ``[i]`` returning image arrays (e.g. float32 grey frames).
    Paths are refused: open (and close) them with ``open_video`` yourself.
    """
    if isinstance(video, VideoSource):
        return video
    if isinstance(video, np.ndarray) and video.dtype == np.uint8 and (
            video.ndim == 3 or (video.ndim == 4 and video.shape[3] == 3)):
        return open_video(video)
    if isinstance(video, (str, bytes)) or not (
            hasattr(video, "__len__") and hasattr(video, "__getitem__")):
        raise TypeError(
            "expected a VideoSource (see fauna_nb.open_video), an (n, h, w, 3) uint8 array or "
            f"a sequence of frames, got {type(video).__name__}"
        )
    return _FrameSequence(video)


def frame_indices(n_frames: int, frames) -> list[int]:
    """Indices for a preview: ``k`` evenly spread frames, or explicit indices (checked)."""
    if isinstance(frames, (int, np.integer)) and not isinstance(frames, bool):
        if frames < 1:
            raise ValueError(f"frames must be >= 1, got {frames}")
        return sorted({int(round(x)) for x in np.linspace(0, n_frames - 1, min(frames, n_frames))})
    try:
        indices = [operator.index(i) for i in frames]
    except TypeError:
        raise TypeError(f"frames must be an int or a sequence of ints, got {frames!r}") from None
    if not indices:
        raise ValueError("frames must name at least one frame")
    return [check_frame_index(i, n_frames) for i in indices]


class ProcessedVideo:
    """Frames of a video passed through a pipeline on demand, cached by memory budget.

    Parameters
    ----------
    video : VideoSource, numpy.ndarray or sequence of frames
        The source frames (see :func:`as_video`).
    pipeline : Pipeline
        The operations.
    cache_mb : float, default 128
        Budget of the processed-frame LRU cache in MiB.

    Notes
    -----
    ``pv[i]`` equals ``pipeline.apply(video[i])`` and is read-only (it may be
    shared through the cache). Iterating reads the video sequentially.
    """

    def __init__(self, video, pipeline, *, cache_mb: float = 128):
        from fauna_nb.image.pipeline import Pipeline

        if not isinstance(pipeline, Pipeline):
            raise TypeError(f"pipeline must be a Pipeline, got {type(pipeline).__name__}")
        self._video = as_video(video)
        self._pipeline = pipeline
        self._cache = FrameCache(bytes_from_mb(cache_mb))
        first = self._video[0]
        self._frame_shape, self._dtype = pipeline.output_spec(first.shape, first.dtype)

    @property
    def video(self):
        """The source frames."""
        return self._video

    @property
    def pipeline(self):
        """The pipeline applied."""
        return self._pipeline

    @property
    def fps(self) -> float:
        """Frame rate of the source, frames per second."""
        return self._video.fps

    @property
    def shape(self) -> tuple[int, ...]:
        """``(n_frames, *output_shape)``, e.g. ``(n, h, w)`` for edge maps."""
        return (len(self._video), *self._frame_shape)

    @property
    def dtype(self) -> np.dtype:
        """Output dtype of the pipeline."""
        return self._dtype

    def __len__(self) -> int:
        return len(self._video)

    def cache_info(self) -> CacheInfo:
        """Counters of the processed-frame cache."""
        return self._cache.info()

    def _get(self, i: int) -> np.ndarray:
        result = self._cache.get(i)
        if result is None:
            result = self._pipeline.apply(self._video[i])
            result.setflags(write=False)
            self._cache.put(i, result)
        return result

    def __getitem__(self, index):
        if isinstance(index, slice):
            indices = range(*index.indices(len(self)))
            out = np.empty((len(indices), *self._frame_shape), self._dtype)
            for k, i in enumerate(indices):
                out[k] = self._get(i)
            return out
        return self._get(check_frame_index(index, len(self)))

    def __iter__(self):
        i = 0
        while i < len(self):
            yield self._get(i)
            i += 1

    def __repr__(self) -> str:
        return f"<ProcessedVideo of {self._video!r} through {self._pipeline!r}>"
