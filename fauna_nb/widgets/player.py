"""Playback at the video's frame rate, not bound to a Play widget's interval.

A :class:`Player` steps a frame callback from a kernel thread at ``fps``
frames per second (each frame is due at ``t0 + k / fps``; a late frame is not
skipped, the next one is then due sooner), so the kernel's shell stays free
for the pause click. The next frame is prepared (decoded and JPEG-encoded)
while the player waits for its time. With a ``lag`` callback (frames sent but
not yet acknowledged by the browser), at most ``max_in_flight`` frames are on
their way, so a slow page never builds a backlog and a pause stops the
picture within a frame. With ``pace=False`` the player does not wait for each
frame's time (a page that plays the frames on its own clock times them): it
sends as fast as ``lag`` allows, and at the clip's end it waits for the page to
show what it holds. :meth:`pause` stops it before the next frame and waits
for the thread.

The player imports no widget library: the studio gives it the callbacks.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

__all__ = ["Player"]


class Player:
    """Steps frames at a fixed rate in a background thread.

    Parameters
    ----------
    n_frames : int
        Frames of the clip.
    fps : float
        Frames per second (> 0).
    show : callable
        ``show(frame)`` draws a frame (called from the player thread).
    on_stop : callable, optional
        ``on_stop(frame)`` after playback ends (at a pause or the clip's end).
    loop : bool
        Start again at frame 0 after the last frame.
    prepare : callable, optional
        ``prepare(frame)`` is called for the next frame before waiting for its
        time (to encode it ahead); ``show`` follows at the frame's time.
    lag : callable, optional
        ``lag()`` -> frames shown but not yet acknowledged by the page.
    max_in_flight : int
        Wait (up to ``stall_s``) while ``lag()`` exceeds this.
    pace : bool
        Wait for each frame's time (True); False: only for ``lag``.
    flush : callable, optional
        ``flush()`` before the player waits for the page (frames shown in
        batches go out) and after the last frame.

    Attributes
    ----------
    shown : int
        Frames shown by the last run.
    elapsed : float
        Seconds of the last run.
    """

    def __init__(
        self,
        n_frames: int,
        fps: float,
        show: Callable[[int], None],
        *,
        on_stop: Callable[[int], None] | None = None,
        loop: bool = False,
        prepare: Callable[[int], None] | None = None,
        lag: Callable[[], int] | None = None,
        max_in_flight: int = 1,
        stall_s: float = 0.5,
        pace: bool = True,
        flush: Callable[[], None] | None = None,
    ):
        if int(n_frames) < 1:
            raise ValueError(f"n_frames must be >= 1, got {n_frames!r}")
        if not (fps > 0):
            raise ValueError(f"fps must be positive, got {fps!r}")
        self.n_frames = int(n_frames)
        self.fps = float(fps)
        self.show = show
        self.on_stop = on_stop
        self.loop = bool(loop)
        self.prepare = prepare
        self.lag = lag
        self.max_in_flight = int(max_in_flight)
        self.stall_s = float(stall_s)
        self.pace = bool(pace)
        self.flush = flush
        self.frame = 0
        self.waited = 0.0  # seconds the last run waited for the page
        self.shown = 0
        self.elapsed = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    @property
    def playing(self) -> bool:
        """The player thread is running."""
        return self._thread is not None and self._thread.is_alive()

    def play(self, start: int) -> None:
        """Play from frame ``start`` (the frame after it is the first one shown)."""
        with self._lock:
            if self.playing:
                return
            self._stop.clear()
            self.frame = int(start)
            self._thread = threading.Thread(target=self._run, name="fauna-player", daemon=True)
            self._thread.start()

    def pause(self, timeout: float = 2.0) -> int:
        """Stop before the next frame; wait for the thread. Returns the last frame shown."""
        self._stop.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)
        return self.frame

    def _run(self) -> None:
        period = 1.0 / self.fps
        t0 = time.perf_counter()
        k = 0
        frame = self.frame
        self.waited = 0.0
        try:
            while not self._stop.is_set():
                nxt = frame + 1
                if nxt >= self.n_frames:
                    if not self.loop:
                        if self.flush is not None:
                            self.flush()
                        if not self.pace and self.lag is not None:
                            # the page still holds frames ahead: let it show them
                            self._stop.wait(min(2.0, (self.lag() + 2) / self.fps + 0.2))
                        break
                    nxt = 0
                if self.prepare is not None:
                    self.prepare(nxt)
                if self.lag is not None:
                    if self.flush is not None and self.lag() > self.max_in_flight:
                        self.flush()
                    t_wait = time.perf_counter()
                    # a page that stopped answering gets one frame per stall_s
                    while self.lag() > self.max_in_flight and not self._stop.is_set():
                        if time.perf_counter() - t_wait > self.stall_s:
                            break
                        time.sleep(0.002)
                    waited = time.perf_counter() - t_wait
                    self.waited += waited
                    if waited > period:  # the page was slow: keep time from here on
                        t0 += waited - period
                due = t0 + (k + 1) * period
                wait = due - time.perf_counter()
                if self.pace and wait > 0 and self._stop.wait(wait):
                    break
                if self._stop.is_set():
                    break
                self.show(nxt)
                frame = self.frame = nxt
                k += 1
        finally:
            self.shown = k
            self.elapsed = time.perf_counter() - t0
            if self.on_stop is not None:
                self.on_stop(self.frame)
