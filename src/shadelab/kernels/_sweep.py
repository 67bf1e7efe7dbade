"""Removal of generated kernel modules that no process has used for a while.

The kernel cache holds a generated module per (family, options, grey mask) and per digest of the shadelab
sources, with Numba's machine code beside it (``__pycache__/<name>.*``): each upgrade, and each edit of a
formula's sources, adds a new set and leaves the old one (536 MB, 1,739 modules, in a developer's cache
after a week of edits, 2026-12-21). When a process loads a module it touches a marker file beside it,
``<name>.used`` (:func:`mark_used`; not the module file itself: Numba's cache index keys the machine code to
the source file's modification time, and a touched module would compile again); :func:`sweep` removes the
modules of other sources (their second line, :data:`SOURCES_TAG` and the digest of the shadelab sources)
unused for :data:`UNUSED_DAYS` (by the later of the marker's and the module's times), at most once a day per
cache folder (a stamp file). The running version's own modules stay, however long unused; another process
of another version that still wants a removed module writes and compiles it again.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

__all__ = ["UNUSED_DAYS", "SOURCES_TAG", "mark_used", "sweep"]

#: a generated module unused for this long is removed with its machine code
UNUSED_DAYS = 30
#: a cache folder is swept at most once in this many seconds
SWEEP_EVERY_S = 24 * 3600
#: the file whose modification time says when the folder was last swept
STAMP = ".last_sweep"
#: the start of a generated module's second line; the digest of the sources that generated it follows
SOURCES_TAG = "# shadelab sources: "


def _marker(module: Path) -> Path:
    return module.with_suffix(".used")


def mark_used(module: Path) -> None:
    """Record that the module file ``module`` is used now: its marker file's modification time."""
    marker = _marker(module)
    with contextlib.suppress(OSError):
        marker.touch()
        os.utime(marker)


def _last_used(module: Path) -> float:
    t = module.stat().st_mtime
    with contextlib.suppress(OSError):
        t = max(t, _marker(module).stat().st_mtime)
    return t


def _sources(module: Path) -> str | None:
    """The digest of the sources that generated ``module`` (its second line), or None."""
    with open(module, encoding="utf-8", errors="replace") as f:
        f.readline()
        line = f.readline()
    return line[len(SOURCES_TAG):].strip() if line.startswith(SOURCES_TAG) else None


def sweep(directory: Path, now: float | None = None, keep: str | None = None) -> int:
    """Remove the generated modules (``shadelab_*.py``) of ``directory`` unused for :data:`UNUSED_DAYS`, with
    their marker, Numba cache and bytecode files, except those generated from the sources ``keep`` (a
    digest); nothing if the folder was swept less than :data:`SWEEP_EVERY_S` ago. Returns the number of
    modules removed. File errors are ignored (another process may be sweeping or writing the same folder):
    what is left is removed by a later sweep."""
    now = time.time() if now is None else now
    stamp = directory / STAMP
    try:
        if now - stamp.stat().st_mtime < SWEEP_EVERY_S:
            return 0
    except OSError:
        pass  # never swept
    try:
        stamp.touch()
        os.utime(stamp, (now, now))
        modules = list(directory.glob("shadelab_*.py"))
    except OSError:
        return 0
    cutoff = now - UNUSED_DAYS * 86400
    cache = directory / "__pycache__"
    removed = 0
    for path in modules:
        try:
            if _last_used(path) >= cutoff or (keep is not None and _sources(path) == keep):
                continue  # (the time read just before: a process may have marked it meanwhile)
            # the machine code first: a module file left behind by an interruption is removed next time
            for f in cache.glob(f"{path.stem}.*"):
                f.unlink(missing_ok=True)
            path.unlink(missing_ok=True)
            _marker(path).unlink(missing_ok=True)
            removed += 1
        except OSError:
            continue
    # temporary files of module writes a killed process left behind (kernels._codegen._write_atomic)
    for tmp in directory.glob(".shadelab_*.tmp"):
        with contextlib.suppress(OSError):
            if tmp.stat().st_mtime < now - SWEEP_EVERY_S:
                tmp.unlink()
    return removed
