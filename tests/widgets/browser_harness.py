"""Real-browser test support: a Jupyter front end on loopback, driven by Chromium.

The server (JupyterLab, Notebook 7 or Voila) runs in a subprocess with scratch
configuration folders, bound to 127.0.0.1 on a free port, and is stopped at
the end. Chromium is Debian's ``/usr/bin/chromium`` driven by Python
playwright (``playwright install`` is never used).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
TOKEN = "fauna-nb-browser-test"
WIDGET_ERRORS = ("Error displaying widget", "model not found", "Failed to load model class")


def browser_available() -> str | None:
    """Return why browser tests cannot run here, or None when they can."""
    if not Path(CHROMIUM).exists():
        return "Debian chromium is not installed (apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "python playwright is not installed"
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Server:
    """A running Jupyter front end."""

    kind: str
    port: int
    root: Path
    process: subprocess.Popen
    log_path: Path

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def url(self, notebook: str) -> str:
        if self.kind == "lab":
            return f"{self.base}/lab/tree/{notebook}?token={TOKEN}"
        if self.kind == "notebook":
            return f"{self.base}/notebooks/{notebook}?token={TOKEN}"
        return f"{self.base}/?token={TOKEN}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")[-5000:]


@contextlib.contextmanager
def jupyter_server(kind: str, root: Path, notebook: str | None = None, timeout: float = 60.0):
    """Start ``jupyter-lab``, ``jupyter-notebook`` or ``voila`` on 127.0.0.1.

    Parameters
    ----------
    kind : {"lab", "notebook", "voila"}
    root : Path
        Folder served (the notebooks live there).
    notebook : str, optional
        For Voila, the notebook to render.
    """
    port = free_port()
    scratch = Path(tempfile.mkdtemp(prefix="fauna-nb-jupyter-"))
    env = dict(os.environ)
    env.update(
        JUPYTER_CONFIG_DIR=str(scratch / "config"),
        JUPYTER_RUNTIME_DIR=str(scratch / "runtime"),
        JUPYTERLAB_WORKSPACES_DIR=str(scratch / "workspaces"),
        JUPYTER_PLATFORM_DIRS="1",
        MPLBACKEND="Agg",
    )
    settings = scratch / "config" / "lab" / "user-settings" / "@jupyterlab"
    (settings / "apputils-extension").mkdir(parents=True)
    (settings / "apputils-extension" / "notification.jupyterlab-settings").write_text(
        '{"fetchNews": "false", "checkForUpdates": false}'
    )
    page_config = scratch / "config" / "labconfig"
    page_config.mkdir(parents=True)
    (page_config / "page_config.json").write_text(
        '{"disabledExtensions": {"@jupyterlab/apputils-extension:announcements": true}}'
    )
    bindir = Path(sys.executable).parent
    common = [
        f"--port={port}",
        "--ip=127.0.0.1",
        "--no-browser",
        "--allow-root",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={TOKEN}",
        f"--ServerApp.root_dir={root}",
    ]
    if kind == "lab":
        cmd = [str(bindir / "jupyter-lab"), *common, "--LabApp.news_url=None"]
    elif kind == "notebook":
        cmd = [str(bindir / "jupyter-notebook"), *common]
    elif kind == "voila":
        if notebook is None:
            raise ValueError("voila needs the notebook to render")
        cmd = [
            str(bindir / "voila"),
            str(root / notebook),
            f"--port={port}",
            "--no-browser",
            "--Voila.ip=127.0.0.1",
            f"--Voila.root_dir={root}",
            f"--token={TOKEN}",
            "--VoilaConfiguration.file_allowlist=['.*']",
        ]
    else:
        raise ValueError(f"kind must be 'lab', 'notebook' or 'voila', got {kind!r}")
    log_path = scratch / "server.log"
    log = open(log_path, "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(
        cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )
    server = Server(kind, port, root, proc, log_path)
    try:
        deadline = time.monotonic() + timeout
        probe = f"{server.base}/api/status?token={TOKEN}" if kind != "voila" else server.url("")
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"{kind} server exited early:\n{server.log()}")
            try:
                with urllib.request.urlopen(probe, timeout=2):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"{kind} server did not start:\n{server.log()}") from None
                time.sleep(0.3)
        yield server
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
        log.close()
        shutil.rmtree(scratch, ignore_errors=True)


@contextlib.contextmanager
def chromium_page(width: int = 1400, height: int = 1000, init_script: str | None = None):
    """A fresh headless Chromium page (playwright), closed at the end.

    ``init_script`` runs in every document before its own scripts (e.g.
    :data:`FRAME_COUNTER_JS`)."""
    from playwright.sync_api import sync_playwright

    user_dir = tempfile.mkdtemp(prefix="fauna-nb-chromium-")
    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            user_dir,
            executable_path=CHROMIUM,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": width, "height": height},
        )
        if init_script:
            context.add_init_script(init_script)
        page = context.pages[0] if context.pages else context.new_page()
        messages: list[str] = []
        page.on("console", lambda m: messages.append(f"{m.type}: {m.text}"))
        page.console_messages = messages  # type: ignore[attr-defined]
        page.user_dir = user_dir  # type: ignore[attr-defined] - finds its processes
        try:
            yield page
        finally:
            context.close()
            shutil.rmtree(user_dir, ignore_errors=True)


def element_is_blank(locator, tolerance: float = 1.0) -> bool:
    """True when a screenshot of the element is (nearly) one flat colour.

    Works for 2D and WebGL canvases alike (reading WebGL pixels back from
    script needs ``preserveDrawingBuffer``, a screenshot does not).
    """
    import cv2
    import numpy as np

    png = locator.screenshot()
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    return img is None or float(img.reshape(-1, 3).std(axis=0).max()) < tolerance


def widget_errors(page) -> list[str]:
    """Widget error messages shown anywhere on the page."""
    text = page.inner_text("body")
    return [e for e in WIDGET_ERRORS if e in text]


# ---------------------------------------------------------------------- studio test notebook
STUDIO_SENTINEL = "STUDIO READY"
#: counts the frames that reach the page: every JPEG frame ipycanvas decodes is drawn
#: with drawImage(HTMLImageElement), every frame the canvas's front streams with
#: drawImage(ImageBitmap); the time of each draw is kept in window.__faunaFrames
FRAME_COUNTER_JS = """
(() => {
  window.__faunaFrames = [];
  const orig = CanvasRenderingContext2D.prototype.drawImage;
  CanvasRenderingContext2D.prototype.drawImage = function (img, ...rest) {
    if ((img instanceof HTMLImageElement && img.naturalWidth >= 320)
        || (typeof ImageBitmap !== "undefined" && img instanceof ImageBitmap && img.width >= 320)) {
      window.__faunaFrames.push(performance.now());
    }
    return orig.call(this, img, ...rest);
  };
})();
"""

_STUDIO_CELLS = [
    "import json, threading, time\n"
    "import numpy as np\n"
    "import ipywidgets as W\n"
    "import fauna_nb\n"
    "from fauna_nb.demo import build_skeleton, load_annotations\n"
    "ann = load_annotations()\n"
    "project = fauna_nb.Project(fauna_nb.data.race_horse(), name='browser')\n"
    "for name, c in ann['contours'].items():\n"
    "    project.new_contour(np.asarray(c['points']), name=name, frame=0)\n"
    "studio = fauna_nb.Studio(project STUDIO_ARGS)\n"
    "studio.view.select(None)",
    # a probe: the Python side's state, read by the test in the page
    "probe = W.HTML()\n"
    "probe.add_class('fauna-probe')\n"
    "def _state():\n"
    "    c = studio.canvas\n"
    "    f = studio.view.frame\n"
    "    return json.dumps({'zoom': c.viewport.zoom, 'wheel': getattr(c, 'wheel_events', -1),\n"
    "        'errors': list(studio.view.errors), 'frame': f, 'draft': len(studio.view.draft),\n"
    "        'npts': {n: t.n_points for n, t in project.tracks.items()},\n"
    "        'p0': {n: [float(v) for v in t.points[f, 0]] for n, t in project.tracks.items()}})\n"
    "def _probe():\n"
    "    while True:\n"
    "        probe.value = '<pre>' + _state() + '</pre>'\n"
    "        time.sleep(0.5)\n"
    "threading.Thread(target=_probe, daemon=True).start()\n"
    "probe",
    "LEGACY_PLAY",
    "studio",
    "from IPython.display import HTML\n"
    "HTML(\"<div class='fauna-spacer' style='height:1600px'>below the studio</div>\")",
    f"print({STUDIO_SENTINEL!r})",
]

_LEGACY_PLAY = (
    "# the studio's former player: a Play widget (41 ms interval) linked to the slider\n"
    "legacy = W.Play(min=0, max=len(project.video) - 1, interval=41)\n"
    "legacy.add_class('fauna-legacy-play')\n"
    "W.jslink((legacy, 'value'), (studio.timeline.slider, 'value'))\n"
    "# off: the studio player draws through ipycanvas (the former path) instead of its front\n"
    "stream = W.Checkbox(value=True, description='stream through the front')\n"
    "stream.add_class('fauna-stream-toggle')\n"
    "stream.observe(lambda c: setattr(studio.canvas.front, 'stream', c['new']), names='value')\n"
    "W.HBox([legacy, stream])"
)


def write_studio_notebook(path: Path, *, legacy_play: bool = False, studio_args: str = "") -> Path:
    """Write the studio test notebook (the race-horse clip with six contours) to ``path``.

    ``studio_args`` are extra keyword arguments of ``Studio`` (source text).
    """
    import nbformat

    cells = []
    for src in _STUDIO_CELLS:
        src = src.replace(" STUDIO_ARGS", f", {studio_args}" if studio_args else "")
        if src == "LEGACY_PLAY":
            if not legacy_play:
                continue
            src = _LEGACY_PLAY
        cells.append(nbformat.v4.new_code_cell(src))
    nb = nbformat.v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, str(path))
    return path


def probe_state(page) -> dict:
    """The Python side's state as the probe widget last showed it."""
    import json

    text = page.locator(".fauna-probe").last.inner_text()
    return json.loads(text)


