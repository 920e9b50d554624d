"""Clickable motion curves: the cost of following the current frame.

While the studio plays, the curves' frame marker moves every frame. With the bqplot
figure (``fauna_nb.widgets.curves.MotionCurves``) a move is one trait change that the
browser draws (SVG); the message it sends is measured here through a recording comm.
Baseline in the same run: what a matplotlib figure (ipympl's way) must do per frame,
move a line, redraw with Agg and encode the PNG the front end displays.

Run: ``python benchmarks/bench_curves.py``
"""

from __future__ import annotations

import io
import json

import numpy as np
from _common import print_table, single_threaded_blas, time_call


class _RecordingComm:
    """Stands in for the kernel's comm: keeps the size of every message."""

    def __init__(self):
        self.sizes = []
        self.comm_id = "bench"
        self.kernel = object()  # ipywidgets sends only through a comm with a kernel

    def send(self, data=None, metadata=None, buffers=None):
        self.sizes.append(len(json.dumps(data, default=str)) + sum(len(b) for b in buffers or ()))

    def on_msg(self, *_):
        pass

    def close(self, *_, **__):
        pass


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fauna_nb.widgets.curves import MotionCurves

    n = 240  # 10 s at 24 fps
    t = np.arange(n) / 24.0
    curves = {f"joint {k}": 30 * np.sin(t * (1 + k)) for k in range(3)}
    c = MotionCurves()
    c.set_curves(t, curves)
    comm = _RecordingComm()
    c.cursor.comm = comm
    frames = iter(range(10**9))

    def bq_move():
        c.set_frame(next(frames) % n)

    fig, ax = plt.subplots(figsize=(6.4, 2.4), dpi=100)
    for k, y in curves.items():
        ax.plot(t, y, label=k)
    marker = ax.axvline(0.0, color="r", ls="--")

    def mpl_move():
        f = next(frames) % n
        marker.set_xdata([t[f], t[f]])
        buf = io.BytesIO()
        fig.canvas.print_png(buf)
        comm.sizes.append(buf.tell())

    with single_threaded_blas():
        comm.sizes.clear()
        t_bq = time_call(bq_move, repeat=5, number=200)
        bq_bytes = float(np.median(comm.sizes))
        comm.sizes.clear()
        t_mpl = time_call(mpl_move, repeat=5, number=20)
        mpl_bytes = float(np.median(comm.sizes))
    print_table(
        "Frame marker of the motion curves: Python time and bytes sent per frame (3 curves, "
        f"{n} samples)",
        ["method", "ms / frame", "bytes / frame", "vs baseline"],
        [
            ["bqplot MotionCurves.set_frame", f"{t_bq * 1e3:.3f}", f"{bq_bytes:.0f}",
             f"{t_mpl / t_bq:.0f}x faster"],
            ["baseline: matplotlib Agg redraw + PNG (ipympl's path)", f"{t_mpl * 1e3:.2f}",
             f"{mpl_bytes:.0f}", "1x"],
        ],
    )


if __name__ == "__main__":
    main()
