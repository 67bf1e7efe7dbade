"""Report work run beside the main process, on a second core.

:data:`SIDE_VALUES` (the realism comparison, which the findings quote, and the equivalences' fits) and
:data:`SIDE_STAGES` (the lobes) depend on nothing the other stages compute: the report starts a child
process for them at a lower priority when it begins (:func:`start`), and takes each result when it
needs it (:meth:`Side.value`, :meth:`Side.take`), so they are computed on the core the main process
leaves idle. The child is a fork of the report's process where that is safe (it then has the scene and
the loaded modules at once), else a fresh interpreter, ``python -m shadelab.surfaces.report.side``, given
the scene as the built-in scene or the TOML file it was loaded from (a scene object cannot be pickled,
its models hold closures). It writes its figures into the report's folder and answers on a pipe with
one pickled frame per result, the values first, each as soon as it is done. If it cannot start or
fails, the report computes what did not arrive itself: the same code, the same results, only later.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import threading
import time
from pathlib import Path

#: the values of the report's cache the child computes first, in this order: key -> (the function of
#: :mod:`shadelab.surfaces.report.stages` that computes it, its name in the report's list of stage times).
#: The equivalences' fits are a value, their figure and table drawn by the report's process: the child had
#: the longer share of the quick report's work (3.8 s against 3.3 s, 2026-12-22)
SIDE_VALUES = {"realism": ("_realism", "Realism in images: renders and scores"),
               "equivalence_rows": ("_equivalence_rows", "Equivalences: the fits")}
#: the stages the child runs after them (keys of :data:`shadelab.surfaces.report.stages.STAGES`)
SIDE_STAGES = ("lobes",)


class Side:
    """A running child (or none) and the results it has answered with so far (read as they come, by a
    thread: a child never waits on a full pipe)."""

    def __init__(self, proc: subprocess.Popen | None):
        self._proc = proc
        self._got: dict = {}
        self._ended = proc is None
        self._cond = threading.Condition()
        if proc is not None:
            threading.Thread(target=self._read, name="shadelab-report-side", daemon=True).start()

    @property
    def running(self) -> bool:
        """Whether a child was started (its stages are to be taken from it)."""
        return self._proc is not None

    def _read(self) -> None:
        while True:
            try:
                kind, key, payload, seconds = pickle.load(self._proc.stdout)
            except Exception:  # noqa: BLE001 - the end of the output, or a damaged frame: no more answers
                with self._cond:
                    self._ended = True
                    self._cond.notify_all()
                return
            with self._cond:
                self._got[(kind, key)] = (payload, seconds)
                self._cond.notify_all()

    def _result(self, kind: str, key: str):
        """The child's frame ``(kind, key)``, once it has arrived; None when the child's output ended
        without it (the child failed)."""
        with self._cond:
            self._cond.wait_for(lambda: (kind, key) in self._got or self._ended)
            return self._got.get((kind, key))

    def value(self, key: str):
        """``(value, seconds)`` of the cache entry ``key`` from the child, or None (not a side value, no
        child, or the child failed: the caller computes it)."""
        return self._result("value", key) if key in SIDE_VALUES else None

    def take(self, key: str):
        """``(section, ctx_cache_entries, seconds)`` of stage ``key`` from the child, or None (not a side
        stage, no child, or the child failed: the caller runs the stage)."""
        if key not in SIDE_STAGES:
            return None
        got = self._result("stage", key)
        return None if got is None else (*got[0], got[1])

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


class _Forked:
    """A forked child as :class:`Side` uses a :class:`subprocess.Popen`: its output pipe, poll and kill."""

    def __init__(self, pid: int, read_fd: int):
        self.pid, self.stdout, self._status = pid, os.fdopen(read_fd, "rb"), None

    def poll(self):
        if self._status is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self._status = status
        return self._status

    def kill(self) -> None:
        try:
            os.kill(self.pid, 9)
        except ProcessLookupError:  # ended meanwhile
            pass

    def wait(self) -> None:
        if self._status is None:
            self._status = os.waitpid(self.pid, 0)[1]
        self.stdout.close()


def _fork_safe() -> bool:
    """Whether this process can fork the child: on Linux, while it runs one thread (a fork has only the
    thread that forked: a pool's work would wait forever for threads it does not have) and before Numba
    has started its threading layer (a GNU OpenMP runtime that has run ends any forked child that uses
    it), nor called FLIP (whose OpenMP runtime would make the child's FLIP wait for ever). The report's
    command starts the child before its first render; elsewhere, or in a process that has shaded or
    compared images before, the child is a fresh interpreter."""
    if not (sys.platform.startswith("linux") and hasattr(os, "fork")) or threading.active_count() > 1:
        return False
    metrics = sys.modules.get("shadelab.analysis.image_metrics")
    if metrics is not None and metrics.flip_has_run():  # FLIP's OpenMP runtime has threads: the same
        return False
    mod = sys.modules.get("numba.np.ufunc.parallel")
    return mod is None or not getattr(mod, "_is_initialized", True)


def start(scene, scene_file, folder: Path, quick: bool, *, fork: bool = True) -> Side:
    """Start the child for the side values and stages of a report of ``scene`` (None: the built-in scene)
    written to ``folder``; no child on a single CPU (it would only add its start-up).

    With ``fork`` and where it is safe (:func:`_fork_safe`), the child is a fork of this process: it has
    the scene and every module this process has loaded, and starts at once. Otherwise it is a fresh
    interpreter, given the scene as the built-in scene (``scene`` None) or its TOML file ``scene_file``;
    a scene object alone (``scene`` given, ``scene_file`` None) then gets no child."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if cpus < 2:
        return Side(None)
    spec = {"scene_file": None if scene_file is None else str(Path(scene_file).resolve()), "folder": str(folder),
            "quick": bool(quick), "values": list(SIDE_VALUES), "stages": list(SIDE_STAGES)}
    if fork and _fork_safe():
        return _fork(scene, spec)
    if scene is not None and scene_file is None:
        return Side(None)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "shadelab.surfaces.report.side"], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        proc.stdin.write(json.dumps(spec).encode())
        proc.stdin.close()
    except OSError:
        return Side(None)
    return Side(proc)


def _fork(scene, spec: dict) -> Side:
    """The child as a fork: it serves ``spec`` on a pipe and ends with ``os._exit`` (it never returns
    into the report's code, and runs none of its exit handlers)."""
    read_fd, write_fd = os.pipe()
    try:
        pid = os.fork()
    except OSError:
        os.close(read_fd)
        os.close(write_fd)
        return Side(None)
    if pid == 0:  # the child
        status = 1
        try:
            os.close(read_fd)
            _lower_priority()
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)  # whatever a library prints goes nowhere
            os.dup2(devnull, 2)
            from shadelab.render import default_scene

            _serve(scene if scene is not None else default_scene(), spec, os.fdopen(write_fd, "wb"))
            status = 0
        finally:
            os._exit(status)
    os.close(write_fd)
    return Side(_Forked(pid, read_fd))