def wait_probe(page, predicate, timeout: float = 15.0) -> dict:
    """Poll the probe until ``predicate(state)`` holds; returns the state (raises on timeout)."""
    deadline = time.monotonic() + timeout
    state = {}
    while time.monotonic() < deadline:
        try:
            state = probe_state(page)
        except Exception:  # noqa: BLE001 - not rendered yet
            state = {}
        if state and predicate(state):
            return state
        page.wait_for_timeout(100)
    raise AssertionError(f"the Python side did not reach the expected state: {state}")


def open_and_run(page, server, notebook: str, sentinel: str = STUDIO_SENTINEL) -> None:
    """Open a notebook in the server's front end, run it all (Lab, Notebook 7) and
    wait for the sentinel text in an output area (Voila runs it on load)."""
    import re

    if server.kind == "voila":
        page.goto(server.url(notebook), timeout=300_000)
        where = "body"
    else:
        page.goto(server.url(notebook), timeout=60_000)
        page.wait_for_selector(".jp-Notebook", timeout=60_000)
        page.wait_for_function(
            "() => /Idle/.test(document.querySelector('#jp-main-statusbar')?.textContent || '')"
            " || (!document.querySelector('#jp-main-statusbar') && document.querySelector("
            '\'.jp-Notebook-ExecutionIndicator[data-status="idle"], '
            '.jp-NotebookKernelStatus-idle, [data-status="idle"]\'))',
            timeout=90_000,
        )
        page.wait_for_timeout(1500)
        page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(r"^Run$")).first.click()
        item = page.locator(".lm-Menu-item:visible", has_text=re.compile(r"Run All Cells"))
        item.first.wait_for(timeout=10_000)
        item.first.click()
        where = ".jp-OutputArea-output"
    page.wait_for_function(
        "([sel, s]) => [...document.querySelectorAll(sel)].some(e => e.textContent.includes(s))",
        arg=[where, sentinel],
        timeout=300_000,
    )


