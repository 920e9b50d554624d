"""Frame change to canvas redraw, kernel side: 960x540 frame with 10 contours.

Measures ``project.set_frame(f)`` with a :class:`fauna_nb.widgets.FrameCanvas`
attached (frame from the cache, view resampling, ``put_image_data``,
contours and skeleton overlay batched in ``hold_canvas`` with ndarray point
batches), stepping through frames already decoded once. The baseline in the
same run is a naive redraw of the same content: an unbatched canvas, one
drawing call per point and per edge, and the frame converted to RGBA. Target:
<= 30 ms per frame change.

Playback: where a played frame's time goes in the kernel (the former
per-tick path, every observer redrawing, against the player's encode-ahead,
one-layer path), and with ``--browser`` the frames per second counted in
headless Chromium in JupyterLab and Voila, for the player and for a Play
widget stepping the slider (the former studio's player, baseline), plus the
frames drawn after the pause click.

Run: ``python benchmarks/bench_widgets.py [--browser | --browser-only] [--lab] [--voila] [--trace]``
(``--trace``: also the page's main-thread time per streamed frame).
"""

from __future__ import annotations

import json
import os
import sys
import time

import cv2
import numpy as np
from _common import print_table, single_threaded_blas
from ipycanvas import Canvas

import fauna_nb
from fauna_nb.demo import load_annotations
from fauna_nb.widgets import FrameCanvas, Studio

N_CONTOURS, N_POINTS, N_STEPS = 10, 50, 40


def _project():
    project = fauna_nb.Project(fauna_nb.data.race_horse())
    rng = np.random.default_rng(0)
    for k in range(N_CONTOURS):
        t = np.linspace(0, 1, N_POINTS)
        pts = np.c_[200 + 500 * t, 150 + 20 * k + 10 * np.sin(6 * t + k)]
        track = project.new_contour(pts, name=f"c{k}", frame=0)
        for f in range(1, N_STEPS + 1):
            track.set_frame(f, pts + rng.normal(scale=2, size=pts.shape))
    return project


def naive_redraw(canvas: Canvas, project, frame: int) -> None:
    """Everything redrawn with one call per primitive, no batching."""
    img = project.video[frame]
    rgba = np.dstack([img, np.full(img.shape[:2], 255, np.uint8)])
    canvas.clear()
    canvas.put_image_data(rgba, 0, 0)
    start, end = project.projected_skeleton(frame)
    for s, e in zip(start, end, strict=True):
        canvas.stroke_line(s[0], s[1], e[0], e[1])
    for track in project.tracks.values():
        pts = track.points[frame]
        canvas.stroke_style = track.color
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            canvas.stroke_line(a[0], a[1], b[0], b[1])
        for p in pts:
            canvas.fill_circle(p[0], p[1], 4)


def main() -> None:
    project = _project()
    for f in range(N_STEPS + 1):  # decode once: both variants read from the cache
        project.video[f]
    fc = FrameCanvas(project, max_width=960)
    naive = Canvas(width=960, height=540)
    with single_threaded_blas():
        t_fast, t_naive = [], []
        for f in list(range(1, N_STEPS + 1)) + list(range(N_STEPS - 1, 0, -1)):
            t0 = time.perf_counter()
            project.set_frame(f)
            t_fast.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            naive_redraw(naive, project, f)
            t_naive.append(time.perf_counter() - t0)
    fast, slow = np.median(t_fast), np.median(t_naive)
    print_table(
        f"Frame change -> canvas redraw (kernel side), 960x540, {N_CONTOURS} contours x "
        f"{N_POINTS} points, median of {len(t_fast)} changes",
        ["variant", "median", "p90", "speed-up", "target", "met"],
        [
            ["FrameCanvas (batched)", f"{fast * 1e3:.2f} ms",
             f"{np.percentile(t_fast, 90) * 1e3:.2f} ms", f"{slow / fast:.1f}x", "<= 30 ms",
             "yes" if fast <= 0.030 else "NO"],
            ["naive redraw", f"{slow * 1e3:.2f} ms",
             f"{np.percentile(t_naive, 90) * 1e3:.2f} ms", "1.0x", "", ""],
        ],
    )
    assert fc.redraw_count >= len(t_fast)


