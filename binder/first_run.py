"""Time the quickstart's first Run All in a freshly built Binder-like environment.

Builds what repo2docker builds from this folder, without Docker: a new virtual
environment with ``pip install -r binder/requirements.txt`` (before the
repository is there), then the repository (``git archive HEAD``) and
``binder/postBuild``, with a new home folder (the image's home, where postBuild
leaves the results cache). Then, as a session started by ``binder/start`` would
(``NUMBA_CPU_NAME=generic``, ``FAUNA_NB_RESULTS_CACHE``; no ``MPLBACKEND``:
figures are drawn inline as in a real session), it executes
``notebooks/01_quickstart.ipynb`` with nbclient in a new kernel and times it:

* ``warm``: right after postBuild (what a Binder user gets);
* ``no results cache``: the same session without ``FAUNA_NB_RESULTS_CACHE``
  (what a fresh local run does: the stride is computed) -- the baseline,
  same run;
* with ``--cold``, also the environment with fauna_nb's numba caches and the
  results cache deleted (the Binder before both caches).

Each run also gives the kernel's CPU seconds (about the wall time on an idle machine, which
a shared machine's wall time is not) and the slowest cells.

Run: ``python binder/first_run.py [--keep DIR | --reuse DIR] [--cold]`` (takes several
minutes: it installs ~115 packages, from pip's cache when it has them).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

TIMER = r"""
import sys, time
import nbformat
from nbclient import NotebookClient
nb = nbformat.read(sys.argv[1], as_version=4)
client = NotebookClient(nb, timeout=900, kernel_name="python3",
                        resources={"metadata": {"path": sys.argv[2]}})
import psutil
def kernel_cpu():  # user + system CPU seconds of the kernel process (load-independent)
    t = psutil.Process(client.km.provisioner.process.pid).cpu_times()
    return t.user + t.system
t0 = time.perf_counter()
with client.setup_kernel():
    t1 = time.perf_counter()
    c1 = kernel_cpu()
    cells = []
    for i, cell in enumerate(nb.cells):
        tc = time.perf_counter()
        client.execute_cell(cell, i)
        cells.append((time.perf_counter() - tc, i))
    t2 = time.perf_counter()
    c2 = kernel_cpu()
print("slowest cells:", ", ".join(f"{i}: {t:.1f} s" for t, i in sorted(cells)[::-1][:5]))
print(f"{t1 - t0:.2f} {t2 - t1:.2f} {c2 - c1:.2f}")
"""


def run(cmd, **kw):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    return subprocess.run(cmd, check=True, **kw)


def time_notebook(py: Path, repo: Path, env: dict) -> tuple[float, float, float]:
    out = subprocess.run(
        [str(py), "-c", TIMER, str(repo / "notebooks" / "01_quickstart.ipynb"),
         str(repo / "notebooks")],
        check=True, capture_output=True, text=True, env=env, cwd=repo,
    )
    lines = out.stdout.strip().splitlines()
    print(lines[-2], flush=True)
    start, execute, cpu = (float(v) for v in lines[-1].split())
    return start, execute, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", help="build in this folder and keep it")
    ap.add_argument("--reuse", help="time again in a folder built before with --keep")
    ap.add_argument("--python", default=shutil.which("python3.11") or sys.executable)
    ap.add_argument("--cold", action="store_true",
                    help="also time it with the numba and results caches deleted")
    args = ap.parse_args()
    drop = ("PYTHONPATH", "VIRTUAL_ENV", "MPLBACKEND", "FAUNA_NB_RESULTS_CACHE")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    root = Path(args.reuse or args.keep or tempfile.mkdtemp(prefix="fauna-binder-"))
    venv, repo = root / "env", root / "repo"
    # pip's own cache stays where it is (packages are not downloaded again)
    env.setdefault("PIP_CACHE_DIR", str(Path.home() / ".cache" / "pip"))
    env["HOME"] = str(root / "home")  # the image's home folder
    bindir = venv / "bin"
    env["PATH"] = f"{bindir}{os.pathsep}{env['PATH']}"
    env["VIRTUAL_ENV"] = str(venv)
    t_req = t_post = float("nan")
    if not args.reuse:
        if root.exists():
            shutil.rmtree(root)
        root.mkdir(parents=True)
        (root / "home").mkdir()
        t0 = time.perf_counter()
        run([args.python, "-m", "venv", str(venv)], env=env)
        run([str(bindir / "pip"), "install", "-q", "-r",
             str(REPO / "binder" / "requirements.txt")], env=env, cwd=root)
        t_req = time.perf_counter() - t0
        repo.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", "HEAD"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(repo)], input=archive, check=True)
        t1 = time.perf_counter()
        run(["bash", "binder/postBuild"], env=env, cwd=repo)
        t_post = time.perf_counter() - t1
    results = root / "home" / ".cache" / "fauna_nb" / "results"
    # what binder/start exports
    session = dict(env, NUMBA_CPU_NAME="generic", FAUNA_NB_RESULTS_CACHE=str(results))
    py = bindir / "python"
    entries = len(list(results.glob("*/result.json")))
    warm = time_notebook(py, repo, session)
    warm2 = time_notebook(py, repo, session)
    local = time_notebook(py, repo, {k: v for k, v in session.items()
                                     if k != "FAUNA_NB_RESULTS_CACHE"})
    rows = [("warm: first run after postBuild", warm), ("warm: second run", warm2),
            ("no results cache (a fresh local run)", local)]
    if args.cold:
        site = subprocess.run([str(py), "-c", "import fauna_nb, os; print(os.path.dirname("
                               "fauna_nb.__file__))"], check=True, capture_output=True,
                              text=True, env=session, cwd=root).stdout.strip()
        removed = 0
        for p in Path(site).rglob("*.nb[ic]"):
            p.unlink()
            removed += 1
        shutil.rmtree(results, ignore_errors=True)
        rows.append((f"cold: numba ({removed} files) and results caches deleted",
                     time_notebook(py, repo, session)))
        if args.reuse or args.keep:  # put the caches back for the next --reuse
            run(["bash", "binder/postBuild"], env=env, cwd=repo)
    print()
    print(f"Binder-like build: requirements {t_req:.0f} s, postBuild {t_post:.0f} s "
          f"({entries} results-cache entries in {results})")
    print(f"{'quickstart Run All':44s} {'kernel start':>12s} {'Run All':>9s} "
          f"{'kernel CPU':>11s}")
    for label, (start, execute, cpu) in rows:
        print(f"{label:44s} {start:11.1f}s {execute:8.1f}s {cpu:10.1f}s")
    print(f"target: first Run All <= 10 s -> {'met' if warm[1] <= 10 else 'NOT met'} "
          "(kernel CPU seconds: the wall time on an idle machine, roughly)")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if not (args.keep or args.reuse):
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