def horizontal_overflow(page, selector: str = ".fauna-studio") -> list[str]:
    """Ancestors of the element (and the page) that scroll sideways, as descriptions."""
    return page.evaluate(
        """(sel) => {
          const out = [];
          const el = [...document.querySelectorAll(sel)].pop();
          for (let e = el; e; e = e.parentElement) {
            const cs = getComputedStyle(e);
            if (['auto', 'scroll'].includes(cs.overflowX) && e.scrollWidth > e.clientWidth + 2)
              out.push(`${e.tagName}.${e.className} ${e.scrollWidth}>${e.clientWidth}`);
          }
          const d = document.scrollingElement;
          if (d.scrollWidth > d.clientWidth + 2)
            out.push(`document ${d.scrollWidth}>${d.clientWidth}`);
          return out;
        }""",
        selector,
    )


def box_in_viewport(page, locator) -> tuple[bool, dict]:
    """Whether the element's box lies wholly inside the window, and the box."""
    box = locator.bounding_box()
    vw, vh = page.evaluate("() => [innerWidth, innerHeight]")
    ok = (box is not None and box["x"] >= 0 and box["y"] >= 0
          and box["x"] + box["width"] <= vw + 0.5 and box["y"] + box["height"] <= vh + 0.5)
    return ok, {**(box or {}), "window": [vw, vh]}


