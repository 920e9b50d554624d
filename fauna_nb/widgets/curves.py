"""Motion curves you can click: a bqplot figure linked to the current frame.

bqplot draws in the browser (SVG), so moving the frame marker sends one small
trait change instead of a new image: while the studio plays, the marker
follows every frame. (ipympl would re-render and send a PNG per frame:
``benchmarks/bench_curves.py`` measures a marker move at 0.1-0.3 ms of Python
and ~120 bytes with bqplot, against ~150 ms and ~41 kB for an Agg redraw and
PNG of the same figure, both in the same run.)
bqplot renders in JupyterLab, Notebook 7 and Voila from its pip package.

A click on a curve goes to that frame: every sample is also a wide, nearly
transparent scatter marker, and bqplot reports which one was clicked.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import ipywidgets as W
import numpy as np

__all__ = ["MotionCurves"]

_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]


class MotionCurves(W.VBox):
    """Curves over time with a frame marker; clicking a sample picks its frame.

    Parameters
    ----------
    on_frame : callable, optional
        Called as ``on_frame(frame)`` (an int) when the user clicks a sample.
    height : str
        CSS height of the figure.
    title : str
        Figure title.
    """

    def __init__(self, *, on_frame: Callable[[int], None] | None = None,
                 height: str = "240px", title: str = ""):
        import bqplot as bq

        self._frames = np.zeros(0, dtype=np.int64)
        self._times = np.zeros(0)
        self._hit_frames = np.zeros(0, dtype=np.int64)
        self._callbacks: list[Callable[[int], None]] = [] if on_frame is None else [on_frame]
        self.frame: int | None = None
        self.x_scale = bq.LinearScale()
        self.y_scale = bq.LinearScale()
        scales = {"x": self.x_scale, "y": self.y_scale}
        self.lines = bq.Lines(x=np.zeros(0), y=np.zeros((1, 0)), scales=scales, colors=_COLORS,
                              display_legend=True, labels=[""], stroke_width=2)
        self.hits = bq.Scatter(x=np.zeros(0), y=np.zeros(0), scales=scales, default_size=180,
                               opacities=[0.02], colors=["#000000"], stroke=None)
        self.hits.on_element_click(self._clicked)
        self.cursor = bq.Lines(x=[0.0, 0.0], y=[0.0, 1.0], scales=scales, colors=["#e41a1c"],
                               stroke_width=1.5, line_style="dashed", visible=False)
        self.x_axis = bq.Axis(scale=self.x_scale, label="time (s)", grid_lines="none")
        self.y_axis = bq.Axis(scale=self.y_scale, side="left", label="",
                              grid_lines="dashed")
        self.figure = bq.Figure(
            marks=[self.lines, self.hits, self.cursor], axes=[self.x_axis, self.y_axis],
            title=title, fig_margin={"top": 30, "bottom": 40, "left": 55, "right": 10},
            legend_location="top-right", animation_duration=0,
            layout=W.Layout(width="100%", height=height),
        )
        self.figure.add_class("fauna-curves")
        self.message = W.HTML("")
        super().__init__([self.figure, self.message], layout=W.Layout(width="100%"))

    # ------------------------------------------------------------------ data
    def set_curves(self, times, curves: Mapping[str, np.ndarray], *, frames=None,
                   unit: str = "deg") -> None:
        """Show curves over time.

        Parameters
        ----------
        times : array_like, shape (n,)
            Time of each sample, seconds.
        curves : mapping of label -> array_like (n,)
            One curve per entry (NaN leaves a gap).
        frames : array_like of int, shape (n,), optional
            Video frame of each sample (default ``0 .. n-1``).
        unit : str
            Unit shown on the y axis.
        """
        t = np.asarray(times, dtype=float).ravel()
        if frames is None:
            frames = np.arange(t.size)
        fr = np.asarray(frames).ravel()
        if fr.shape != t.shape or (fr.size and not np.issubdtype(fr.dtype, np.integer)):
            raise ValueError(f"frames must be {t.size} integers, got shape {fr.shape} {fr.dtype}")
        labels = [str(k) for k in curves]
        ys = [np.asarray(v, dtype=float).ravel() for v in curves.values()]
        bad = [lab for lab, y in zip(labels, ys, strict=True) if y.shape != t.shape]
        if bad:
            raise ValueError(f"curves {bad} do not have one value per time ({t.size})")
        self._times, self._frames = t, fr.astype(np.int64)
        if not ys or t.size == 0:
            self.lines.x, self.lines.y = np.zeros(0), np.zeros((1, 0))
            self.hits.x, self.hits.y = np.zeros(0), np.zeros(0)
            self._hit_frames = np.zeros(0, dtype=np.int64)
            self.cursor.visible = False
            self.message.value = "<i>nothing to plot yet: pull the model first</i>"
            return
        y = np.vstack(ys)
        finite = np.isfinite(y)
        lo, hi = (float(np.min(y[finite])), float(np.max(y[finite]))) if finite.any() else (0, 1)
        pad = 0.08 * (hi - lo) if hi > lo else 1.0
        self.message.value = ""
        with self.figure.hold_sync():
            # the axes fit the data: no margin beyond the samples in time
            self.x_scale.min, self.x_scale.max = float(t.min()), float(t.max() if t.size > 1
                                                                      else t.min() + 1.0)
            self.y_scale.min, self.y_scale.max = lo - pad, hi + pad
            self.lines.x = t
            self.lines.y = y
            self.lines.labels = labels
            keep = finite.ravel()
            self.hits.x = np.tile(t, len(ys))[keep]
            self.hits.y = y.ravel()[keep]
            self._hit_frames = np.tile(self._frames, len(ys))[keep]
            self.y_axis.label = unit
            self.cursor.y = [lo - pad, hi + pad]
        if self.frame is not None:
            self.set_frame(self.frame)

    def set_frame(self, frame: int) -> None:
        """Move the frame marker to ``frame`` (hidden when it has no sample)."""
        self.frame = int(frame)
        hit = np.flatnonzero(self._frames == self.frame)
        if hit.size == 0:
            self.cursor.visible = False
            return
        x = float(self._times[hit[0]])
        self.cursor.x = [x, x]
        self.cursor.visible = True

    # ------------------------------------------------------------------ clicks
    def on_frame(self, callback: Callable[[int], None], remove: bool = False) -> None:
        """Register (or remove) ``callback(frame)`` for clicks on the curves."""
        if remove:
            self._callbacks.remove(callback)
        else:
            self._callbacks.append(callback)

    def _clicked(self, _mark, event) -> None:
        data = event.get("data") or {}
        try:
            i = int(data["index"])
            frame = int(self._hit_frames[i])
        except (KeyError, TypeError, ValueError, IndexError):
            return  # a click that names no sample (bqplot sends these for the background)
        self.set_frame(frame)
        for cb in list(self._callbacks):
            cb(frame)
