"""``shadelab analyze``: the whole analysis as one HTML report (the job behind ``make demo``)."""

from __future__ import annotations

from pathlib import Path

import typer


def analyze_command(
    scene: Path | None = typer.Argument(None, help="scene file (TOML); the built-in default scene if omitted"),
    output: Path = typer.Option(Path("out/report"), "-o", "--output", help="report folder (index.html + images/)"),
    quick: bool = typer.Option(False, "--quick", help="small images, coarse grids, the quick search"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty folder that is not a previous "
                               "shadelab output (only the report's files are written; nothing is deleted)"),
    prepare: bool = typer.Option(False, "--prepare", help="only compile the report's kernels into the kernel "
                                 "cache (on every core) and exit: the first report then runs as fast as the "
                                 "next (make install runs it); no report is written"),
) -> None:
    """Write the analysis report: findings, the model study, gallery, lobes, realism in images, cost,
    simplification, visually lossless forms, whole BRDFs, equivalences, methods."""
    from shadelab.render import load_scene
    from shadelab.surfaces.files import check_output_folder
    from shadelab.surfaces.progress import progress
    from shadelab.surfaces.report import build_report  # matplotlib and the analysis: loaded for this command only

    sc = load_scene(scene) if scene is not None else None  # None: the built-in scene
    if prepare:
        import time

        from shadelab.render import default_scene
        from shadelab.surfaces.report.stages import prepare_kernels

        t0 = time.perf_counter()
        n = prepare_kernels(sc or default_scene())
        typer.echo(f"compiled {n} kernel{'s' if n != 1 else ''} into the kernel cache in "
                   f"{time.perf_counter() - t0:.1f} s" if n else "the kernel cache holds every kernel of the report")
        return
    check_output_folder(output, force=force)  # before the work: a bad location fails in a second
    with progress("report") as bar:
        path = build_report(sc, output, quick=quick, force=force, progress=lambda stage, frac: bar(frac, stage),
                            scene_file=scene)
    typer.echo(f"wrote {path}")


def register(app: typer.Typer) -> None:
    app.command("analyze")(analyze_command)
