"""The frame canvas's piece in the page: the wheel only when active, frames streamed while playing.

ipycanvas cancels every wheel event over a canvas (so the page cannot scroll
while the pointer is over it) and draws every frame it is sent, in order, on
the page's main thread. A :class:`CanvasFront` is a tiny anywidget (an ES
module that runs in the page, no build step) tied to one canvas element by a
CSS class. In the page it

* takes each wheel event over that canvas first (capture phase). When the
  canvas is active (pressed, and the pointer has not left it since) or Ctrl /
  Cmd is held, it cancels the page's scroll and sends ``{"event": "wheel",
  "dy", "x", "y"}`` (pointer in canvas pixels) to Python, which zooms;
  otherwise it keeps the event from ipycanvas, and the page scrolls;
* plays the frames sent while playing (:meth:`CanvasFront.send_frame`: the
  JPEG in a binary buffer, the overlay as a short list of drawing items; a
  few frames to a message) on
  its own clock: the kernel sends frames ahead of their time (frame ``k`` of a
  run is due ``k / fps`` seconds after the run's start, plus a short lead),
  the page decodes up to ``MAX_DECODED`` of them ahead, off the main thread
  (``createImageBitmap``), and on each animation frame draws the newest one
  that is due (one ``drawImage``, the overlay on top), dropping older ones.
  When the kernel falls behind, the clock starts again from the late frame
  (frames are shown late rather than dropped in a burst). Every
  ``ack_every``-th frame asks for an acknowledgement once it is drawn or
  dropped (``{"event": "ack", "seq", "frame"}``; each message to the kernel
  costs JupyterLab a kernel status update), so the kernel keeps a bounded
  number of frames ahead. Its ``playing`` trait is linked in the page to the
  play button (``jslink``): at the pause click the page stops drawing at once
  and drops what it holds, and tells Python the frame it shows
  (``{"event": "stopped", "frame"}``) before Python hears of the click; a
  frame of an earlier run (``run``) is never drawn;
* tells Python when a page has loaded it (``{"event": "ready"}``); until then
  (no page, or a front end without anywidget) the canvas draws through
  ipycanvas as before.

The canvas element gets ``data-fauna-frame`` (the frame drawn last while
playing), which tests read.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import anywidget
import traitlets

__all__ = ["ACK_EVERY", "CanvasFront", "FRONT_ESM"]

#: the page acknowledges every ACK_EVERY-th streamed frame
ACK_EVERY = 12

FRONT_ESM = r"""
const MAX_DECODED = 4;   // frames decoded ahead (off the main thread), each a bitmap
const LEAD_MS = 120;     // a run starts this long after its first frame arrived (a buffer)

function canvases(cls) {
  return [...document.getElementsByClassName(cls)].filter((e) => e instanceof HTMLCanvasElement);
}

// the overlay items of FrameCanvas.overlay_items: points are flat [x0, y0, x1, y1, ...]
function paint(ctx, items) {
  for (const it of items || []) {
    const p = it.points;
    ctx.lineWidth = it.width || 1;
    ctx.setLineDash(it.dash || []);
    ctx.beginPath();
    if (it.op === "segments") {
      for (let i = 0; i + 3 < p.length; i += 4) {
        ctx.moveTo(p[i], p[i + 1]);
        ctx.lineTo(p[i + 2], p[i + 3]);
      }
    } else if (it.op === "lines") {
      ctx.moveTo(p[0], p[1]);
      for (let i = 2; i + 1 < p.length; i += 2) ctx.lineTo(p[i], p[i + 1]);
      if (it.closed) ctx.closePath();
    } else if (it.op === "circles") {
      for (let i = 0; i + 1 < p.length; i += 2) {
        ctx.moveTo(p[i] + it.size, p[i + 1]);
        ctx.arc(p[i], p[i + 1], it.size, 0, 2 * Math.PI);
      }
    } else if (it.op === "squares") {
      const h = it.size / 2;
      for (let i = 0; i + 1 < p.length; i += 2) ctx.rect(p[i] - h, p[i + 1] - h, it.size, it.size);
    }
    if (it.fill) {
      ctx.fillStyle = it.color;
      ctx.fill();
    } else {
      ctx.strokeStyle = it.color;
      ctx.stroke();
    }
  }
  ctx.setLineDash([]);
}

