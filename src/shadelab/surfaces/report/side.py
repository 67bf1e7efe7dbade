"""Report stages run beside the main process, on a second core: ``python -m shadelab.surfaces.report.side``.

:data:`SIDE_STAGES` (the lobes and the equivalences) depend on nothing the other stages compute: the
report starts a fresh interpreter for them at a lower priority when it begins (:func:`start`) and
takes their sections at the end (:meth:`Side.take`), so they are drawn on the core the main process
leaves idle. The child gets the scene as the report does (the built-in scene, or
the TOML file it was loaded from: a scene object itself cannot be pickled, its models hold
closures), writes its figures into the report's folder and answers with the sections, pickled, on
standard output. If it cannot start or fails, the report runs those stages itself: the same code,
the same results, only later.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

#: the stages the child runs (keys of :data:`shadelab.surfaces.report.stages.STAGES`)
SIDE_STAGES = ("lobes", "equivalences")


class Side:
    """A running child (or none) and the sections it answered with."""

    def __init__(self, proc: subprocess.Popen | None):
        self._proc = proc
        self._sections: dict | None = None

    @property
    def running(self) -> bool:
        """Whether a child was started (its stages are to be taken from it)."""
        return self._proc is not None

    def take(self, key: str):
        """``(section, ctx_cache_entries, seconds)`` of stage ``key`` from the child, or None (not a side
        stage, no child, or the child failed: the caller runs the stage)."""
        if key not in SIDE_STAGES or self._proc is None:
            return None
        if self._sections is None:
            try:
                out = self._proc.stdout.read()
                self._sections = pickle.loads(out) if self._proc.wait() == 0 else {}
            except Exception:  # noqa: BLE001 - a damaged answer is no answer: the stage runs here
                self._sections = {}
        return self._sections.get(key)

    def close(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()


#: how much lower the child's scheduling priority is (``nice``): where the report's own process uses both
#: cores, the child waits; where it uses one, the child has the other
NICE = 10


def _lower_priority() -> None:
    """Lower this process's priority by :data:`NICE` (the child does it first thing: a ``preexec_fn`` is
    not safe in a parent with threads)."""
    try:
        os.nice(NICE)
    except (OSError, AttributeError):  # not allowed here, or no nice on this platform: the same priority
        pass


def start(scene_file, folder: Path, quick: bool) -> Side:
    """Start the child for the side stages of a report of the scene in ``scene_file`` (None: the built-in
    scene) written to ``folder``; no child on a single CPU (it would only add its start-up)."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if cpus < 2:
        return Side(None)
    spec = {"scene_file": None if scene_file is None else str(Path(scene_file).resolve()), "folder": str(folder),
            "quick": bool(quick), "stages": list(SIDE_STAGES)}
    try:
        proc = subprocess.Popen([sys.executable, "-m", "shadelab.surfaces.report.side"], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        proc.stdin.write(json.dumps(spec).encode())
        proc.stdin.close()
    except OSError:
        return Side(None)
    return Side(proc)


def main() -> int:
    _lower_priority()
    from shadelab.render import default_scene, load_scene
    from shadelab.surfaces.report.document import Context, Section
    from shadelab.surfaces.report.stages import STAGES

    spec = json.loads(sys.stdin.read())
    scene = load_scene(spec["scene_file"]) if spec["scene_file"] else default_scene()
    ctx = Context(scene, Path(spec["folder"]), spec["quick"])
    done = {}
    for key, title, stage in STAGES:
        if key in spec["stages"]:
            section = Section(key, title)
            t0, c0 = time.perf_counter(), time.process_time()
            stage(ctx, section)
            done[key] = (section, {k: v for k, v in ctx.cache.items() if k == key},
                         (time.perf_counter() - t0, time.process_time() - c0))
    sys.stdout.buffer.write(pickle.dumps(done))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
