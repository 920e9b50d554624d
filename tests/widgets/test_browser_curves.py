"""Real-browser tests: clicking a motion curve picks its frame, in JupyterLab, Notebook 7
and Voila.

1. A small notebook shows a :class:`fauna_nb.widgets.curves.MotionCurves` of 24 samples
   (frames 100-123) and a label that the click callback writes; Chromium clicks the 8th
   sample's marker and the label must read ``picked: 107``, which only happens when the
   click went through bqplot's front end to the kernel and back.
2. The studio: a project with a pulled motion, the "Pull & plot" tab opened, a click on
   the 6th sample of a curve must move the project's frame to 5 (a label observing the
   project reports it).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from browser_harness import (
    browser_available,
    chromium_page,
    jupyter_server,
    open_and_run,
    widget_errors,
)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(600)]

_why_not = browser_available()
if _why_not:
    pytestmark.append(pytest.mark.skip(reason=_why_not))

SENTINEL = "CURVES READY"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "browser"
CODE = f"""
import ipywidgets as W
import numpy as np
from fauna_nb.widgets.curves import MotionCurves

picked = W.HTML("picked: none")
picked.add_class("fauna-picked")
curves = MotionCurves(on_frame=lambda f: setattr(picked, "value", f"picked: {{f}}"))
t = np.arange(24) / 24.0
curves.set_curves(t, {{"knee flexion": 30 + 40 * np.sin(6 * t)}}, frames=np.arange(100, 124))
curves.set_frame(100)
display(W.VBox([curves, picked]))
print("{SENTINEL}")
"""


STUDIO_CODE = f"""
import ipywidgets as W
import numpy as np
import fauna_nb
from fauna_nb.model import Motion

frames = np.full((12, 120, 160, 3), 170, np.uint8)
frames[:, 40:80, 50:110] = 60
project = fauna_nb.Project(fauna_nb.open_video(frames, fps=24.0))
m = project.initial_motion()
rot = m.rotations.copy()
rot[:, 5, 0] = np.linspace(0.0, 0.6, 12)
project.motion = Motion(rot, m.root_translation, m.fps)
studio = fauna_nb.Studio(project)
studio.joint.value = project.skeleton.names[5]
shown = W.HTML("frame: 0")
shown.add_class("fauna-picked")
project.observe(lambda what: setattr(shown, "value", f"frame: {{studio.view.frame}}"))
display(W.VBox([studio.widget, shown]))
print("{SENTINEL}")
"""


def _notebook(folder, code, name):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(code)]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, folder / name)


@pytest.fixture
def served(tmp_path):
    _notebook(tmp_path, STUDIO_CODE, "studio_curves.ipynb")
    _notebook(tmp_path, CODE, "curves.ipynb")
    return tmp_path


def _click_dot(page, dots, n_dots: int, index: int, expect: str) -> None:
    """Wait for ``n_dots`` dots, click dot ``index``, wait for ``expect`` in the picked label."""
    dots.nth(n_dots - 1).wait_for(timeout=60_000)
    assert not widget_errors(page), widget_errors(page)
    dots.nth(index).scroll_into_view_if_needed()
    dots.nth(index).click(force=True)
    page.wait_for_function(
        "(s) => [...document.querySelectorAll('.fauna-picked')].some("
        "e => e.textContent.includes(s))",
        arg=expect,
        timeout=20_000,
    )


def _click_and_check(page) -> None:
    dots = page.locator(".fauna-curves .dot")
    _click_dot(page, dots, 24, 7, "picked: 107")
    assert dots.count() == 24


def _run_and_check(served, kind: str, notebook: str, check) -> None:
    opts = {"notebook": notebook, "timeout": 90} if kind == "voila" else {}
    with jupyter_server(kind, served, **opts) as server, chromium_page() as page:
        try:
            open_and_run(page, server, notebook, sentinel=SENTINEL)
            check(page)
        except Exception:
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / f"{kind}-{notebook}-failure.png"))
            print(server.log())
            print("\n".join(page.console_messages[-40:]))
            raise


@pytest.mark.parametrize("kind", ["lab", "notebook", "voila"])
def test_click_on_a_curve_picks_the_frame(served, kind):
    _run_and_check(served, kind, "curves.ipynb", _click_and_check)


def _click_in_studio(page) -> None:
    tab = page.locator(".fauna-studio").get_by_text("Pull & plot", exact=True).first
    tab.scroll_into_view_if_needed()
    tab.click()
    dots = page.locator(".fauna-studio .fauna-curves .dot")
    _click_dot(page, dots, 36, 5, "frame: 5")  # 3 curves x 12 samples


@pytest.mark.parametrize("kind", ["lab", "notebook", "voila"])
def test_click_on_a_studio_curve_moves_the_frame(served, kind):
    _run_and_check(served, kind, "studio_curves.ipynb", _click_in_studio)
