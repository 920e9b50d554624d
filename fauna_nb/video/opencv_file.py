"""Video files decoded with OpenCV (``backend="opencv"``), with cache-aware forward decoding.

The default backend is PyAV (:mod:`fauna_nb.video.pyav_file`), which indexes every
frame's presentation time and is frame-exact where OpenCV's frame seek is not
(B-frames, edit lists, variable frame rate). This backend is kept for what OpenCV
does well: it needs no package beyond OpenCV, decodes into reused buffers (no
allocation per frame), and decodes with FFmpeg's frame threads.

Random seeking in long-GOP codecs such as H.264 is expensive: OpenCV's FFmpeg
backend seeks to a key frame before the target and decodes forward, which costs
50-250 ms per seek on a typical machine. :class:`FileVideo` therefore

* serves frames from an LRU cache (:class:`~fauna_nb.video.cache.FrameCache`);
* decodes forward from the decoder's current position whenever that is
  cheaper than a seek (the costs of a seek and of a decoded frame are measured
  as the video is used);
* when the caller moves backward, seeks once to a point up to ``chunk`` frames
  before the requested one and decodes that whole run into the cache, so the
  next backward steps are cache hits;
* checks the container's frame count when opening and, if the container
  claims frames that cannot be decoded (a truncated download, a misreported
  header), finds the real end and reports that length.
"""

from __future__ import annotations

import sys
import threading
import time

import cv2
import numpy as np

from fauna_nb.video.base import check_fps
from fauna_nb.video.file import FileVideo, check_file

__all__ = ["OpenCVVideo"]

#: Run of frames probed one by one at the end of a binary search for the real end.
_END_SCAN = 32
#: Evicted frame buffers kept for reuse as decode targets.
_SPARES = 4