# ---------------------------------------------------------------------- playback
def playback_kernel_side(n: int = 60) -> None:
    """Where a played frame's time goes in the kernel (race horse, 960x540, six contours).

    ``stepping`` is the former studio's path per Play-widget tick: every observer
    (canvas layers, 3D view, timeline, status) runs; ``playing`` is the player's
    path: the JPEG is made ahead (``encode_frame``), then one layer is drawn and
    the other views wait.
    """
    from ipycanvas.utils import binary_image

    project = fauna_nb.Project(fauna_nb.data.race_horse(), name="bench")
    ann = load_annotations()
    for name, c in ann["contours"].items():
        project.new_contour(np.asarray(c["points"]), name=name, frame=0)
    studio = Studio(project)
    frames = list(range(1, n + 1))
    for f in frames:
        project.video[f]  # decoded once: both paths read from the cache
    img = project.video[1]
    t_pil = _median_ms(lambda: binary_image(img), 20)
    t_cv = _median_ms(lambda: cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR),
                                           [cv2.IMWRITE_JPEG_QUALITY, 80]), 20)
    size = {q: len(cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR),
                                [cv2.IMWRITE_JPEG_QUALITY, q])[1]) for q in (80, 70)}
    items = json.dumps(studio.canvas.overlay_items(1, json=True))
    t_step = []
    for f in frames:
        t0 = time.perf_counter()
        project.set_frame(f)
        t_step.append(time.perf_counter() - t0)
    project.set_frame(0)
    studio.session.playing = True
    t_enc, t_show = [], []
    for f in frames:
        studio.canvas.clear_jpeg_cache()
        t0 = time.perf_counter()
        studio.canvas.encode_frame(f)
        t1 = time.perf_counter()
        project.set_frame(f)
        t_show.append(time.perf_counter() - t1)
        t_enc.append(t1 - t0)
    front = studio.canvas.front
    front.ready = True  # as if a page had loaded it: frames go to the front (no page listens)
    front.send = lambda *_a, **_k: None
    front.start_run(project.video.fps)
    t_stream = []
    for f in frames:
        t1 = time.perf_counter()
        studio.canvas.stream_frame(f, batch=4)  # what the player does for each frame
        t_stream.append(time.perf_counter() - t1)
    front.ready = False
    studio.session.playing = False
    step, enc, show, stream = (np.median(t) * 1e3 for t in (t_step, t_enc, t_show, t_stream))
    print_table(
        f"Playback, kernel side: 960x540 race horse, 6 contours, median of {n} frames",
        ["path", "per frame", "max frames/s (kernel)"],
        [
            ["stepping: every observer redraws (former studio, baseline)", f"{step:.1f} ms",
             f"{1e3 / step:.0f}"],
            ["playing: encode ahead (JPEG, OpenCV)", f"{enc:.1f} ms", ""],
            ["playing: show (one layer, others wait)", f"{show:.1f} ms",
             f"{1e3 / (enc + show):.0f}"],
            ["playing, streamed: encode (q70) + overlay items + send, 4 to a message",
             f"{stream:.1f} ms",
             f"{1e3 / (enc + stream):.0f}"],
            ["JPEG 960x540 by PIL (ipycanvas put_image_data)", f"{t_pil:.1f} ms", ""],
            ["JPEG 960x540 by OpenCV (the studio)", f"{t_cv:.1f} ms", ""],
            [f"message: JPEG q80 (stills) {size[80] / 1e3:.0f} kB, q70 (playing) "
             f"{size[70] / 1e3:.0f} kB, overlay items {len(items) / 1e3:.1f} kB", "", ""],
        ],
    )


def _median_ms(fn, n: int) -> float:
    t = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return float(np.median(t) * 1e3)