def count_frames(page, since: float, until: float | None = None) -> int:
    """Frames drawn on the page between two ``performance.now()`` times (ms)."""
    return page.evaluate(
        "([a, b]) => window.__faunaFrames.filter(t => t >= a && (b === null || t < b)).length",
        [since, until],
    )


def process_groups(page, server=None) -> dict:
    """The processes of the page's Chromium and of the server (with its kernels), as
    ``{"browser": [psutil.Process], "server": [...], "kernel": [...]}``."""
    import psutil

    groups = {"browser": [], "server": [], "kernel": []}
    for proc in psutil.process_iter(["cmdline"]):
        cmd = " ".join(proc.info["cmdline"] or [])
        if getattr(page, "user_dir", "//") in cmd:
            groups["browser"] = [proc, *proc.children(recursive=True)]
            break
    if server is not None:
        top = psutil.Process(server.process.pid)
        groups["server"] = [top]
        groups["kernel"] = top.children(recursive=True)
    return groups


def cpu_seconds(procs) -> float:
    """User + system CPU seconds used so far by the processes (gone ones count 0)."""
    import psutil

    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    return total


def measure_playback(page, play_selector: str, pause_selector: str | None = None,
                     warmup_s: float = 1.0, window_s: float = 4.0, server=None) -> dict:
    """Click play, count the frames drawn over ``window_s`` after ``warmup_s``, click pause
    and count the frames drawn after the click.

    Returns ``{"fps", "frames", "after_pause", "cpu_ms"}`` (frames counted in the browser;
    ``cpu_ms``: CPU milliseconds per frame drawn over the window, per process group of
    :func:`process_groups`, which does not depend on the machine's load as wall time does).
    """
    page.locator(play_selector).last.scroll_into_view_if_needed()
    page.evaluate("(sel) => [...document.querySelectorAll(sel)].pop().click()", play_selector)
    page.wait_for_timeout(int(warmup_s * 1000))
    groups = process_groups(page, server)
    cpu0 = {k: cpu_seconds(v) for k, v in groups.items()}
    t0 = page.evaluate("() => performance.now()")
    page.wait_for_timeout(int(window_s * 1000))
    t1 = page.evaluate("() => performance.now()")
    cpu1 = {k: cpu_seconds(v) for k, v in groups.items()}
    n = count_frames(page, t0, t1)
    sel = pause_selector or play_selector
    t_pause = page.evaluate(
        "(sel) => { const t = performance.now(); "
        "[...document.querySelectorAll(sel)].pop().click(); return t; }", sel)
    page.wait_for_timeout(1500)
    after = count_frames(page, t_pause)
    cpu_ms = {k: 1e3 * (cpu1[k] - cpu0[k]) / max(n, 1) for k in groups}
    return {"fps": 1000.0 * n / (t1 - t0), "frames": n, "after_pause": after, "cpu_ms": cpu_ms}
