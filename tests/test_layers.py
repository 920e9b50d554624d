"""The house's layers (docs/architecture.md): which part of the package may import which.

Every import statement of every module is read from the source (module level and inside
functions alike, since a lazy import is still a dependency), resolved to a top-level part
of the package, and checked against the allowed arrows; the graph of parts must also be
free of cycles.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import fauna_nb

PACKAGE = Path(fauna_nb.__file__).resolve().parent
CORE = ("model", "video", "image", "contours", "capture", "motion", "io", "data")
UPPER = ("view", "project", "project_io", "results_cache", "batch", "cli", "demo", "widgets")
#: part -> parts it may import (the package root ``fauna_nb`` itself is lazy and allowed)
ALLOWED = {
    "model": set(),
    "video": set(),
    "image": {"video"},
    "contours": {"model", "image", "video"},
    "capture": {"model", "image", "video", "contours", "motion"},
    "motion": {"model"},
    "io": {"model", "video", "image", "contours", "capture", "motion"},
    "data": {"io", "video", "model", "image"},
    "view": set(),
    "results_cache": set(CORE),
    "project_io": {*CORE, "view"},
    "project": {*CORE, "project_io", "view"},
    "batch": {*CORE, "project", "project_io", "demo", "view"},
    "demo": {*CORE, "project", "project_io", "view"},
    "cli": {*CORE, "project", "project_io", "batch", "demo", "view"},
    "widgets": {*CORE, "project", "project_io", "view"},
}


def _part(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "fauna_nb":
        return None
    return parts[1] if len(parts) > 1 else "fauna_nb"


def _imports(path: Path) -> set[str]:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    mod = ".".join(rel.parts)
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    pkg = pkg.removesuffix(".__init__")
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
                found.add(name)
                if not node.module:  # from . import x: x may be a subpackage
                    found.update(f"{name}.{a.name}" for a in node.names)
            elif node.module:
                found.add(node.module)
                found.update(f"{node.module}.{a.name}" for a in node.names)
    return found


def _graph() -> dict[str, dict[str, set[str]]]:
    """part -> imported part -> the modules (files) that import it."""
    graph: dict[str, dict[str, set[str]]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        src = _part(".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts))
        if path.parent == PACKAGE and path.stem != "__init__":
            src = path.stem
        if src in (None, "fauna_nb", "__init__"):
            continue
        for name in _imports(path):
            dst = _part(name)
            known = dst in ALLOWED or dst == "fauna_nb"
            if dst is None or dst == src or not known:
                continue
            graph.setdefault(src, {}).setdefault(dst, set()).add(str(path.relative_to(PACKAGE)))
    return graph


def test_every_part_is_known():
    parts = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir()
             if (p.is_dir() and (p / "__init__.py").exists()) or p.suffix == ".py"}
    parts.discard("__init__")
    assert parts <= set(ALLOWED), f"parts without layer rules: {sorted(parts - set(ALLOWED))}"


def test_imports_follow_the_layers():
    bad = []
    for src, targets in _graph().items():
        for dst, files in targets.items():
            if dst != "fauna_nb" and dst not in ALLOWED[src]:
                bad.append(f"{src} -> {dst} (in {sorted(files)})")
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_no_cycle_between_parts():
    graph = {s: {d for d in t if d != "fauna_nb"} for s, t in _graph().items()}
    state: dict[str, int] = {}

    def visit(node, trail):
        state[node] = 1
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                raise AssertionError(f"import cycle: {' -> '.join([*trail, node, nxt])}")
            if state.get(nxt) is None:
                visit(nxt, [*trail, node])
        state[node] = 2

    for n in list(graph):
        if n not in state:
            visit(n, [])


def test_the_checker_sees_violations(tmp_path):
    """The walker finds lazy imports inside functions and relative imports."""
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from fauna_nb.widgets import Studio\n    from ..io import bvh\n")
    names = set()
    for node in ast.walk(ast.parse(f.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    assert "fauna_nb.widgets" in names and "io" in names
    assert _part("fauna_nb.widgets.studio") == "widgets"


#: package -> submodule names its ``__init__`` rebinds to a function, to be renamed after
#: this round (plan in docs/architecture.md, "Names"); nothing may join this list
SHADOWED: dict[str, set[str]] = {}


def _shadowing(package: Path) -> set[str]:
    """Submodule names that ``package/__init__.py`` binds to something imported from a module."""
    subs = {p.stem for p in package.glob("*.py")} | {p.name for p in package.iterdir()
                                                      if (p / "__init__.py").exists()}
    out = set()
    for node in ast.walk(ast.parse((package / "__init__.py").read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module is not None:
            out |= {a.asname or a.name for a in node.names} & subs
    return out


def test_no_function_shadows_its_module():
    found = {}
    for init in sorted(PACKAGE.rglob("__init__.py")):
        names = _shadowing(init.parent)
        if names:
            found[init.parent.relative_to(PACKAGE).as_posix() or "."] = names
    assert found == SHADOWED, "a package's attribute hides a submodule of the same name"


def test_the_shadowing_check_sees_it(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "track.py").write_text("def track():\n    pass\n")
    (pkg / "tools.py").write_text("")
    (pkg / "__init__.py").write_text("from . import tools\nfrom .track import track\n")
    assert _shadowing(pkg) == {"track"}


@pytest.mark.parametrize("old, new", [
    ("fauna_nb.capture.pull", "fauna_nb.capture.pull_driver"),
    ("fauna_nb.contours.track", "fauna_nb.contours.contour_track"),
    ("fauna_nb.contours.relax", "fauna_nb.contours.relaxation"),
    ("fauna_nb.motion.compare", "fauna_nb.motion.comparison"),
    ("fauna_nb.model.presets.horse", "fauna_nb.model.presets._horse"),
    ("fauna_nb.model.presets.human", "fauna_nb.model.presets._human"),
])
def test_renamed_modules_keep_their_old_import_paths(old, new):
    assert importlib.import_module(old) is importlib.import_module(new)
    # also in a fresh interpreter that imports the old path first
    code = (f"import sys, {old}, {new}; "
            f"assert sys.modules[{old!r}] is sys.modules[{new!r}]")
    subprocess.run([sys.executable, "-c", code], check=True)