def playback_in_browser(kinds=("lab", "voila"), size=(1400, 1000)) -> None:
    """Frames per second counted in headless Chromium while playing, and frames drawn
    after the pause click, for the player and for the former Play-widget stepping
    (baseline, same page, same run)."""
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "widgets"))
    import browser_harness as bh

    why = bh.browser_available()
    if why:
        print(f"browser playback skipped: {why}")
        return
    rows = []
    for kind in kinds:
        root = Path(tempfile.mkdtemp(prefix="fauna-bench-"))
        bh.write_studio_notebook(root / "studio.ipynb", legacy_play=True)
        with (
            bh.jupyter_server(kind, root, notebook="studio.ipynb", timeout=90) as server,
            bh.chromium_page(*size, init_script=bh.FRAME_COUNTER_JS) as page,
        ):
            bh.open_and_run(page, server, "studio.ipynb")
            page.locator(".fauna-studio").last.scroll_into_view_if_needed()
            page.wait_for_timeout(2000)
            toggle = page.locator(".fauna-stream-toggle input").last
            loads = [os.getloadavg()[0]]
            for label, play, pause, stream in (
                ("Play widget stepping the slider (baseline)",
                 ".fauna-legacy-play button:nth-child(1)",
                 ".fauna-legacy-play button:nth-child(2)", False),
                ("studio player, frames drawn by ipycanvas (former, baseline)", ".fauna-play",
                 None, False),
                ("studio player, frames streamed through its front", ".fauna-play", None, True),
            ):
                if toggle.is_checked() != stream:
                    toggle.click()
                bh.wait_probe(page, lambda s: True)
                page.wait_for_timeout(1500)
                r = bh.measure_playback(page, play, pause, server=server)
                cpu = r["cpu_ms"]
                rows.append([kind, label, f"{r['fps']:.1f}", str(r["frames"]),
                             str(r["after_pause"]),
                             f"{cpu['browser']:.0f} / {cpu['server']:.0f} / {cpu['kernel']:.0f}"])
                loads.append(os.getloadavg()[0])
                page.wait_for_timeout(1000)
            rows[-1].append(f"{min(loads):.1f}-{max(loads):.1f}")
            if "--trace" in sys.argv:  # where the page's main thread spends a played frame
                _trace(page, kind)
    load = os.getloadavg()[0]
    print_table(
        f"Playback in the browser (headless Chromium {size[0]}x{size[1]}, 24 fps clip, "
        f"counted on the page; load average {load:.1f} on {os.cpu_count()} cores)",
        ["front end", "player", "frames/s", "frames in 4 s", "frames after pause",
         "CPU ms per frame: browser / server / kernel", "load (this front end)"],
        [r + [""] * (7 - len(r)) for r in rows],
    )


def _trace(page, kind: str) -> None:
    """Main-thread milliseconds per streamed frame in the page (Chrome's performance metrics)."""
    cdp = page.context.new_cdp_session(page)
    cdp.send("Performance.enable")

    def metrics():
        return {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}

    click = "() => [...document.querySelectorAll('.fauna-play')].pop().click()"
    page.evaluate(click)
    page.wait_for_timeout(1000)
    a, t0 = metrics(), page.evaluate("() => performance.now()")
    page.wait_for_timeout(3000)
    b, t1 = metrics(), page.evaluate("() => performance.now()")
    page.evaluate(click)
    n = max(1, page.evaluate(
        "([a, b]) => window.__faunaFrames.filter(t => t >= a && t < b).length", [t0, t1]))
    keys = ("TaskDuration", "ScriptDuration", "LayoutDuration", "RecalcStyleDuration")
    print(f"{kind}: page main thread per streamed frame ({n} frames): " + ", ".join(
        f"{k.replace('Duration', '')} {1e3 * (b[k] - a[k]) / n:.1f} ms" for k in keys))
    page.wait_for_timeout(1500)


if __name__ == "__main__":
    if "--browser-only" not in sys.argv:
        main()
        with single_threaded_blas():
            playback_kernel_side()
    if "--browser" in sys.argv or "--browser-only" in sys.argv:
        kinds = [k for k in ("lab", "voila") if f"--{k}" in sys.argv] or ["lab", "voila"]
        playback_in_browser(kinds)
