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
) -> None:
    """Write the analysis report: findings, the model study, gallery, lobes, realism in images, cost,
    simplification, visually lossless forms, whole BRDFs, equivalences, methods."""
    from shadelab.render import load_scene
    from shadelab.surfaces.files import check_output_folder
    from shadelab.surfaces.progress import progress
    from shadelab.surfaces.report import build_report  # matplotlib and the analysis: loaded for this command only

    check_output_folder(output, force=force)  # before the work: a bad location fails in a second
    sc = load_scene(scene) if scene is not None else None  # None: the built-in scene
    with progress("report") as bar:
        path = build_report(sc, output, quick=quick, force=force, progress=lambda stage, frac: bar(frac, stage),
                            scene_file=scene)
    typer.echo(f"wrote {path}")


def register(app: typer.Typer) -> None:
    app.command("analyze")(analyze_command)