class OpenCVVideo(FileVideo):
    """Frames of a video file (mp4, mov, avi, mkv, webm, gif, ...) read with OpenCV.

    ``FileVideo(path, backend="opencv")`` or ``open_video(path, backend="opencv")``
    make one. Frame ``i`` is what OpenCV's seek returns for ``CAP_PROP_POS_FRAMES = i``,
    which is not exact on every codec; prefer the default PyAV backend.

    Parameters
    ----------
    path, fps, cache_mb
        As for :class:`~fauna_nb.video.pyav_file.PyAVVideo`: the file, a frame
        rate to report instead of the container's, and the frame cache's
        budget in MiB (``0`` disables it and the backward read-ahead).
    max_chunk : int, default 64
        Largest run of frames decoded into the cache when stepping backward.
        The run actually used is about ``2 * seek cost / frame cost`` frames, and
        never more than half of what the cache can hold.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If OpenCV cannot open the file, it has no decodable frame, or it does
        not state a frame rate and ``fps`` is not given.

    Attributes
    ----------
    reported_frames : int
        The frame count the container claims (may differ from ``len(self)``).
    """

    backend = "opencv"

    def __init__(self, path, *, fps: float | None = None, cache_mb: float = 256,
                 max_chunk: int = 64, backend: str | None = None):
        super().__init__(cache_mb=cache_mb)
        self._closed = True  # until the decoder is open
        self._cap = None
        path, max_chunk = check_file(path, max_chunk)
        self._path = path
        self._max_chunk = int(max_chunk)
        self._lock = threading.RLock()
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            cap.release()
            raise ValueError(
                f"cannot read {str(path)!r} as a video: OpenCV (FFmpeg backend) could not open "
                "it; the file is corrupt, truncated before its index, or not a video"
            )
        self._cap = cap
        self._closed = False
        self._pos: int | None = 0  # index of the frame the next grab() returns
        self._last_miss: int | None = None
        self._spares: list[np.ndarray] = []  # evicted frames nobody holds, to decode into
        self._scratch: np.ndarray | None = None  # BGR buffer the decoder writes into
        self._seek_cost = 0.05  # seconds, refined as seeks happen
        self._grab_cost = 0.002  # seconds per decoded frame, refined as frames are decoded

        first = self._decode_one()
        if first is None:
            self.close()
            raise ValueError(f"video {str(path)!r} has zero readable frames")
        self._height, self._width = first.shape[:2]
        if fps is None:
            fps = cap.get(cv2.CAP_PROP_FPS)
            if not np.isfinite(fps) or not 0 < fps < 10_000:
                self.close()
                raise ValueError(
                    f"video {str(path)!r} does not state a usable frame rate (got {fps!r}); "
                    "pass fps=..."
                )
        self._fps = check_fps(fps)
        reported = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        self.reported_frames = int(round(reported)) if np.isfinite(reported) else 0
        self._put(0, first)
        self._n = self._probe_length(self.reported_frames)
        self._rewind()

    # -- decoder primitives (call with the lock held) -----------------------
    def _seek(self, index: int) -> None:
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        self._pos = index

    def _grab(self) -> bool:
        ok = self._cap.grab()
        if ok and self._pos is not None:
            self._pos += 1
        elif not ok:
            self._pos = None
        return ok

    def _recycle(self, arrays: list[np.ndarray]) -> None:
        """Keep evicted frames that nobody else references, to decode the next ones into.

        Writing into memory that is already mapped avoids the page faults of a
        fresh 1-6 MB allocation per frame, which otherwise cost about a third of
        the decode time when reading sequentially through a full cache.
        """
        shape = (getattr(self, "_height", None), getattr(self, "_width", None), 3)
        with self._lock:
            while arrays:
                arr = arrays.pop()
                # 2 references: ``arr`` here and getrefcount's argument -- no caller holds it
                if (sys.getrefcount(arr) == 2 and arr.shape == shape and arr.base is None
                        and len(self._spares) < _SPARES):
                    self._spares.append(arr)

    def _put(self, index: int, frame: np.ndarray) -> None:
        """Cache a frame decoded ahead of the one asked for."""
        frame.setflags(write=False)
        self._recycle(self._cache.put(index, frame))

    def _retrieve(self) -> np.ndarray:
        # the decoder converts into one reused (cache-hot) BGR buffer; the RGB swap
        # then writes the frame's own array, a recycled one when there is one
        ok, bgr = self._cap.retrieve(self._scratch)
        if not ok or bgr is None:
            raise ValueError(f"OpenCV could not convert a decoded frame of {str(self._path)!r}")
        if bgr.ndim == 2:
            return cv2.cvtColor(bgr, cv2.COLOR_GRAY2RGB)
        if getattr(self, "_height", None) is not None and bgr.shape[:2] != (
                self._height, self._width):
            raise ValueError(
                f"{str(self._path)!r} changes frame size mid-stream (from "
                f"{self._width}x{self._height} to {bgr.shape[1]}x{bgr.shape[0]}); not supported"
            )
        if bgr.shape[2] == 4:
            return cv2.cvtColor(bgr, cv2.COLOR_BGRA2RGB)
        self._scratch = bgr
        if self._spares:
            spare = self._spares.pop()
            spare.setflags(write=True)
            return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB, dst=spare)
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def _decode_one(self) -> np.ndarray | None:
        t0 = time.perf_counter()
        if not self._grab():
            return None
        frame = self._retrieve()
        self._note_grab(time.perf_counter() - t0, 1)
        return frame

    def _note_grab(self, seconds: float, count: int) -> None:
        if count > 0:
            self._grab_cost = 0.8 * self._grab_cost + 0.2 * (seconds / count)

    def _note_seek(self, seconds: float) -> None:
        self._seek_cost = 0.7 * self._seek_cost + 0.3 * max(seconds, self._grab_cost)

    def _landed(self, index: int) -> bool:
        """After a seek to ``index`` and one grab: did the decoder really return ``index``?

        Past the real end of a truncated file, OpenCV's seek "succeeds" but
        returns the last decodable frame; its position then gives it away.
        """
        return int(round(self._cap.get(cv2.CAP_PROP_POS_FRAMES))) == index + 1

    def _readable(self, index: int) -> bool:
        t0 = time.perf_counter()
        self._seek(index)
        ok = self._grab() and self._landed(index)
        self._note_seek(time.perf_counter() - t0)
        return ok

    def _count_to_end(self) -> int:
        """Grab until decoding fails; return how many grabs succeeded."""
        count = 0
        while self._grab():
            count += 1
        return count

    def _probe_length(self, reported: int) -> int:
        """The number of frames that really decode (checks the container's claim)."""
        with self._lock:
            if reported <= 1:  # unknown: count by decoding the whole file
                return 1 + self._count_to_end()
            if self._readable(reported - 1):
                return reported + self._count_to_end()
            lo, hi = 0, reported - 1  # lo decodes, hi does not
            while hi - lo > _END_SCAN:
                mid = (lo + hi) // 2
                if self._readable(mid):
                    lo = mid
                else:
                    hi = mid
            self._seek(lo)
            return lo + self._count_to_end()

    def _rewind(self) -> None:
        """Reopen the decoder at frame 0 (cheaper than a seek, and exact)."""
        cap = cv2.VideoCapture(str(self._path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            raise ValueError(f"cannot reopen {str(self._path)!r}; was it moved or deleted?")
        self._cap.release()
        self._cap = cap
        self._pos = 0

    # -- reading --------------------------------------------------------------
    def _chunk(self) -> int:
        frame_bytes = self._width * self._height * 3
        room = self._cache.max_bytes // max(frame_bytes, 1) // 2
        ideal = int(round(2.0 * self._seek_cost / max(self._grab_cost, 1e-6)))
        return max(1, min(self._max_chunk, room, max(4, ideal)))

    def _decode_missed(self, index: int, chunk: int, backward: bool) -> np.ndarray:
        """Decode frame ``index`` (not cached), keeping up to ``chunk`` frames before it."""
        pos = self._pos
        ahead = None if pos is None else index - pos
        if ahead is not None and 0 <= ahead and ahead * self._grab_cost < self._seek_cost:
            start = pos  # decoding forward is cheaper than seeking
        else:
            start = max(0, index - chunk + 1) if backward else index
            if pos is not None and start <= pos <= index:
                start = pos
            else:
                t0 = time.perf_counter()
                self._seek(start)
                if self._grab() and self._landed(start):
                    self._note_seek(time.perf_counter() - t0)
                    if start == index:
                        return self._retrieve()
                    self._put(start, self._retrieve())
                    start += 1
                else:  # the seek missed: trust only decoding forward from the start
                    self._rewind()
                    start = 0
        keep_from = max(start, index - chunk + 1)
        t0 = time.perf_counter()
        for j in range(start, index + 1):
            if not self._grab():
                return self._hit_end(j, index)
            if j >= keep_from and j < index and j not in self._cache:
                self._put(j, self._retrieve())
        frame = self._retrieve()
        self._note_grab(time.perf_counter() - t0, index + 1 - start)
        return frame

    def _hit_end(self, first_bad: int, index: int) -> np.ndarray:
        """Decoding forward failed at ``first_bad <= index``: the real end; shorten and raise."""
        self._pos = None
        self._n = min(self._n, first_bad)
        raise IndexError(
            f"frame {index} cannot be decoded from {str(self._path)!r}: the container "
            f"reports {self.reported_frames} frames but only {self._n} are readable"
        )

    def _release(self) -> None:
        if self._cap is not None:
            with self._lock:
                self._cap.release()
                self._cap = None
