"""Real-browser tests: the quickstart notebook in JupyterLab, Notebook 7 and Voila.

Each test serves a copy of ``notebooks/01_quickstart.ipynb`` on 127.0.0.1,
opens it in headless Chromium (Debian's, driven by playwright), runs it, and
checks that

* no widget failed to display,
* the frame canvas and the WebGL 3D view are not blank,
* two clicks on the canvas reach the kernel: the Project gets a new contour
  with two points, which the studio's status line reports back.

The studio tests serve a notebook with the studio alone (the race-horse clip
and six contours, a probe widget showing the Python side's state, and a long
spacer below so the page can scroll) in all three front ends at 1400x1000 and
1000x800 windows, and check the layout (no sideways scrolling, the 3D view
wholly visible), the wheel (the page scrolls with the pointer beside the canvas
and over it before it is clicked; after a click on it, or with Ctrl held, it
zooms the canvas with no Python-side error) and a drag in add mode (moves the
point, adds none). The playback test plays and pauses and checks frames reach
the page and that at most one (the still picture) is drawn after the pause
click, the frame shown then being Python's current frame. Frame rates are
measured by ``benchmarks/bench_widgets.py --browser``, not asserted here.

Screenshots are saved to ``test-artifacts/browser/``.
"""

from __future__ import annotations

import contextlib
import re
import shutil
from pathlib import Path

import pytest
from browser_harness import (
    FRAME_COUNTER_JS,
    box_in_viewport,
    browser_available,
    chromium_page,
    count_frames,
    element_is_blank,
    horizontal_overflow,
    jupyter_server,
    open_and_run,
    probe_state,
    wait_probe,
    widget_errors,
    write_studio_notebook,
)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(600)]

REPO = Path(__file__).resolve().parents[2]
NOTEBOOK = "01_quickstart.ipynb"
ARTIFACTS = REPO / "test-artifacts" / "browser"
SENTINEL = "QUICKSTART DONE"

_why_not = browser_available()
if _why_not:
    pytestmark.append(pytest.mark.skip(reason=_why_not))


@pytest.fixture(scope="module")
def results_folder(tmp_path_factory):
    """One results cache for the quickstart runs of this module (fauna_nb.results_cache)."""
    return tmp_path_factory.mktemp("results-cache")


@pytest.fixture
def served(tmp_path, results_folder, monkeypatch):
    """A folder holding a copy of the quickstart notebook; its servers' kernels use one
    results cache, as on Binder, so the stride is computed by the first front end only."""
    shutil.copy(REPO / "notebooks" / NOTEBOOK, tmp_path / NOTEBOOK)
    monkeypatch.setenv("FAUNA_NB_RESULTS_CACHE", str(results_folder))
    return tmp_path


def _shot(page, name: str) -> None:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=False)


@contextlib.contextmanager
def _reported(page, server, name: str):
    """On a failure: a screenshot, the server's log and the page's console, then re-raise."""
    try:
        yield
    except Exception:
        _shot(page, f"{name}-failure")
        print(server.log())
        print("\n".join(page.console_messages[-40:]))
        raise


def _status_text(page) -> str:
    return page.locator(".fauna-status").last.inner_text()


def _check_studio(page, kind: str) -> None:
    studio = page.locator(".fauna-studio").last
    studio.scroll_into_view_if_needed()
    page.wait_for_timeout(2500)  # let WebGL draw a few frames
    assert not widget_errors(page), widget_errors(page)
    canvas = page.locator("canvas.fauna-frame-canvas").last
    canvas.scroll_into_view_if_needed()
    assert not element_is_blank(canvas), "the frame canvas is blank"
    view3d = page.locator(".fauna-skeleton-view canvas").last
    view3d.scroll_into_view_if_needed()
    page.wait_for_timeout(1000)
    assert not element_is_blank(view3d), "the 3D view is blank"
    _shot(page, f"{kind}-rendered")

    before = _status_text(page)
    n_before = int(re.search(r"(\d+) contours", before).group(1))
    page.locator(".fauna-studio button", has_text="new contour").last.click()
    page.wait_for_function(
        "() => [...document.querySelectorAll('.fauna-status')].pop().textContent"
        ".includes('(new contour)')",
        timeout=20_000,
    )
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    # away from the drawn contours (a press within 10 px of a point grabs it instead)
    for fx, fy in ((0.30, 0.40), (0.35, 0.50)):
        page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
        page.wait_for_timeout(400)
    expected = f"{n_before + 1} contours"
    page.wait_for_function(
        "(s) => [...document.querySelectorAll('.fauna-status')].pop().textContent.includes(s)",
        arg=expected,
        timeout=20_000,
    )
    after = _status_text(page)
    assert f"contour{n_before + 1}: 2 points" in after, after
    _shot(page, f"{kind}-clicked")


