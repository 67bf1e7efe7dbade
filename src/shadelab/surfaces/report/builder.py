"""Build the analysis report: one stage per section, each adding figures and tables.

The report is written into a temporary folder beside the target and moved into place when every
stage has finished (:func:`shadelab.surfaces.files.output_folder`), so a failed or killed run never
leaves a half-written report, and never deletes a file shadelab did not write.
"""

from __future__ import annotations

import datetime as _dt
import gc
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import jinja2

from shadelab.machine import cpu_summary
from shadelab.surfaces.files import output_folder, write_text
from shadelab.surfaces.report.document import Context, Section
from shadelab.surfaces.report.stages import FINDINGS_WORK, STAGES


def build_report(scene=None, out_dir="out/report", *, quick: bool = False,
                 progress: Callable[[str, float], None] | None = None, force: bool = False,
                 scene_file=None) -> Path:
    """Run every stage on ``scene`` (default: the built-in scene) and write ``out_dir/index.html``.

    ``scene_file``: the TOML file ``scene`` was loaded from, unchanged (the CLI passes it). The stages
    that depend on no other (:data:`shadelab.surfaces.report.side.SIDE_STAGES`) run in a second process
    beside the others (:mod:`shadelab.surfaces.report.side`): a fork of this one, or, where a fork is not
    safe, a fresh interpreter, which needs the built-in scene or ``scene_file`` (a scene object alone
    cannot be given to another interpreter: the report then runs those stages itself).

    ``out_dir`` follows the output-folder rules of :func:`shadelab.surfaces.files.output_folder`: it is
    checked before the first stage, the report is written into a fresh folder and moved into place when
    complete, and a non-empty folder that is not a previous shadelab output is refused unless ``force``
    (then only the report's files are written into it)."""
    from shadelab.render import default_scene
    from shadelab.surfaces.report import side

    builtin = scene is None
    scene = scene or default_scene()
    start = time.perf_counter()
    with output_folder(Path(out_dir), command="analyze", force=force) as folder:
        ctx = Context(scene, folder, quick)
        # the second process starts at once, at a lower priority: the first work (the kernels' compilation
        # on a cold cache, the findings' search and image evidence) uses both cores for part of its time,
        # and the child takes what it leaves; the stages after it are single-threaded
        # what exists now (the loaded modules: ≈ 90,000 objects) is left out of the cyclic garbage
        # collector's passes until the report ends, in this process and in a forked child (which then also
        # shares those pages): the report's full collections took 0.42 s, 0.31 s so (2026-12-22)
        gc.freeze()
        beside = side.start(None if builtin else scene, scene_file, folder, quick)

        def from_side(key):
            got = beside.value(key)
            if got is None:
                return None
            value, (wall, cpu) = got
            title = side.SIDE_VALUES[key][1]
            ctx.cache.setdefault("stage_seconds", []).append((f"{title} (second process)", wall, cpu))
            return value

        ctx.from_side = from_side
        sections = {}
        stages = STAGES
        # the findings summarise the other stages and quote the realism comparison of the second process:
        # they are shown first and run last (before the methods, which list every stage's time), after
        # their own search and image evidence, which run first (FINDINGS_WORK) while the child computes it
        order = [st for st in stages if st[0] not in ("findings", "methods")] + \
                [st for st in stages if st[0] in ("findings", "methods")]

        def run(key, title, stage):
            section = Section(key, title)
            t0, c0 = time.perf_counter(), time.process_time()
            stage(ctx, section)
            # wall and CPU seconds (this process, all its threads): on a shared machine the wall time
            # grows with the load, the CPU time much less
            ctx.cache.setdefault("stage_seconds", []).append(
                (title, time.perf_counter() - t0, time.process_time() - c0))
            if key != "findings_work":
                sections[key] = section

        # the side stages are taken from the second process before the findings, which quote them (the
        # child runs them after its values: taken earlier, the stages between would wait for them), or at
        # the end

        def take_side():
            for key, title, stage in stages:
                if key in side.SIDE_STAGES and key not in sections:
                    got = beside.take(key)
                    if got is None:  # no answer from the second process: the stage runs here
                        run(key, title, stage)
                        continue
                    section, cache, (wall, cpu) = got
                    ctx.cache.update(cache)
                    ctx.cache.setdefault("stage_seconds", []).append((f"{title} (second process)", wall, cpu))
                    sections[key] = section

        try:
            if progress:
                progress(FINDINGS_WORK[0], 0.0)
            run("findings_work", *FINDINGS_WORK)
            for i, (key, title, stage) in enumerate(order):
                if progress:
                    progress(title, (i + 1) / (len(order) + 1))
                if key in side.SIDE_STAGES and beside.running:
                    continue  # drawn by the second process meanwhile
                if key in ("findings", "methods"):
                    take_side()
                run(key, title, stage)
            take_side()
        finally:
            gc.unfreeze()
            beside.close()
            compiling = ctx.cache.pop("compiling", None)  # kernel workers of a stage that failed
            if compiling is not None:
                compiling.close()
        sections = [sections[key] for key, _, _ in stages]
        if progress:
            progress("writing", 1.0)
        env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
        template = env.from_string(
            resources.files("shadelab.surfaces.report").joinpath("template.html").read_text(encoding="utf-8")
        )
        html = template.render(
            sections=sections, scene_name=scene.name, width=ctx.width, height=ctx.height,
            n_lights=len(scene.lights), date=_dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
            seconds=time.perf_counter() - start, quick=quick, cpu=cpu_summary(),
        )
        write_text(folder / "index.html", html)
    return Path(out_dir) / "index.html"