def main() -> int:
    """The child as a fresh interpreter: the spec on standard input, the frames on standard output."""
    _lower_priority()
    from shadelab.render import default_scene, load_scene

    spec = json.loads(sys.stdin.read())
    scene = load_scene(spec["scene_file"]) if spec["scene_file"] else default_scene()
    # the frames go to the parent on the original standard output; anything a library prints goes nowhere
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    _serve(scene, spec, out)
    return 0


def _serve(scene, spec: dict, out) -> None:
    """Compute the values and stages ``spec`` names for ``scene`` and send each to ``out`` as a pickled
    frame ``(kind, key, payload, (wall, cpu seconds))`` as soon as it is done."""
    from shadelab.analysis.image_metrics import set_flip_threads
    from shadelab.surfaces.report import stages
    from shadelab.surfaces.report.document import Context, Section

    set_flip_threads(1)  # beside the report's busy process (image_metrics.set_flip_threads)
    ctx = Context(scene, Path(spec["folder"]), spec["quick"])

    def send(kind, key, payload, t0, c0):
        pickle.dump((kind, key, payload, (time.perf_counter() - t0, time.process_time() - c0)), out)
        out.flush()

    for key in spec["values"]:
        t0, c0 = time.perf_counter(), time.process_time()
        getattr(stages, SIDE_VALUES[key][0])(ctx)
        send("value", key, ctx.cache[key], t0, c0)
    for key, title, stage in stages.STAGES:
        if key in spec["stages"]:
            section = Section(key, title)
            t0, c0 = time.perf_counter(), time.process_time()
            stage(ctx, section)
            send("stage", key, (section, {k: v for k, v in ctx.cache.items() if k == key}), t0, c0)


if __name__ == "__main__":
    raise SystemExit(main())