@pytest.mark.parametrize("kind", ["lab", "notebook"])
def test_quickstart_in_jupyter(served, kind):
    with jupyter_server(kind, served) as server, chromium_page() as page:
        with _reported(page, server, kind):
            open_and_run(page, server, NOTEBOOK, SENTINEL)
            _check_studio(page, kind)


def test_quickstart_in_voila(served):
    with (
        jupyter_server("voila", served, notebook=NOTEBOOK, timeout=90) as server,
        chromium_page() as page,
        _reported(page, server, "voila"),
    ):
        open_and_run(page, server, NOTEBOOK, SENTINEL)
        _check_studio(page, "voila")


STUDIO_NB = "studio.ipynb"
SIZES = [(1400, 1000), (1000, 800)]


@pytest.fixture
def studio_served(tmp_path):
    write_studio_notebook(tmp_path / STUDIO_NB)
    return tmp_path


def _button(page, text: str):
    return page.locator(".fauna-toolbar button", has_text=re.compile(rf"^\s*{text}\s*$")).last


def _canvas_xy(box, xy, width=960):
    """Screen position of an image pixel on the displayed canvas (960-px resolution)."""
    s = box["width"] / width
    return box["x"] + xy[0] * s, box["y"] + xy[1] * s


def _check_layout_wheel_drag(page, name: str) -> None:
    studio = page.locator(".fauna-studio").last
    studio.scroll_into_view_if_needed()
    page.wait_for_timeout(1500)
    assert not widget_errors(page), widget_errors(page)
    # layout: nothing scrolls sideways, the canvas keeps its aspect, the 3D view fits
    assert horizontal_overflow(page) == [], horizontal_overflow(page)
    canvas = page.locator("canvas.fauna-frame-canvas").last
    box = canvas.bounding_box()
    assert box["width"] / box["height"] == pytest.approx(960 / 540, rel=0.01)
    view3d = page.locator(".fauna-skeleton-view canvas").last
    view3d.scroll_into_view_if_needed()
    page.wait_for_timeout(800)
    ok, where = box_in_viewport(page, view3d)
    assert ok, f"the 3D view is not wholly visible: {where}"
    assert not element_is_blank(view3d), "the 3D view is blank"
    _shot(page, f"{name}-3d")

    # wheel with the pointer outside the canvas: the page scrolls
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    y0 = box["y"]
    # beside the canvas, on the left (the prompt column in Lab and Notebook 7, the margin
    # in Voila)
    page.mouse.move(max(2.0, box["x"] - 12), box["y"] + 0.5 * box["height"])
    page.mouse.wheel(0, 240)
    page.wait_for_timeout(600)
    assert canvas.bounding_box()["y"] < y0 - 50, "the page did not scroll"
    assert probe_state(page)["zoom"] == 1.0

    # wheel with the pointer over the canvas, not clicked since the pointer came in: the
    # page scrolls, the canvas does not zoom
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    y0 = box["y"]
    page.mouse.move(box["x"] + 0.5 * box["width"], box["y"] + 0.6 * box["height"])
    page.wait_for_timeout(200)
    page.mouse.wheel(0, 240)
    page.wait_for_timeout(800)
    assert canvas.bounding_box()["y"] < y0 - 50, "the page did not scroll over the canvas"
    state = probe_state(page)
    assert state["zoom"] == 1.0 and state["errors"] == [], state

    # wheel over the canvas after a click on it (pan mode: the click adds nothing)
    canvas.scroll_into_view_if_needed()
    _button(page, "pan").click()
    wheels = wait_probe(page, lambda s: True)["wheel"]
    box = canvas.bounding_box()
    cx, cy = box["x"] + 0.5 * box["width"], box["y"] + 0.5 * box["height"]
    page.mouse.click(cx, cy)
    page.wait_for_timeout(300)
    page.mouse.wheel(0, -120)
    state = wait_probe(page, lambda s: s["zoom"] > 1.0)
    assert state["wheel"] > wheels and state["errors"] == [], state
    page.locator(".fauna-toolbar button[title='whole frame (0)']").last.click()
    wait_probe(page, lambda s: s["zoom"] == 1.0)
    _shot(page, f"{name}-wheel")

    # Ctrl + wheel zooms without a click, and the page does not scroll
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    page.mouse.move(max(2.0, box["x"] - 12), box["y"] + 0.5 * box["height"])  # leave it
    page.mouse.move(cx, cy)
    page.wait_for_timeout(200)
    y0 = canvas.bounding_box()["y"]
    page.keyboard.down("Control")
    page.mouse.wheel(0, -120)
    page.keyboard.up("Control")
    state = wait_probe(page, lambda s: s["zoom"] > 1.0)
    assert state["errors"] == [], state
    assert abs(canvas.bounding_box()["y"] - y0) < 2, "the page scrolled under Ctrl + wheel"
    page.locator(".fauna-toolbar button[title='whole frame (0)']").last.click()
    wait_probe(page, lambda s: s["zoom"] == 1.0)

    # add mode: a drag that starts near a point moves it and adds no point
    _button(page, "add").click()
    start = wait_probe(page, lambda s: True)["p0"]["back"]
    box = canvas.bounding_box()
    x0, y0 = _canvas_xy(box, (start[0] + 3, start[1] + 2))  # 3.6 image px from the point
    dx = 30 * box["width"] / 960
    page.mouse.move(x0, y0)
    page.mouse.down()
    for k in range(1, 7):
        page.mouse.move(x0 + dx * k / 6, y0)
        page.wait_for_timeout(60)
    page.mouse.up()
    state = wait_probe(page, lambda s: abs(s["p0"]["back"][0] - start[0] - 30) < 2.5, timeout=20)
    assert state["npts"]["back"] == 10 and state["draft"] == 0, state
    assert state["p0"]["back"][1] == pytest.approx(start[1], abs=2.5), state
    assert state["errors"] == [], state
    _shot(page, f"{name}-dragged")