export default {
  initialize({ model }) {
    const cls = model.get("target");
    const mine = (t) => t instanceof HTMLCanvasElement && t.classList.contains(cls);
    let active = false;
    let drawnFrame = null;
    let run = -1;       // the run (one play click) being shown; older runs' frames are dropped
    let queue = [];     // {msg, buffer, bmp, state: 0 new, 1 decoding, 2 decoded, 3 failed}
    let t0 = null;      // page time at which frame k = 0 of the run is due
    let tick = null;    // the pending animation frame
    let targets = [];
    const onDown = (e) => { if (mine(e.target)) active = true; };
    const onOut = (e) => { if (mine(e.target)) active = false; };
    const onWheel = (e) => {
      if (!mine(e.target)) return;
      e.stopImmediatePropagation();  // ipycanvas would cancel it: the page could not scroll
      if (!(active || e.ctrlKey || e.metaKey)) return;  // the page scrolls
      e.preventDefault();
      const c = e.target;
      const r = c.getBoundingClientRect();
      const unit = e.deltaMode === 1 ? 40 : e.deltaMode === 2 ? 800 : 1;  // lines, pages: px
      model.send({
        event: "wheel", dx: e.deltaX * unit, dy: e.deltaY * unit,
        x: ((e.clientX - r.left) * c.width) / r.width,
        y: ((e.clientY - r.top) * c.height) / r.height,
      });
    };
    // a frame consumed (drawn or dropped): the kernel may send another
    const ack = (msg) => {
      if (msg.ack) model.send({ event: "ack", seq: msg.seq, frame: drawnFrame });
    };
    const release = (job) => {
      job.dropped = true;
      if (job.bmp) job.bmp.close();
      job.bmp = null;
      ack(job.msg);
    };
    const reset = () => {
      for (const job of queue) { job.dropped = true; if (job.bmp) job.bmp.close(); }
      queue = [];
      t0 = null;
      if (tick !== null) cancelAnimationFrame(tick);
      tick = null;
    };
    // off the main thread, to RGBA (WebCodecs' ImageDecoder gives YUV frames, which a
    // software-rendered page converts on its main thread at each drawImage: slower)
    const decodeOne = (buffer) => createImageBitmap(new Blob([buffer], { type: "image/jpeg" }));
    const decodeAhead = () => {
      for (let i = 0; i < Math.min(queue.length, MAX_DECODED); i++) {
        const job = queue[i];
        if (job.state !== 0) continue;
        job.state = 1;
        decodeOne(job.buffer).then((bmp) => {
          if (job.dropped) { bmp.close(); return; }
          job.bmp = bmp;
          job.buffer = null;
          job.state = 2;
          schedule();
        }, (err) => {
          job.state = 3;
          console.warn("fauna_nb: a frame could not be decoded", err);
          schedule();
        });
      }
    };
    const due = (job) => t0 + (job.msg.k * 1000) / job.msg.fps;
    const draw = (job) => {
      if (!targets.length || !targets[0].isConnected) targets = canvases(cls);
      for (const c of targets) {
        const ctx = c.getContext("2d");
        ctx.drawImage(job.bmp, 0, 0, c.width, c.height);
        paint(ctx, job.msg.items);
        c.dataset.faunaFrame = String(job.msg.frame);
      }
      drawnFrame = job.msg.frame;
    };
    // every animation frame: draw the newest decoded frame that is due, drop older ones
    const step = (now) => {
      tick = null;
      if (!model.get("playing")) { reset(); return; }
      let pick = -1;
      for (let i = 0; i < queue.length && due(queue[i]) <= now; i++) {
        if (queue[i].state >= 2) pick = i;
      }
      if (pick >= 0) {
        const done = queue.splice(0, pick + 1);
        const job = done[pick];
        if (job.state === 2) draw(job);
        const late = now - due(job);
        // the kernel fell behind: start the clock again from here (frames are shown
        // late, not dropped in a burst)
        if (late > 1500 / job.msg.fps) t0 += late;
        for (const j of done) release(j);
      }
      decodeAhead();
      schedule();
    };
    const schedule = () => {
      if (tick === null && queue.length) tick = requestAnimationFrame(step);
    };
    const onMsg = (msg, buffers) => {
      if (msg && msg.event === "frames") {  // a batch: one message, several frames
        msg.frames.forEach((m, i) => onMsg({ event: "frame", ...m }, [buffers[i]]));
        return;
      }
      if (!msg || msg.event !== "frame") return;
      // after the pause click (linked in the page), or a frame of an earlier run: dropped
      if (!model.get("playing") || msg.run < run) {
        ack(msg);
        return;
      }
      if (msg.run > run) { reset(); run = msg.run; }
      if (t0 === null) t0 = performance.now() + LEAD_MS - (msg.k * 1000) / msg.fps;
      queue.push({ msg, buffer: buffers[0], bmp: null, state: 0 });
      decodeAhead();
      schedule();
    };
    // the pause click (linked in the page): Python hears which frame the page shows
    // before it hears of the click itself
    const onPlaying = () => {
      if (!model.get("playing")) {
        const left = queue;
        reset();
        for (const job of left) ack(job.msg);
        model.send({ event: "stopped", frame: drawnFrame });
      } else drawnFrame = null;
    };
    model.on("change:playing", onPlaying);
    window.addEventListener("wheel", onWheel, { capture: true, passive: false });
    window.addEventListener("mousedown", onDown, true);
    window.addEventListener("mouseout", onOut, true);
    model.on("msg:custom", onMsg);
    model.send({ event: "ready" });
    return () => {
      reset();
      window.removeEventListener("wheel", onWheel, { capture: true });
      window.removeEventListener("mousedown", onDown, true);
      window.removeEventListener("mouseout", onOut, true);
      model.off("msg:custom", onMsg);
      model.off("change:playing", onPlaying);
    };
  },
  render({ el }) {
    el.style.display = "none";
  },
};
"""


class CanvasFront(anywidget.AnyWidget):
    """The page-side helper of one frame canvas (see the module docstring).

    Parameters
    ----------
    target : str
        CSS class of the canvas element it serves (unique per canvas).
    on_wheel : callable, optional
        ``on_wheel(dy, x, y)``: a wheel step the page let through (``dy`` in
        pixels, ~100 per notch of a mouse wheel, ``< 0`` away from the user;
        ``x, y`` the pointer in canvas pixels).

    Attributes
    ----------
    ready : bool
        A page has loaded the front (frames can be streamed to it).
    sent, acked : int
        Sequence number of the last frame sent and of the last one the page
        acknowledged (received, drawn or dropped).
    drawn_frame : int or None
        The frame the page showed when its ``playing`` went off (the pause
        click); None before that.
    shown_frame : int or None
        The frame the page showed at its last acknowledgement.
    on_shown : callable or None
        ``on_shown(frame)`` at each acknowledgement that names a drawn frame.
    ack_every : int
        Every ``ack_every``-th frame asks for an acknowledgement.
    stream : bool
        Stream frames to the page while playing (True); False draws them
        through ipycanvas as before (for comparison).
    """

    _esm = FRONT_ESM
    #: the canvas on its own compositing layer: a new frame does not repaint the page around it
    _css = ".fauna-frame-canvas { will-change: transform; }"
    target = traitlets.Unicode("").tag(sync=True)
    playing = traitlets.Bool(False).tag(sync=True)

    def __init__(self, target: str, *,
                 on_wheel: Callable[[float, float, float], None] | None = None):
        if not isinstance(target, str) or not target:
            raise ValueError(f"target must be a non-empty CSS class name, got {target!r}")
        super().__init__(target=target)
        self.on_wheel = on_wheel
        self.ready = False
        self.sent = 0
        self.acked = 0
        self.drawn_frame: int | None = None
        self.shown_frame: int | None = None
        self.on_shown: Callable[[int], None] | None = None
        self.run = 0
        self.fps = 24.0
        self._k = 0
        self._pending: list = []
        self.stream = True
        self.ack_every = ACK_EVERY
        self._lock = threading.Lock()
        self.on_msg(self._on_front_msg)

    @property
    def streaming(self) -> bool:
        """Frames go through the front: a page has loaded it and ``stream`` is on."""
        return self.ready and self.stream

    @property
    def lag(self) -> int:
        """Frames sent and not yet acknowledged by the page (0 before a page is ready)."""
        return max(0, self.sent - self.acked) if self.ready else 0

    def start_run(self, fps: float) -> int:
        """A new run (a play click): its frames are timed from its first one, at ``fps``.

        Frames of earlier runs still on their way are not drawn. Returns the run number.
        """
        if not (fps > 0):
            raise ValueError(f"fps must be positive, got {fps!r}")
        with self._lock:
            self.run += 1
            self.fps = float(fps)
            self._k = 0
            self._pending = []
            self.acked = self.sent  # what an earlier run left in flight is dropped
            return self.run

    def send_frame(self, frame: int, jpeg: bytes, items: list[dict] | None = None, *,
                   batch: int = 1) -> int:
        """Send a frame (JPEG bytes, drawn over the whole canvas) and its overlay items.

        It is the run's next frame (``k``), due ``k / fps`` after the run's first
        one. Every ``ack_every``-th frame asks the page for an acknowledgement.
        With ``batch > 1`` frames are kept until ``batch`` of them go in one
        message (each message costs the page more than the frame it carries);
        :meth:`flush` sends what is kept. Returns the frame's sequence number.
        """
        with self._lock:
            self.sent += 1
            seq, k = self.sent, self._k
            self._k += 1
            self._pending.append(({"seq": seq, "frame": int(frame), "items": items or [],
                                   "ack": seq % self.ack_every == 0, "run": self.run, "k": k,
                                   "fps": self.fps}, jpeg))
            full = len(self._pending) >= batch
        if full:
            self.flush()
        return seq

    def flush(self) -> None:
        """Send the frames kept by :meth:`send_frame` (one message: one frame as
        ``{"event": "frame", ...}``, more as ``{"event": "frames", "frames": [...]}``)."""
        with self._lock:
            pending, self._pending = self._pending, []
        if len(pending) == 1:
            meta, jpeg = pending[0]
            self.send({"event": "frame", **meta}, buffers=[jpeg])
        elif pending:
            self.send({"event": "frames", "frames": [m for m, _ in pending]},
                      buffers=[j for _, j in pending])

    def _on_front_msg(self, _widget, content, _buffers) -> None:
        event = content.get("event") if isinstance(content, dict) else None
        if event == "ready":
            with self._lock:
                self.ready = True
                self.acked = self.sent  # a new page: nothing of the former one is in flight
        elif event == "ack":
            with self._lock:
                self.acked = max(self.acked, int(content.get("seq", 0)))
            frame = content.get("frame")
            if frame is not None:
                self.shown_frame = int(frame)
                if self.on_shown is not None:
                    self.on_shown(self.shown_frame)
        elif event == "stopped":
            frame = content.get("frame")
            self.drawn_frame = None if frame is None else int(frame)
        elif event == "wheel" and self.on_wheel is not None:
            self.on_wheel(float(content.get("dy", 0.0)), float(content.get("x", 0.0)),
                          float(content.get("y", 0.0)))
