"""`shadelab analyze`: the report is written atomically, and in headless Chromium every image loads and
every table holds numbers, not placeholders (Playwright driving Debian's system Chromium)."""

from __future__ import annotations

import gc
import os
import re
from pathlib import Path

import numpy as np
import pytest

from shadelab.surfaces.cli import main
from shadelab.surfaces.report import build_report

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SECTIONS = ["gallery", "lobes", "realism", "cost", "simplification", "lossless", "equivalences", "methods"]
PLACEHOLDER = re.compile(r"^(|nan|none|null|todo|tbd|n/a|—|-|\?+|placeholder)$", re.IGNORECASE)
#: tables of the methods section that describe (formulas, citations) rather than measure
DESCRIPTIVE = {"Models", "Ways of computing xⁿ"}
NUMBER = re.compile(r"^[−-]?[\d,]*\.?\d+(e[+−-]?\d+)?$|^∞$")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    return build_report(None, out, quick=True)


def test_report_files(report):
    html = report.read_text(encoding="utf-8")
    for key in SECTIONS:
        assert f'<section id="{key}"' in html
    images = re.findall(r'<img src="([^"]+)"', html)
    assert len(images) > 40
    for src in images:
        assert (report.parent / src).stat().st_size > 500, src
    # nothing left beside the report from its temporary folder
    assert [p.name for p in report.parent.parent.iterdir()] == ["report"]
    # the objects the report left out of the garbage collector's passes are back in them
    assert gc.get_freeze_count() == 0


def _table(html: str, caption_start: str) -> list[list[str]]:
    """The body rows of the report table whose caption starts with ``caption_start`` (cells as text)."""
    i = html.index(f'<p class="caption">{caption_start}')
    body = html[html.index("<tbody>", i):html.index("</tbody>", i)]
    return [[re.sub(r"<[^>]+>", "", c).strip() for c in re.findall(r"<td>(.*?)</td>", tr, re.S)]
            for tr in re.findall(r"<tr>(.*?)</tr>", body, re.S)]


def test_the_report_names_the_cpu_its_timings_come_from(report):
    from shadelab.machine import cpu_model

    html = report.read_text(encoding="utf-8")
    cpu = dict(_table(html, "Machine and software"))["CPU"]
    assert cpu.startswith(cpu_model()) and "logical CPU" in cpu
    assert f"on {cpu}</p>" in html  # the header, beside the report's time
    if Path("/proc/cpuinfo").exists():  # the model's name, not the architecture
        name = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                    if ln.startswith("model name"))
        assert cpu.startswith(name)


def test_realism_rows_are_the_study_fits_rendered(report):
    """The realism table's numbers re-computed here from the shipped study's rows, by a separate path:
    the whole frame (the stage measures a crop around the spheres), the models built from the rows'
    JSON here, the metrics from compare_images."""
    import json

    import numpy as np

    from shadelab import get_model
    from shadelab.analysis.image_metrics import compare_images
    from shadelab.analysis.study.results import load_results, shipped_results
    from shadelab.illumination.material import Material
    from shadelab.models.measured import get_measured
    from shadelab.render import default_scene, raycast, shade_gbuffer

    html = report.read_text(encoding="utf-8")
    assignment = {r[0]: r[2] for r in _table(html, "The spheres&#39; materials")}
    assert list(assignment) == ["rough_red", "glossy_green", "mirror_blue"]  # broadest lobe first
    assert assignment["rough_red"] != assignment["mirror_blue"]
    rows = {r[0]: r for r in _table(html, "Realism in images")}
    assert len(rows) >= 8 and "torrance_sparrow" in rows and "blinn" in rows
    for r in rows.values():
        flip, flip99, de, de99 = (float(v) for v in r[1:5])
        assert 0.0 < flip <= flip99 <= 1.0 and 0.0 < de <= de99
        assert all(0.0 < float(v) < 1.0 for v in r[5:8])  # per sphere
    fits = [r for r in load_results(shipped_results())[0] if r["kind"] == "fit"]
    study = [r for r in fits if r["model"] == "ggx" and r["loss"] == fits[0]["loss"]]  # the stage's loss
    fit = {r["material"]: get_model("ggx", **json.loads(r["params"])) for r in study}
    scene = default_scene()
    g = raycast(scene, width=200, height=112)  # the quick report's size
    mask = np.isin(g.material_id, [g.materials.index(k) for k in assignment])
    base = scene.materials
    ref = shade_gbuffer(g, scene, {**base, **{k: Material(get_measured(m), base[k].ka) for k, m in assignment.items()}})
    img = shade_gbuffer(g, scene, {**base, **{k: Material(fit[m], base[k].ka) for k, m in assignment.items()}})
    floor = g.material_id == g.materials.index("floor")
    assert floor.sum() > 1000 and not (mask & floor).any()  # the mask leaves the floor out …
    np.testing.assert_array_equal(ref[floor], img[floor])  # … which is the same in both renders
    m = compare_images(ref, img, mask=mask)
    # ΔE2000 is per pixel: the crop does not change it; FLIP's exposures follow the frame's content
    assert float(rows["ggx"][3]) == pytest.approx(m["delta_e_ciede2000"], rel=2e-3)
    assert float(rows["ggx"][1]) == pytest.approx(m["flip"], rel=0.05)
    brdf = np.mean([r["err_ngan2005"] for r in study if r["material"] in assignment.values()])
    assert float(rows["ggx"][-1]) == pytest.approx(brdf, rel=1e-3)