def _check_playback(page, name: str) -> None:
    play = page.locator(".fauna-play").last
    play.scroll_into_view_if_needed()
    page.wait_for_timeout(1000)
    f0 = probe_state(page)["frame"]
    t0 = page.evaluate("() => performance.now()")
    play.click()
    wait_probe(page, lambda s: s["frame"] >= f0 + 10, timeout=30)
    # the click at the time it is taken (a playwright click waits for checks first)
    t_pause = page.evaluate(
        "() => { const t = performance.now(); "
        "[...document.querySelectorAll('.fauna-play')].pop().click(); return t; }")
    page.wait_for_timeout(1500)
    stopped = probe_state(page)["frame"]
    t_settled = page.evaluate("() => performance.now()")
    page.wait_for_timeout(1500)
    drawn = count_frames(page, t0, t_pause)
    assert drawn >= 5, f"only {drawn} frames reached the page"
    # within one frame: at most the still picture drawn when playback stops
    after = count_frames(page, t_pause)
    assert after <= 1, f"{after} frames were drawn after the pause click"
    assert count_frames(page, t_settled) == 0, "frames kept coming after the pause"
    state = probe_state(page)
    assert state["frame"] == stopped and state["errors"] == [], state
    # the picture stays where the click stopped it: Python's frame is the one drawn last
    shown = page.locator("canvas.fauna-frame-canvas").last.get_attribute("data-fauna-frame")
    assert shown is not None and int(shown) == stopped, (shown, stopped)
    _shot(page, f"{name}-paused")


@pytest.mark.parametrize("kind", ["lab", "notebook", "voila"])
def test_studio_layout_wheel_drag_and_playback(studio_served, kind):
    """One page per front end, checked at 1400x1000 and again at 1000x800; then (Lab and
    Voila) play and pause."""
    with (
        jupyter_server(kind, studio_served, notebook=STUDIO_NB, timeout=90) as server,
        chromium_page(*SIZES[0], init_script=FRAME_COUNTER_JS) as page,
    ):
        name = f"studio-{kind}"
        try:
            open_and_run(page, server, STUDIO_NB)
            for w, h in SIZES:
                name = f"studio-{kind}-{w}x{h}"
                page.set_viewport_size({"width": w, "height": h})
                page.wait_for_timeout(1000)
                _check_layout_wheel_drag(page, name)
            if kind != "notebook":
                name = f"studio-{kind}-playback"
                _check_playback(page, name)
        except Exception:
            _shot(page, f"{name}-failure")
            print(server.log())
            print("\n".join(page.console_messages[-40:]))
            raise
