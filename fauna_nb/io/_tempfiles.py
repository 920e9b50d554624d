"""Temporary files of atomic saves, and the removal of those a killed save left behind.

Every save in :mod:`fauna_nb.io` writes ``.<name>.<8 random chars>.tmp`` in
the target's folder and moves it over ``<name>`` with :func:`os.replace`. A
process killed in between (SIGKILL, power loss) leaves that file behind. The
next save of the same target removes such orphans, and only them:

* the name must match that exact pattern for this target (so nothing the
  user made can match by accident), and be a regular file (not a link);
* on POSIX, a save holds an exclusive :func:`fcntl.flock` on its temporary
  file until the file is moved: a file whose lock can be taken has no live
  writer (locks die with their process), so it is an orphan; where locks are
  unavailable (Windows), a file counts as an orphan after
  :data:`STALE_AFTER_S` seconds.
* the staging file of a backup (``.<name>.bak.<8>.tmp``, a hard link to the
  file being replaced) is covered by the same rule: the save locks that inode
  before it makes the link.
"""

from __future__ import annotations

import os
import re
import tempfile
import time
from pathlib import Path

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = [
    "STALE_AFTER_S",
    "fsync_dir",
    "lock_file",
    "locked_temp",
    "remove_stale_temps",
    "temp_pattern",
]

#: Age (seconds) after which an unlocked temporary file counts as an orphan.
STALE_AFTER_S = 600.0


def fsync_dir(folder: Path) -> None:
    """Flush a folder's entries (a rename or new file in it) to disk; no-op off POSIX.

    Directories cannot be opened for :func:`os.fsync` on Windows.
    """
    if os.name != "posix":
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def temp_pattern(name: str, *, backup: bool = False) -> re.Pattern:
    """The names of this module's temporary files for a target called ``name``."""
    mid = r"\.bak" if backup else ""
    return re.compile(rf"\.{re.escape(name)}{mid}\.[A-Za-z0-9_]{{8}}\.tmp")


def locked_temp(folder: Path, name: str, *, lock: bool = True) -> tuple[int, Path]:
    """Create ``.<name>.XXXXXXXX.tmp`` in ``folder``, exclusively locked; return (fd, path).

    The lock lasts until ``fd`` is closed: close it only after the file was
    moved over the target (or removed). ``lock=False`` for files that a
    library locks itself while writing them (HDF5 does).
    """
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    if fcntl is not None and lock:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # pragma: no cover - a brand-new file cannot be locked by others
            pass
    return fd, Path(tmp)


def lock_file(path: Path) -> int | None:
    """Open ``path`` read-only with an exclusive lock; return the fd (close it to unlock)."""
    if fcntl is None:
        return None
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        pass  # someone else holds it: the lock only guards our own staging files
    return fd


def _orphan(path: Path, locked: bool, now: float) -> bool:
    try:
        st = path.lstat()
    except OSError:
        return False
    import stat

    if not stat.S_ISREG(st.st_mode):
        return False
    if not locked or fcntl is None:
        return now - st.st_mtime > STALE_AFTER_S
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False  # a live save holds it
    finally:
        os.close(fd)
    return True


def remove_stale_temps(target: Path) -> list[Path]:
    """Remove the orphaned temporary files of earlier saves of ``target``.

    Parameters
    ----------
    target : Path
        The file a save is about to write.

    Returns
    -------
    list of Path
        The files removed (never the target, never a file of another name).
    """
    folder = target.parent if str(target.parent) else Path(".")
    name = target.name
    main, bak = temp_pattern(name), temp_pattern(name, backup=True)
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        is_main = main.fullmatch(e.name) is not None
        is_bak = bak.fullmatch(e.name) is not None
        if not (is_main or is_bak):
            continue
        p = Path(e.path)
        if _orphan(p, locked=True, now=now):
            try:
                p.unlink()
                removed.append(p)
            except OSError:
                pass
    return removed