def test_equivalences_table_shows_the_spread(report):
    rows = _table(report.read_text(encoding="utf-8"), "Fitted equivalences")
    assert len(rows) == 5  # quick: 5 exponents
    for r in rows:
        lo, hi = (float(v) for v in r[2].split(" (")[0].split(" … "))
        assert lo <= float(r[1]) <= hi and r[2].endswith("/6)")


def test_bad_output_is_one_error_line(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit) as exc:
        main(["analyze", "--quick", "-o", str(tmp_path / "file")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "not a folder" in err and len(err.strip().splitlines()) == 1


def _browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed")
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"CI must provide the system Chromium at {CHROMIUM} (.ci/run installs it)")
        pytest.skip(f"no system Chromium at {CHROMIUM} (Debian package 'chromium')")
    return sync_api


def test_report_in_chromium(report):
    sync_api = _browser()
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(report.as_uri())
        page.wait_for_load_state("load")
        # lazy images: scroll them all into view, then wait for each to decode
        page.evaluate("""async () => {
            for (const img of document.images) { img.loading = 'eager'; }
            await Promise.all([...document.images].map(i => i.decode().catch(() => null)));
        }""")
        broken = page.evaluate("[...document.images].filter(i => !(i.complete && i.naturalWidth > 0))"
                               ".map(i => i.getAttribute('src'))")
        assert broken == []
        tables = page.evaluate("""[...document.querySelectorAll('table')].map(t => ({
            caption: t.closest('.tablewrap').previousElementSibling.textContent,
            rows: [...t.querySelectorAll('tbody tr')].map(r => [...r.cells].map(c => c.textContent.trim()))}))""")
        browser.close()
    assert errors == []
    assert len(tables) >= 10
    for t in tables:
        assert t["rows"], f"empty table: {t['caption']}"
        cells = [c for row in t["rows"] for c in row]
        assert not [c for c in cells if PLACEHOLDER.match(c)], (t["caption"], cells)
        numeric = [c for c in cells if NUMBER.match(c.replace(" ", ""))]
        assert numeric or t["caption"] in DESCRIPTIVE, f"no numbers in table {t['caption']}"
    measured = [t for t in tables if t["caption"] not in DESCRIPTIVE]
    assert len(measured) >= 10


def test_cached_supersampled_pictures_are_render_itself(tmp_path):
    """The report's pictures shade one cached supersampled G-buffer per size; they must be what
    :func:`shadelab.render.render` gives for every model (here GGX and Blinn, 4 samples a pixel)."""
    import numpy as np

    from shadelab.render import default_scene, render
    from shadelab.surfaces.report.document import Context
    from shadelab.surfaces.report.stages import _render, scene_with

    ctx = Context(default_scene(), tmp_path, quick=False)
    assert ctx.scene.spp == 4
    for name in ("ggx", "blinn"):
        scene = scene_with(ctx.scene, name)
        mine = _render(ctx, scene, 48)
        np.testing.assert_allclose(mine, render(scene, width=48, height=27), rtol=1e-6, atol=1e-7)
    assert len([k for k in ctx.cache if k[0] == "supersampled"]) == 1  # cast once for both models


#: the forked child of the report, started in a fresh interpreter that has not run Numba's threads (this
#: test process may have, and then cannot fork one), its answers pickled to ``FOLDER/forked.pickle``
_FORK_SCRIPT = """
import pickle, sys
from pathlib import Path
from shadelab.surfaces.report import side
folder = Path(sys.argv[1])
assert side._fork_safe()
child = side.start(None, None, folder / "forked", True)
assert isinstance(child._proc, side._Forked)
got = {**{key: child.value(key) for key in side.SIDE_VALUES}, **{key: child.take(key) for key in side.SIDE_STAGES}}
child.close()
(folder / "forked.pickle").write_bytes(pickle.dumps(got))
"""


def test_stages_of_the_second_process_equal_the_in_process_ones(tmp_path):
    """The side stages drawn by the second process (the report's default) give the sections the stage
    gives in this process, whether the child is a fork or a fresh interpreter; a child that fails gives
    no answer and the report runs the stage itself."""
    import pickle
    import subprocess
    import sys

    from shadelab.render import default_scene
    from shadelab.surfaces.report import side, stages
    from shadelab.surfaces.report.document import Context, Section

    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one CPU: the report runs every stage itself")
    spawned = side.start(None, None, tmp_path / "spawned", quick=True, fork=False)
    assert spawned.running and isinstance(spawned._proc, subprocess.Popen)
    forker = subprocess.Popen([sys.executable, "-c", _FORK_SCRIPT, str(tmp_path)])
    here = Context(default_scene(), tmp_path / "here", quick=True)
    mine = {}
    for key in side.SIDE_STAGES:
        mine[key] = Section(key, dict((k, t) for k, t, _ in stages.STAGES)[key])
        getattr(stages, key)(here, mine[key])
    ours = stages._realism(here)
    assert forker.wait(timeout=300) == 0
    forked = pickle.loads((tmp_path / "forked.pickle").read_bytes())
    children = {"spawned": (spawned.take, spawned.value), "forked": (forked.get, forked.get)}
    for name, (take, value) in children.items():
        for key in side.SIDE_STAGES:
            got = take(key)
            assert got is not None, (name, key)
            section, _cache, (wall, cpu) = got
            assert [(b.kind, b.caption, b.columns, b.rows, b.src) for b in section.blocks] == \
                   [(b.kind, b.caption, b.columns, b.rows, b.src) for b in mine[key].blocks]
            for b in section.blocks:
                if b.kind == "figure":
                    assert (tmp_path / name / b.src).stat().st_size > 500
            assert wall > 0 and cpu > 0
        # the realism comparison the findings quote: the same renders and scores as computed here
        got = value("realism")
        assert got is not None, name
        theirs, (wall, cpu) = got
        assert wall > 0 and [(label, sc) for label, sc, _ in theirs["results"]] == \
               [(label, sc) for label, sc, _ in ours["results"]]
        for label, img in ours["renders"].items():
            np.testing.assert_array_equal(theirs["renders"][label], img)
        # the equivalences' fits: the same numbers
        got = value("equivalence_rows")
        assert got is not None, name
        assert got[0] == stages._equivalence_rows(here)
    assert spawned.take("gallery") is None and spawned.value("gallery") is None  # not a side stage or value
    spawned.close()
    broken = side.start(None, tmp_path / "no-such-scene.toml", tmp_path / "child", quick=True, fork=False)
    assert broken.take("lobes") is None and broken.value("realism") is None
    assert broken.value("equivalence_rows") is None
    assert side.Side(None).take("lobes") is None
    # a scene object alone cannot be given to a fresh interpreter: no child, the report runs the stages
    assert not side.start(default_scene(), None, tmp_path / "child", quick=True, fork=False).running


_AFTER_FLIP = """
import sys, numpy as np
from pathlib import Path
from shadelab.analysis import image_metrics
from shadelab.surfaces.report import side
assert side._fork_safe()
a = np.random.default_rng(0).random((24, 24, 3)) + 0.1
image_metrics.compare_images(a, 0.9 * a)
assert image_metrics.flip_has_run() and not side._fork_safe()
child = side.start(None, None, Path(sys.argv[1]), quick=True)
assert child.running and not isinstance(child._proc, side._Forked)  # a fresh interpreter
got = child.value("realism")
assert got is not None and got[0]["results"], got
child.close()
print("OK")
"""


def test_a_process_that_ran_flip_starts_a_fresh_interpreter_not_a_fork(tmp_path):
    """A fork of a process whose FLIP (OpenMP) has run would wait for ever in its own FLIP call: such a
    process (a notebook that compared images, then builds a report) gets a fresh interpreter instead."""
    import subprocess
    import sys

    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one CPU: the report runs every stage itself")
    proc = subprocess.run([sys.executable, "-c", _AFTER_FLIP, str(tmp_path)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("OK"), proc.stderr


def test_the_report_compiles_the_kernels_its_timings_use_and_draws_with_the_cached_ones(tmp_path, monkeypatch):
    """shade() gives fewer than AUTO_MIN_POINTS points to NumPy: the gallery's timings (one sample a pixel)
    shade the spheres that way and only the floor with a kernel, so the report compiles one kernel, not 21;
    its supersampled pictures take kernels only where the cache holds them, NumPy otherwise."""
    import shadelab.kernels
    from shadelab.illumination.shading import AUTO_MIN_POINTS
    from shadelab.render import default_scene
    from shadelab.surfaces.report import stages
    from shadelab.surfaces.report.document import Context

    scene = default_scene()
    for quick in (True, False):
        ctx = Context(scene, tmp_path, quick)
        assert stages._kernel_materials(ctx) == {"floor"}, quick
        g = stages._gbuffer(ctx, min(ctx.width, stages.GALLERY_WIDTH))
        for i, name in enumerate(g.materials):
            assert ((g.material_id == i).sum() >= AUTO_MIN_POINTS) == (name == "floor")
        assert {m.family.name for m in stages.report_models(scene, {"floor"})} == {"lambert"}
    ctx = Context(scene, tmp_path, False)
    pictures = stages._supersampled(ctx, stages.GALLERY_WIDTH)
    assert stages._materials_on_kernels(pictures) == set(scene.materials)  # 2 × 2 samples a pixel
    ggx = stages.scene_with(scene, "ggx")
    monkeypatch.setenv("SHADELAB_KERNEL_CACHE", str(tmp_path / "empty-cache"))
    assert stages._picture_backend(ctx, pictures, ggx) == "numpy"
    monkeypatch.setattr(shadelab.kernels, "uncompiled", lambda models, **kw: [])
    assert stages._picture_backend(ctx, pictures, ggx) == "auto"


def test_prepare_compiles_the_kernels_of_the_report_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from cli_run import run

    import shadelab.kernels
    from shadelab.models.registry import REGISTRY
    from shadelab.render import default_scene
    from shadelab.surfaces.report.stages import report_models

    models = report_models(default_scene())
    # every registered lobe model of the gallery, on the three spheres and the Lambert floor
    families = {m.family.name for m in models}
    assert {n for n, f in REGISTRY.items() if f.category != "diffuse" and not n.startswith("_")} <= families
    seen = []

    def fake_precompile(ms, dtype=np.float64, *, lights=2, workers=None):
        seen.append((len(ms), lights))
        return 7

    monkeypatch.setattr(shadelab.kernels, "precompile", fake_precompile)
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["analyze", "--prepare"], capsys)
    assert code == 0 and "compiled 7 kernels into the kernel cache" in out, (out, err)
    assert seen == [(len(models), len(default_scene().lights))]
    assert not any(tmp_path.iterdir())  # no report folder
