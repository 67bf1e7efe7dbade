"""The report's stages, in order. Each takes the shared :class:`Context` and fills its Section."""

from __future__ import annotations

import datetime as _dt
import io
import platform
import time
from importlib import metadata

import numpy as np

from shadelab.analysis import image_metrics
from shadelab.analysis.study.results import fits_by_model, fitted_model
from shadelab.errors import ShadelabError
from shadelab.illumination.material import Material
from shadelab.machine import cpu_summary
from shadelab.models.registry import REGISTRY, get_model
from shadelab.models.translation import has_lobe, translate
from shadelab.render import raycast, render, shade_gbuffer
from shadelab.surfaces import plots
from shadelab.surfaces.report.document import Block, code, fmt, link, table
from shadelab.surfaces.report.lossless import lossless

# --------------------------------------------------------------------------------------------------
# model translation: the default scene's Blinn spheres expressed in every registered model


def _specular_materials(scene):
    return [k for k, m in scene.materials.items() if has_lobe(m.model)]


def scene_with(scene, family_name: str, **options):
    """The scene with its specular materials translated into ``family_name`` (floor unchanged)."""
    return scene.with_model(family_name, **options)


def _render(ctx, scene, width=None):
    """A picture for the reader: anti-aliased with the scene's samples per pixel (1 in quick mode).

    The geometry of every model's picture is the same, so the supersampled G-buffer is ray cast once
    per size and kept in ``ctx.cache``; each picture is then :func:`render`'s own recipe on it (shade
    the √spp × √spp samples of each pixel, box filter) — ray casting was most of a picture's time.
    Per-vertex scenes (colours interpolated per mesh) go through :func:`render` itself."""
    w = width or ctx.width
    h = int(round(w * ctx.scene.height / ctx.scene.width))
    spp = 1 if ctx.quick else ctx.scene.spp
    if ctx.scene.shading != "pixel":
        return render(scene, width=w, height=h, spp=spp)
    k = int(round(np.sqrt(spp)))
    g = _supersampled(ctx, w)
    img = shade_gbuffer(g, ctx.scene, scene.materials, backend=_picture_backend(ctx, g, scene))
    return img.reshape(h, k, w, k, 3).mean(axis=(1, 3)).astype(np.float32) if k > 1 else img.astype(np.float32)


def _picture_backend(ctx, g, scene) -> str:
    """``"auto"`` (shade()'s choice: kernels for 4096 points or more) when the disk cache holds the kernels
    of ``scene``'s materials that would take them on the G-buffer ``g``, else ``"numpy"``: the gallery's 20
    pictures take ≈ 1 s more with NumPy, compiling their kernels ≈ 20 CPU-seconds (a cold cache;
    ``shadelab analyze --prepare``, run by ``make install``, compiles them). The same values either way
    (to 1e-12)."""
    from shadelab.kernels import uncompiled

    models = [scene.materials[name].model for name in _materials_on_kernels(g)]
    models = [m for m in models if getattr(m, "family", None) is not None]
    return "numpy" if uncompiled(models, lights=len(ctx.scene.lights)) else "auto"


def _materials_on_kernels(g) -> set:
    """The materials of the G-buffer ``g`` that ``shade`` gives to a compiled kernel: those with
    :data:`~shadelab.illumination.shading.AUTO_MIN_POINTS` pixels or more (fewer go to NumPy)."""
    from shadelab.illumination.shading import AUTO_MIN_POINTS

    counts = np.bincount(g.material_id[g.material_id >= 0], minlength=len(g.materials))
    return {g.materials[i] for i, c in enumerate(counts) if c >= AUTO_MIN_POINTS}


def _supersampled(ctx, width: int):
    """The G-buffer of :func:`_render`'s pictures at ``width``: √spp × √spp samples a pixel (one in quick
    mode), ray cast once and kept in ``ctx.cache``."""
    h = int(round(width * ctx.scene.height / ctx.scene.width))
    k = int(round(np.sqrt(1 if ctx.quick else ctx.scene.spp)))
    key = ("supersampled", width, h, k)
    if key not in ctx.cache:
        ctx.cache[key] = raycast(ctx.scene, width=width * k, height=h * k)
    return ctx.cache[key]


def _gbuffer(ctx, width: int):
    """The scene ray cast once at ``width`` (pixel centres, one sample a pixel), kept in ``ctx.cache``:
    the G-buffer of the timings, the difference images and the realism metrics."""
    h = int(round(width * ctx.scene.height / ctx.scene.width))
    key = ("gbuffer", width, h)
    if key not in ctx.cache:
        ctx.cache[key] = raycast(ctx.scene, width=width, height=h)
    return ctx.cache[key]


# --------------------------------------------------------------------------------------------------


def gallery(ctx, s):
    s.intro = ("The scene rendered with every registered model. The paper's Blinn spheres (n = 10, 100, 1000) "
               "are translated into each model: shared coefficients (kd, ks, n) carry over, exponents become "
               "roughness by α = √(2/(n+2)) (Walter et al. 2007); the floor keeps its Lambert material. "
               "The cheap forms replace xⁿ inside the Blinn model.")
    width = min(ctx.width, GALLERY_WIDTH)
    s.blocks.append(Block("heading", text="Classic, physically based and empirical models"))
    timings = []
    gbuf = _gbuffer(ctx, width)
    _compiled(ctx)
    for name, fam in REGISTRY.items():
        if fam.category == "diffuse" or name.startswith("_"):
            continue
        scene = scene_with(ctx.scene, name)
        img = _render(ctx, scene, width)  # also the warm-up: compiles the model's kernel
        # shading time of the G-buffer's pixels: median of 5 repeats (3 in quick mode) after the warm-up,
        # with its spread
        times = _repeat(lambda sc=scene: shade_gbuffer(gbuf, ctx.scene, sc.materials), REPEATS[ctx.quick])
        timings.append((name, *times))
        ctx.image(s, name, img, f"{name} — {fam.summary}")
    from shadelab.terms.power import SPEC_POWERS

    cheap = [k for k, v in SPEC_POWERS.items() if not v.exact]
    if cheap:
        # the cheap forms look alike at thumbnail size: show what they change, amplified, on one scale
        s.blocks.append(Block("heading", text="Cheap forms of xⁿ inside Blinn (5): difference from exact pow"))
        # the NumPy path: no kernel compilation per form for a picture (the cost section times them)
        exact = shade_gbuffer(gbuf, ctx.scene, scene_with(ctx.scene, "blinn", power="pow").materials, backend="numpy")
        diffs = {name: np.abs(shade_gbuffer(gbuf, ctx.scene, scene_with(ctx.scene, "blinn", power=name).materials,
                                            backend="numpy") - exact).mean(axis=-1) for name in cheap}
        vmax = max(0.05, float(np.percentile(np.concatenate([d.ravel() for d in diffs.values()]), 99.9)))
        for name, d in diffs.items():
            heat = image_metrics.with_colorbar(image_metrics.error_heatmap(d, vmax=vmax), vmax, "abs. difference")
            ctx.heatmap(s, f"blinn-{name}", heat, f"blinn, power = {name}: |render − exact| (max {d.max():.3g}, "
                        f"same scale 0 … {vmax:.3g} for every form). {SPEC_POWERS[name].summary}")
    ctx.cache["gallery_timings"] = timings
    ctx.cache["gallery_pixels"] = int(gbuf.mask.sum())


#: the gallery's pictures are at most this wide (pixels)
GALLERY_WIDTH = 384
#: timing repeats of the gallery's shading (full report, quick report)
REPEATS = {False: 5, True: 3}


def _repeat(fn, k: int) -> tuple[float, float, float]:
    """Median, min and max seconds of ``k`` calls of ``fn`` (the caller has warmed it up)."""
    ts = []
    for _ in range(k):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(min(ts)), float(max(ts))


def lobes(ctx, s):
    s.intro = ("Specular lobes of each model family for the default scene's glossy material, viewed in the plane "
               "of incidence (cosine-weighted, luminance). Diffuse terms are set to zero here so the lobe shapes "
               "are visible.")
    base = ctx.scene.materials[_specular_materials(ctx.scene)[1 if len(_specular_materials(ctx.scene)) > 1 else 0]]
    groups = {
        "paper": ["phong", "blinn", "phong_normalized", "blinn_normalized"],
        "physical": [n for n, f in REGISTRY.items() if f.category == "physical"],
        "empirical": [n for n, f in REGISTRY.items() if f.category == "empirical"],
    }
    chosen = {}
    for group, names in groups.items():
        models = {}
        for name in names:
            m = translate(base.model, name)
            if "kd" in m.values:
                m = m.replace(kd=0.0)
            models[name] = (name, m)
        if not models:
            continue
        chosen.update(models)
        ctx.figure(s, f"polar-{group}", plots.to_png(plots.polar_lobes(models, cosine_weighted=True)),
                   f"{group} models: f·cosθ in the plane of incidence at four viewing angles")
    # --quick: the 3D lobe and the slice of the reference model only
    for name in ("torrance_sparrow",) if ctx.quick else ("blinn_normalized", "torrance_sparrow", "ggx"):
        if name in chosen:
            m = chosen[name][1]
            ctx.figure(s, f"3d-{name}", plots.to_png(plots.lobe_3d(m, 45.0, n_theta=32 if ctx.quick else 48)),
                       f"{name}: 3D lobe, viewer at 45°")
            ctx.figure(s, f"slice-{name}", plots.to_png(plots.half_diff_slice(m, 60 if ctx.quick else 90)),
                       f"{name}: the θh × θd slice at φd = 90°")
    try:
        from shadelab.analysis.validation import directional_albedo
    except ImportError:
        return
    thetas = np.radians(np.linspace(0, 89, 12 if ctx.quick else 30))
    curves = {}
    for name, (_, m) in chosen.items():
        k = 24 if ctx.quick else 48
        curves[name] = (name, thetas, plots.luminance(directional_albedo(m, thetas, n_theta=k, n_phi=k)))
    ctx.figure(s, "albedo", plots.to_png(plots.albedo_curves(curves, "Directional albedo of the specular lobes")),
               "Directional albedo ρ(θ) = ∫ f cosθ' dω' by quadrature (luminance), specular terms only")


def cost(ctx, s):
    from shadelab.analysis.opcount import WEIGHTS, count_model, count_ops
    from shadelab.terms.power import SPEC_POWERS

    s.intro = ("Exact operation counts from tracing each model's formula (the same code the renderer runs), per "
               "light and one evaluation of three colour channels with shared work counted once; weighted cost in "
               "add-equivalents (weights: " + ", ".join(f"{k} {v}" for k, v in WEIGHTS.items()) + ").")
    rows = []
    for name in REGISTRY:
        c = count_model(get_model(name))
        r = c.row()
        rows.append([name, r["add"], r["mul"], r["div"], r["sqrt"], r["exp"] + r["log"] + r["pow"], r["trig"]
                     + r["special"], r["cmp"] + r["select"], c.total, c.weighted])
    table(s, "Operations per light and pixel (RGB), from the op-counting tracer", [
        "model", "add", "mul", "div", "sqrt", "exp/log/pow", "trig/erf", "cmp/select", "total", "weighted"], rows)
    # the n of the plot hold the table's n, so each count is traced once (a trace is pure Python);
    # --quick: 12 points a line instead of 40 (the table's numbers are the same)
    table_ns = (1, 10, 100, 1000)
    ns = np.unique(np.concatenate([np.round(np.geomspace(1, 1000, 12 if ctx.quick else 40)), table_ns]).astype(int))
    series, counts = {}, {}
    for name, sp in SPEC_POWERS.items():
        counts[name] = {int(k): count_ops(lambda x, n, fn=sp.fn: fn(x, n), [0.9], [float(k)]).weighted for k in ns}
        series[name] = (ns, [counts[name][int(k)] for k in ns])
    styles = {k: "-" if v.exact else "--" for k, v in SPEC_POWERS.items()}
    # at most 8 lines a panel: the exact ways, then the cheap forms in catalogue order, 8 at a time
    exact = {k: v for k, v in series.items() if SPEC_POWERS[k].exact}
    cheap = [k for k in series if not SPEC_POWERS[k].exact]
    groups = {"exact ways": exact}
    for i in range(0, len(cheap), 8):
        groups[f"cheap forms ({i // 8 + 1})"] = {k: series[k] for k in cheap[i:i + 8]}
    ctx.figure(s, "cost-vs-n", plots.to_png(plots.faceted_lines(
        groups, "exponent n", "weighted cost", "Cost of xⁿ versus n (add-equivalents; solid: exact, dashed: cheap)",
        logx=True, logy=True, styles=styles)), "Operation cost of each way of computing xⁿ, n = 1..1000 (panels "
               "share their axes)")
    table(s, "Cost of xⁿ at selected n (weighted add-equivalents)", ["method"] + [f"n={k}" for k in table_ns],
          [[name] + [counts[name][k] for k in table_ns] for name in SPEC_POWERS])
    timings = ctx.cache.get("gallery_timings")
    if timings:
        pixels = ctx.cache["gallery_pixels"]
        table(s, "Measured shading time of the gallery scene's object pixels (G-buffer ray cast once; median of "
                 f"{REPEATS[ctx.quick]} repeats after a warm-up render, min–max beside it)",
              ["model", "ms (median)", "ms min", "ms max", "Mpixel/s"],
              [[n, 1e3 * t, 1e3 * lo, 1e3 * hi, pixels / t / 1e6] for n, t, lo, hi in timings])


#: Measured materials of the shipped model study that stand in for the scene's specular materials,
#: from matte to glossy (the scene's materials are matched in the order of their lobe width):
#: silver-metallic-paint2 has the broadest lobe of the study (fitted Blinn n′ ≈ 28), purple-paint a
#: middle one (n′ ≈ 500) on which the study's image scores spread most (FLIP 0.20 … 0.51 over the
#: models), blue-acrylic one of the sharpest (n′ ≈ 1700), a dielectric with the mirror sphere's colour.
#: Not chosen: the metallic materials whose image every model misses alike (gold-metallic-paint3,
#: hematite, alum-bronze, color-changing-paint1: FLIP ≥ 0.63 for every model), which would tell models
#: apart no better than noise; the section states them from the study.
REALISM_MATERIALS = ("silver-metallic-paint2", "purple-paint", "blue-acrylic")
#: The realism metrics are taken at this width at most: the size the report shows its renders at
#: (figure.render in the template), and HDR-FLIP costs ~1 s per 320 × 180 frame on one core.
REALISM_WIDTH = 320


def _study_rows(ctx) -> list[dict]:
    """The rows of the shipped study results (:func:`shadelab.analysis.study.results.load_results`), or []."""
    if "study_rows" not in ctx.cache:
        from shadelab.analysis.study.results import load_results, shipped_results

        path = shipped_results()
        ctx.cache["study_rows"] = load_results(path)[0] if path.exists() else []
    return ctx.cache["study_rows"]


def _lobe_order(scene) -> list[str]:
    """The scene's specular materials from the broadest lobe to the sharpest (by the Blinn exponent
    each translates to)."""
    return sorted(_specular_materials(scene), key=lambda k: translate(scene.materials[k].model, "blinn").params()["n"])


def realism_assignment(scene) -> dict[str, str]:
    """{scene material: measured material}: :data:`REALISM_MATERIALS` spread over the scene's
    specular materials, broadest lobe to the matte end."""
    keys = _lobe_order(scene)
    k, m = len(keys), len(REALISM_MATERIALS)
    return {key: REALISM_MATERIALS[0 if k == 1 else round(i * (m - 1) / (k - 1))] for i, key in enumerate(keys)}


def _realism_setup(ctx):
    """G-buffer at the realism width, the spheres' mask and the crop around them (cached)."""
    if "realism_setup" not in ctx.cache:
        g = _gbuffer(ctx, min(ctx.width, REALISM_WIDTH))
        keys = _specular_materials(ctx.scene)
        mask = np.isin(g.material_id, [g.materials.index(k) for k in keys])
        # the crop: the objects' bounding box and FLIP's margin (its filters see that far past the
        # objects' edges); the comparison is made on the objects' region, FLIP's exposures chosen from it
        ys, xs = np.nonzero(mask)
        e = image_metrics.FLIP_MARGIN
        crop = (slice(max(0, ys.min() - e), ys.max() + 1 + e), slice(max(0, xs.min() - e), xs.max() + 1 + e))
        ctx.cache["realism_setup"] = (g, mask, crop)
    return ctx.cache["realism_setup"]


def realism_images(ctx, assignment, fits) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The reference render (the scene's specular materials replaced by measured materials) and one
    render per model label of ``fits`` with its study fit to each material, on one G-buffer.

    NumPy shades them (``backend="numpy"``, the reference path): each model's fit has parameters of its
    own, whose kernel would be compiled for a render of a few thousand pixels; and so the report's second
    process, which computes this, loads no compiler at all."""
    from shadelab.models.measured import get_measured

    g, _, _ = _realism_setup(ctx)
    base = ctx.scene.materials
    ref = {**base, **{k: Material(get_measured(m), base[k].ka) for k, m in assignment.items()}}
    reference = shade_gbuffer(g, ctx.scene, ref, backend="numpy")
    renders = {}
    for label, per in fits.items():
        mats = {**base, **{k: Material(fitted_model(per[m]), base[k].ka) for k, m in assignment.items()}}
        renders[label] = shade_gbuffer(g, ctx.scene, mats, backend="numpy")
    return reference, renders


def realism_scores(maps, image, mask, object_masks) -> tuple[dict, np.ndarray]:
    """Mean and 99th percentile of HDR-FLIP and ΔE2000 over ``mask``, the mean FLIP per object mask,
    and the FLIP map, against the reference of ``maps`` (:class:`~shadelab.analysis.image_metrics.ObjectMaps`
    of ``mask``; white level: the reference's maximum over the mask)."""
    fmap, de = maps(image)
    out = {"flip": float(np.mean(fmap[mask])), "flip_p99": float(np.percentile(fmap[mask], 99)),
           "delta_e": float(np.mean(de[mask])), "delta_e_p99": float(np.percentile(de[mask], 99)),
           "objects": {k: float(fmap[om].mean()) for k, om in object_masks.items()}}
    return out, fmap


def _realism(ctx) -> dict:
    """The realism comparison of the report, computed once (the findings quote it): the assignment of
    measured materials, the study fits used and the models left out, the renders and the scores
    sorted by mean FLIP. ``{"skip": reason}`` when it cannot be made."""
    if "realism" in ctx.cache:
        return ctx.cache["realism"]
    beside = ctx.from_side("realism")  # computed by the report's second process meanwhile
    if beside is not None:
        ctx.cache["realism"] = beside
        return beside
    fits = fits_by_model(_study_rows(ctx))
    assignment = realism_assignment(ctx.scene)
    needed = set(assignment.values())
    missing = {label: sorted(needed - set(per)) for label, per in fits.items() if not needed <= set(per)}
    fits = {label: per for label, per in fits.items() if label not in missing}
    if not assignment:
        out = {"skip": "This section is left out: the scene has no material with a specular lobe."}
    elif not fits and not missing:
        out = {"skip": "This section is left out: no model study results are installed (<code>make study</code>), "
                       "so no model has fitted parameters."}
    elif not fits:
        out = {"skip": "This section is left out: no model of the installed study was fitted to all of "
                       f"{', '.join(sorted(needed))}."}
    else:
        g, mask, crop = _realism_setup(ctx)
        reference, renders = realism_images(ctx, assignment, fits)
        objects = {k: (g.material_id == g.materials.index(k))[crop] for k in assignment}
        results, maps = [], image_metrics.ObjectMaps(reference[crop], mask[crop])
        for label, img in renders.items():
            sc, fmap = realism_scores(maps, img[crop], mask[crop], objects)
            sc["brdf"] = float(np.mean([fits[label][m][f"err_{fits[label][m]['loss']}"] for m in assignment.values()]))
            results.append((label, sc, fmap))
        results.sort(key=lambda r: r[1]["flip"])
        out = {"assignment": assignment, "fits": fits, "missing": missing, "reference": reference,
               "renders": renders, "results": results, "mask": mask, "crop": crop,
               "loss": next(iter(next(iter(fits.values())).values()))["loss"]}
    ctx.cache["realism"] = out
    return out


def realism(ctx, s):
    s.intro = ("The default scene's spheres rendered with <b>measured</b> materials (MERL, through their neural fits, "
               "<code>shadelab.models.measured</code>) as the reference, and each model of the model study rendered "
               "with the parameters the study fitted to the same material (see <a href='#study'>Measured "
               "materials</a>): nothing is fitted here. Torrance–Sparrow is one model among the others here, not "
               "the truth. HDR-FLIP (Andersson et al. 2021) and CIEDE2000 ΔE (on the reference's white) are taken "
               "over the spheres' pixels only (the G-buffer's mask: the floor keeps its Lambert material and is the "
               "same in every render), at the size the images are shown; mean and 99th percentile, and the mean "
               "FLIP of each sphere, since each holds another material. Same ambient term and lights on both sides.")
    r = _realism(ctx)
    if "skip" in r:
        s.blocks.append(Block("text", text=r["skip"]))
        return
    assignment, fits, results, crop = r["assignment"], r["fits"], r["results"], r["crop"]
    table(s, "The spheres' materials: the scene's Blinn material and the measured material in its place, with the "
             "study's Blinn fit to it (matte to glossy)", ["sphere", "scene n", "measured material",
                                                           "study Blinn n′", "study Blinn ks (mean)"],
          [[k, translate(ctx.scene.materials[k].model, "blinn").params()["n"], m,
            json_params(fits, "blinn", m, "n"), json_params(fits, "blinn", m, "ks")]
           for k, m in assignment.items()])
    missed = _missed_by_all(_study_rows(ctx))
    if missed:
        s.blocks.append(Block("text", text="Not used here: the study's materials whose image every model misses alike "
                                           "(the best model's study FLIP ≥ 0.6): " + ", ".join(
                                               f"{m} ({f:.2f})" for m, f in missed) + "."))
    loss = r["loss"]
    table(s, "Realism in images against the measured materials (sorted by mean FLIP over the spheres; lower is "
             f"better). The last column: the study's fitted BRDF error ({LOSS_TITLES.get(loss, loss)}), mean over "
             "the three materials",
          ["model", "FLIP mean", "FLIP p99", "ΔE2000 mean", "ΔE2000 p99",
           *[f"FLIP {m}" for m in assignment.values()], "BRDF error (study)"],
          [[_short(label), sc["flip"], sc["flip_p99"], sc["delta_e"], sc["delta_e_p99"],
            *[sc["objects"][k] for k in assignment], sc["brdf"]] for label, sc, _ in results])
    if r["missing"]:
        s.blocks.append(Block("text", text="Left out (no study fit to every material here): " + "; ".join(
            f"{label} (none for {', '.join(ms)})" for label, ms in r["missing"].items()) + "."))
    # one absolute scale for every map of the table: the largest 99th percentile of FLIP, rounded up
    vmax = float(np.ceil(max(sc["flip_p99"] for _, sc, _ in results) * 10.0) / 10.0) or 1.0
    cm = r["mask"][crop]
    ctx.image(s, "reference", r["reference"][crop], "reference: " + ", ".join(
        f"{k} → measured {m}" for k, m in assignment.items()))
    for label, sc, fmap in results:
        name = _short(label)
        ctx.image(s, name, r["renders"][label][crop], f"{label}, the study's fits")
        ctx.heatmap(s, f"{name}-flip", image_metrics.with_colorbar(
            image_metrics.error_heatmap(np.where(cm, fmap, 0.0), vmax=vmax), vmax, "FLIP"),
            f"{name}: FLIP over the spheres (mean {sc['flip']:.3f}; one scale 0 … {vmax:g} for every model of "
            "this table; the floor, not measured, is black)")


def _missed_by_all(rows, level: float = 0.6) -> list[tuple[str, float]]:
    """(material, best model's study FLIP) for the materials on which every model's FLIP is ≥ ``level``."""
    best: dict[str, float] = {}
    for per in fits_by_model(rows).values():
        for m, r in per.items():
            best[m] = min(best.get(m, np.inf), float(r["flip"]))
    return sorted(((m, f) for m, f in best.items() if f >= level), key=lambda t: t[1])


def json_params(fits, label: str, material: str, key: str) -> float:
    """A fitted parameter of the study row ``fits[label][material]`` (mean over channels), or NaN."""
    import json

    row = fits.get(label, {}).get(material)
    if row is None:
        return float("nan")
    return float(np.mean(json.loads(row["params"])[key]))


def simplification(ctx, s):
    from shadelab.analysis import search as sr

    n_range = (10.0, 1000.0)
    s.intro = ("The paper's open problem: cheaper forms of xⁿ that stay realistic. The automated search fits "
               "parametric families (coefficients as functions of n, minimax and least squares) and enumerates "
               "small expression trees over +, −, ×, ÷, max and squaring; every candidate is a real formula, "
               "traced for its exact cost and compiled for its speed. The Pareto front (weighted cost against "
               f"maximum error over n = {n_range[0]:g}..{n_range[1]:g}) is drawn with every published cheap form. "
               "The report runs the quick search (the same n-range and scoring, fewer families); "
               "<code>shadelab simplify</code> runs the full one.")
    result = _search(ctx)
    path = ctx.images / "simplification-front.png"
    sr.plot_front(result, path)
    s.blocks.append(Block("figure", caption="Pareto front of the search with the published forms (labelled)",
                          src=f"images/{path.name}"))
    def anchor(c):
        return "code-" + sr.function_name(c.name)

    table(s, "The front (non-dominated candidates by increasing cost; each name links to its full formula and C code "
             "below)", ["form", "origin", "weighted cost", "ops", "max error", "RMSE"],
          [[link(c.name, anchor(c)), c.source, c.weight, c.ops, c.max_err, c.rmse] for c in result.front])
    bad = [r["published"] for r in result.comparison if r["verdict"].startswith("does NOT")]
    table(s, "Each published form against the best front member at no more than its cost",
          ["published form", "weighted cost", "max error", "verdict", "front form", "its cost", "its max error"],
          [[r["published"], r["weight"], r["max_err"], r["verdict"], r["front"] or "—", r["front_weight"],
            r["front_max_err"]] for r in result.comparison])
    s.blocks.append(Block("text", text=(
        "The front matches or dominates every published form at that form's cost." if not bad else
        "The front does <b>not</b> match or dominate these published forms at their cost: " + ", ".join(bad) + ".")))
    budgets = (5, 8, 10, 12, 16, 20)
    rec = []
    for b in budgets:
        ok = [c for c in result.front if c.weight <= b]
        if ok:
            best = min(ok, key=lambda c: c.max_err)
            rec.append([b, link(best.name, anchor(best)), best.weight, best.max_err])
    table(s, "Recommended form per cost budget (weighted add-equivalents; pow alone costs 20). The issue's goals: "
             "max error ≤ 1e-3 over n = 10..1000 at cost ≤ 12, ≤ 1e-4 at cost ≤ 16",
          ["budget", "form", "cost", "max error"], rec)
    for c in result.front:
        if c.name == "pow":
            continue
        try:
            src = sr.emit(c.fn, "c", name=sr.function_name(c.name), doc=[f"{c.name}: {c.expr}"])
        except ShadelabError as exc:
            src = f"/* {c.name}: {c.expr}\n   (no C source: {exc}) */"
        code(s, anchor(c), f"{c.name} — weighted cost {c.weight:g}, max error {c.max_err!r} over n = "
             f"{n_range[0]:g}..{n_range[1]:g}", src)
    if ctx.quick:
        # each form is compiled for its timing (≈ 0.5 s apiece): the quick report leaves that out
        s.blocks.append(Block("text", text="Measured speed: left out of the quick report (each form is compiled "
                                           "for its timing); the full report and <code>shadelab simplify</code> "
                                           "measure it."))
        return
    forms, models = _speed_models(ctx)
    rows = sr.speedups(forms, models=models)
    table(s, "Measured speed: the compiled BRDF of the n = 100 sphere (formula (5), one light, one channel) with "
             "each form as its power; median of 5 timings of 65,536 evaluations after a warm-up, [min, max] in "
             "brackets; the exact form timed before and after the others (10 timings). The images of every front "
             "form are in <a href='#lossless'>Visually lossless</a>",
          ["form", "weighted cost", "max error", "compiled BRDF ns/eval", "speedup over pow"],
          [[r["name"], r["weight"], r["max_err"],
            f"{r['fcos_ns']:.3g} [{r['fcos_ns_min']:.3g}, {r['fcos_ns_max']:.3g}]",
            f"{r['speedup']:.2f}× [{r['speedup_low']:.2f}, {r['speedup_high']:.2f}]"] for r in rows])


#: the whole-BRDF searches shipped with the package (``make brdf-front``), in the report's order
BRDF_TARGETS = {"ggx": "GGX", "cook_torrance": "Cook–Torrance", "torrance_sparrow": "Torrance–Sparrow"}


def _whole_brdf_results() -> dict:
    """The shipped whole-BRDF fronts (``make brdf-front`` writes them with ``shadelab simplify --target T``):
    target → its rows, its text report and its plot; targets without shipped results are left out."""
    import csv
    from importlib import resources

    out = {}
    for target in BRDF_TARGETS:
        folder = resources.files("shadelab") / "data" / "brdf_front" / target
        try:
            rows = list(csv.DictReader(io.StringIO(folder.joinpath("brdf_front.csv").read_text(encoding="utf-8"))))
            text = folder.joinpath("brdf_front.txt").read_text(encoding="utf-8")
            png = folder.joinpath("brdf_front.png").read_bytes()
        except (FileNotFoundError, OSError):
            continue
        out[target] = {"rows": rows, "text": text, "png": png}
    return out


def whole_brdf(ctx, s):
    s.intro = ("Real-time renderers simplify whole physically based BRDFs term by term: the distribution D, the "
               "visibility (masking) V and the Fresnel F. Every combination of the catalogued approximations "
               "(shadelab.terms.approx, each with its measured error) is a formula with its traced cost; its realism "
               "is the mean relative cosine-weighted L2 against measured materials with the exact model's fitted "
               "parameters substituted (an engine swaps a term under an artist's material). The engines' choices "
               "are marked.")
    results = _whole_brdf_results()
    if not results:
        s.blocks.append(Block("text", text="No whole-BRDF results are shipped with this installation: run <code>make "
                                           "brdf-front</code> or <code>shadelab simplify --target ggx</code>."))
        return
    for target, res in results.items():
        name = BRDF_TARGETS[target]
        ctx.figure(s, f"{target}-front", res["png"],
                   f"Whole-BRDF simplification of {name}: cost against realism, engines labelled")
        rows = res["rows"]
        table(s, f"Every combination (D, V, F) for {name}, by weighted cost (the shipped run; its header below)",
              ["D", "V", "F", "ops", "weighted cost", "ns/eval", "realism error", "error vs exact", "engine"],
              [[r["d"], r["v"], r["f"], int(r["ops"]), float(r["weight"]), float(r["ns_per_eval"]),
                float(r["realism_err"]), float(r["exact_err"]), r["engine"] or "no engine"]
               for r in sorted(rows, key=lambda r: float(r["weight"]))])
        head, _, rest = res["text"].partition("\n")
        rec = rest[rest.find("recommended per cost budget"):] if "recommended per cost budget" in rest else ""
        code(s, f"whole-brdf-run-{target}", f"The shipped run for {name}: {head}", rec or res["text"])


def _brdf_finding(name: str, rows: list) -> str:
    """One line of the findings for a whole-BRDF front: the exact form, the front, the engines' choices."""
    rows = sorted(rows, key=lambda r: float(r["weight"]))
    exact = next((r for r in rows if float(r["exact_err"]) == 0.0), rows[-1])
    engines = "; ".join(f"{r['engine']} ({r['d']} + {r['v']} + {r['f']}: cost {float(r['weight']):g}, error "
                        f"{float(r['realism_err']):.3g})" for r in rows if r["engine"])
    front, best = [], np.inf
    for r in rows:
        if float(r["realism_err"]) < best:
            best = float(r["realism_err"])
            front.append(r)
    return (f"{name}: exact {exact['d']} + {exact['v']} + {exact['f']} costs {float(exact['weight']):g} at "
            f"{float(exact['realism_err']):.3g}; the front: "
            + " → ".join(f"{r['d']} + {r['v']} + {r['f']} ({float(r['weight']):g}, {float(r['realism_err']):.3g})"
                         for r in front)
            + (f". Engines: {engines}" if engines else ""))


#: the lobe grids of the equivalences' fits (radial = azimuthal samples), the reported one and the second
#: one of the spread, by ``ctx.quick``
EQUIVALENCE_GRIDS = {True: (8, 6), False: (12, 8)}


def _equivalence_rows(ctx) -> list[dict]:
    """The fitted equivalences the equivalences stage shows (:func:`~shadelab.analysis.equivalences.
    equivalence_table`), computed once: by the report's second process meanwhile (their fits are most of
    the stage; the figure and the table are drawn here), or here."""
    if "equivalence_rows" not in ctx.cache:
        beside = ctx.from_side("equivalence_rows")
        if beside is None:
            from shadelab.analysis.equivalences import equivalence_table

            size, other = EQUIVALENCE_GRIDS[ctx.quick]
            beside = equivalence_table(np.geomspace(1, 1000, 5 if ctx.quick else 10), starts=3, n_radial=size,
                                       n_azimuth=size, grids=[(other, other)])
        ctx.cache["equivalence_rows"] = beside
    return ctx.cache["equivalence_rows"]


def equivalences(ctx, s):
    from shadelab.analysis.equivalences import SPREAD_TOL, plot_equivalences

    s.intro = ("Equivalent exponents and roughness derived from fits, not assumed: the Blinn–Phong exponent n′ "
               "that best matches a normalised Phong lobe of exponent n, and the Beckmann α that best matches a "
               "normalised Blinn–Phong lobe, compared with the rules n′ ≈ 4n and α = √(2/(n+2)) (Walter et al. "
               "2007). Each fit runs from 3 starts (the naive guess and 2 random ones) on 2 lobe grids; the value "
               "is the best start on the first grid, the range beside it the smallest and largest fitted value "
               f"over the starts that reached their grid's optimum (loss within {100 * SPREAD_TOL:g} %), "
               "drawn as error bars.")
    size, other = EQUIVALENCE_GRIDS[ctx.quick]
    rows = _equivalence_rows(ctx)
    ctx.cache["equivalences"] = rows

    def spread(r, key):
        return f"{fmt(r[key + '_lo'])} … {fmt(r[key + '_hi'])} ({r[key + '_starts']})"

    ctx.figure(s, "curves", plots.to_png(plot_equivalences(rows)),
               "Fitted equivalences over n = 1..1000; error bars: the spread over 3 starts × 2 grids")
    table(s, f"Fitted equivalences (grids {size}² and {other}² per incidence angle; the spread's count: starts at "
             "the optimum / all)",
          ["n", "Blinn n′ (fit)", "n′ spread", "4n", "n′/n", "α (fit to Blinn)", "α spread", "√(2/(n+2))",
           "α fit / rule", "α (fit to Phong)", "α spread (Phong)"],
          [[r["n"], r["blinn_fit"], spread(r, "blinn"), r["blinn_rule"], r["blinn_ratio"], r["alpha_fit"],
            spread(r, "alpha"), r["alpha_rule"], r["alpha_fit"] / r["alpha_rule"], r["alpha_phong_fit"],
            spread(r, "alpha_phong")] for r in rows])


def methods(ctx, s):
    s.intro = "Every model in the registry with its formula and citation, and the machine the numbers come from."
    rows = [[name, f.category, f.summary, f.citation] for name, f in REGISTRY.items()]
    table(s, "Models", ["model", "category", "formula", "citation"], rows, wrap=True)
    from shadelab.terms.power import SPEC_POWERS

    table(s, "Ways of computing xⁿ", ["name", "exact", "summary"],
          [[k, v.exact, v.summary] for k, v in SPEC_POWERS.items()], wrap=True)
    versions = []
    for pkg in ("shadelab", "numpy", "scipy", "numba", "matplotlib", "scikit-image", "flip-evaluator"):
        try:
            versions.append([pkg, metadata.version(pkg)])
        except metadata.PackageNotFoundError:
            versions.append([pkg, "not installed"])
    table(s, "Machine and software", ["item", "value"], [
        ["date", _dt.date.today().isoformat()], ["platform", platform.platform()],
        ["CPU", cpu_summary()],
        ["python", platform.python_version()], *versions])
    times = ctx.cache.get("stage_seconds", [])
    if times:
        table(s, "Time per stage of this report (the methods stage excluded; CPU: the stage's process, all threads — "
                 "on a shared machine wall time grows with the load; load average at the end "
                 f"{_load()}). Stages marked “second process” ran beside the others, at a lower priority, so the "
                 "sum exceeds the report's time",
              ["stage", "wall seconds", "CPU seconds"],
              [*times, ["all stages", sum(t[1] for t in times), sum(t[2] for t in times)]])


def _load() -> str:
    """The 1-minute load average, or 'n/a' where the platform has none."""
    import os

    try:
        return f"{os.getloadavg()[0]:.2f}"
    except (AttributeError, OSError):
        return "n/a"


# --------------------------------------------------------------------------------------------------
# the model study on measured materials, and the findings that open the report


def _study(ctx):
    """The study's summary (:func:`shadelab.analysis.study.summary`) of the shipped results file, or None."""
    if "study" not in ctx.cache:
        from shadelab.analysis.study.results import shipped_results
        from shadelab.analysis.study.summary import summary

        path = shipped_results()
        ctx.cache["study"] = summary(path, literature=False) if path.exists() else None
    return ctx.cache["study"]


def _search(ctx):
    """The xⁿ search of the report: the quick search (same n-range and scoring as the full one, fewer
    families; the full search is ``shadelab simplify``)."""
    if "search" not in ctx.cache:
        from shadelab.analysis import search as sr

        t0 = time.perf_counter()
        ctx.cache["search"] = sr.search((10.0, 1000.0), seed=0, quick=True)
        ctx.cache["search_seconds"] = time.perf_counter() - t0
    return ctx.cache["search"]


LOSS_TITLES = {"ngan2005": "Ngan 2005 cosine-weighted L2", "low2012_e2": "Löw 2012 E2 (log)"}


def study(ctx, s):
    st = _study(ctx)
    s.intro = ("Lighting models of the registry with a specular lobe (each with a Lambertian diffuse term, as Ngan "
               "et al. 2005 did) fitted to measured MERL materials (their neural fits, Sztrajman et al. 2021; "
               "<code>shadelab study</code> runs every lobed model on all 100 under two losses; the results file "
               "named below says which models, materials and losses it holds), then scored in image space "
               "(HDR-FLIP and ΔE<sub>ITP</sub> of a sphere "
               "under a fixed light rig, over the sphere's pixels). Torrance–Sparrow is one model among the others "
               "here, not the truth. See docs/study.md for the exact losses and sampling.")
    if st is None:
        s.blocks.append(Block("text", text="No study results are shipped with this installation: run "
                                           "<code>make study</code> (or <code>shadelab study</code>)."))
        return
    meta = st["meta"]
    s.blocks.append(Block("text", text=f"Results file: generated by <code>{meta.get('command', '?')}</code> on "
                                       f"{meta.get('date', '?')} ({meta.get('cpu', '?')}, {meta.get('workers', '?')} "
                                       f"workers)."))
    for loss in st["losses"]:
        title = LOSS_TITLES.get(loss, loss)
        s.blocks.append(Block("heading", text=f"Ranking under {title}"))
        table(s, f"Models by mean fitted error over the materials ({title}; lower is better), with the image scores "
                 "of the same fits", ["model", "materials", "mean", "median", "25 %", "75 %", "FLIP", "ΔE_ITP"],
              [[r["model"], r["materials"], r["mean"], r["median"], r["p25"], r["p75"], r["flip"], r["delta_e_itp"]]
               for r in st["ranking"][loss]])
        table(s, f"The paper's question ({title}): does b fit the measured materials better than a?",
              ["question", "a", "b", "materials", "b better on", "median err_b / err_a"],
              [[r["question"], r["a"], r["b"], r["materials"], r["b_better"], r["median_ratio_b_over_a"]]
               for r in st["paper"][loss]])
        if loss in st["cost_png"]:
            ctx.figure(s, f"cost-{loss}", st["cost_png"][loss],
                       f"Median fitted error ({title}) against operations per evaluation; the Pareto front of models "
                       "(the most realism per operation) is marked")
        ctx.figure(s, f"heatmap-{loss}", st["heatmap_png"][loss], f"log10 error per material and model ({title})")
    if st["errors"]:
        table(s, "Tasks that failed (recorded, not retried)", ["task", "error"],
              [[r.get("task", r.get("model", "?")), str(r["error"])[:120]] for r in st["errors"]])


def _short(model: str) -> str:
    """A study row's model name without its options (``cook_torrance[fresnel=…]`` → ``cook_torrance``)."""
    return model.split("[")[0]


def _rank_disagreements(rows) -> list[tuple[str, int, int]]:
    """Models whose rank by FLIP differs from their rank by the BRDF loss by 3 places or more."""
    by_loss = [r["model"] for r in rows]
    by_flip = [r["model"] for r in sorted(rows, key=lambda r: r["flip"])]
    out = []
    for m in by_loss:
        a, b = by_loss.index(m) + 1, by_flip.index(m) + 1
        if abs(a - b) >= 3:
            out.append((m, a, b))
    return out


def report_models(scene, materials=None) -> list:
    """The models the gallery shades: every registered model's translation of ``scene``'s materials (the
    kernels a report of ``scene`` compiles); ``materials``: of those material names only."""
    models = [mat.model for name, fam in REGISTRY.items() if fam.category != "diffuse" and not name.startswith("_")
              for key, mat in scene_with(scene, name).materials.items() if materials is None or key in materials]
    return [m for m in models if getattr(m, "family", None) is not None]


def _kernel_materials(ctx):
    """The scene's materials whose kernels the report compiles as it starts (None: all of them): those the
    gallery's timings shade with kernels (:func:`_materials_on_kernels` of its one-sample G-buffer), the
    floor alone for the default scene. Its pictures use the kernels the cache holds and NumPy otherwise
    (:func:`_picture_backend`): on a cold cache one kernel to compile instead of 21."""
    if ctx.scene.shading != "pixel":
        return None
    return _materials_on_kernels(_gbuffer(ctx, min(ctx.width, GALLERY_WIDTH)))


def prepare_kernels(scene) -> int:
    """Compile the kernels of a report of ``scene`` (:func:`report_models`) that the kernel cache lacks,
    on every core, and return how many were compiled (``shadelab analyze --prepare``; ``make install``
    runs it for the built-in scene)."""
    from shadelab.kernels import precompile

    return precompile(report_models(scene), lights=len(scene.lights))


def _precompile(ctx) -> None:
    """Start compiling the kernels of the gallery's models (every registered model on this scene) on all
    cores, in worker processes, at the report's start: with a cold kernel cache they take 1–3 s a model,
    which the renders would otherwise compile one after another. The work before the gallery (the
    findings' search and image evidence: renders of a few thousand pixels, which :func:`shadelab.shade`
    gives to NumPy) needs no kernel and runs meanwhile; :func:`_compiled` waits for the workers before
    the first render."""
    from shadelab.kernels import precompile_start

    ctx.cache["compiling"] = precompile_start(report_models(ctx.scene, _kernel_materials(ctx)),
                                              lights=len(ctx.scene.lights))


def _compiled(ctx) -> None:
    """Wait for the kernels :func:`_precompile` started compiling (nothing to wait for if it did not run).
    While the workers compile (a cold cache), the full report compiles the timing loops of the
    simplification's measured forms (:func:`_speed_models`): at the report's end this process compiled
    them alone, with the other core idle (3–5 s)."""
    compiling = ctx.cache.pop("compiling", None)
    if compiling is not None:
        if not ctx.quick and compiling.running:
            from shadelab.analysis import search as sr

            sr.compile_speedups(_speed_models(ctx)[1])
        compiling.wait()


def _speed_models(ctx):
    """The forms whose compiled BRDF the simplification times (the front's cheap forms and the image
    evidence's) and their models (:func:`shadelab.analysis.search.speedup_models`), made once."""
    if "speed_models" not in ctx.cache:
        from shadelab.analysis import search as sr

        result = _search(ctx)
        forms = [c for c in result.front if c.source != "exact"]
        forms += [p for p in sr.evidence_forms(result, "blinn", best=3) if p not in forms]
        ctx.cache["speed_models"] = (forms, sr.speedup_models(forms))
    return ctx.cache["speed_models"]


def findings_work(ctx, s):
    """The report's first work: start compiling the kernels (:func:`_precompile`), then the xⁿ search and
    its image evidence, which the findings quote (and the simplification and visually lossless stages
    show), while the second process computes the realism comparison; it adds no section."""
    from shadelab.surfaces.report.lossless import evidence

    _precompile(ctx)
    _search(ctx)
    evidence(ctx)


#: the report's first work (:func:`findings_work`): (title in the list of stage times, function)
FINDINGS_WORK = ("Findings: the xⁿ search and its image evidence", findings_work)


def findings(ctx, s):
    s.intro = "What this analysis found, with the numbers; each point links to its evidence below."
    result = _search(ctx)
    from shadelab.analysis.search.lossless import JND_DELTA_E, VISIBLE_FLIP
    from shadelab.surfaces.report.lossless import evidence

    lossless_rec = evidence(ctx)[3]
    items = []
    st = _study(ctx)
    if st is not None and st["losses"]:
        loss = st["losses"][0]
        # rank only the models fitted to every material of the results, so the means compare alike
        full = max(r["materials"] for r in st["ranking"][loss])
        rank = [r for r in st["ranking"][loss] if r["materials"] == full]
        left = [r["model"] for r in st["ranking"][loss] if r["materials"] < full]
        top = ", ".join(f"<b>{_short(r['model'])}</b> ({r['mean']:.3g})" for r in rank[:3])
        ts = next((i + 1 for i, r in enumerate(rank) if r["model"].startswith("torrance_sparrow")), None)
        items.append(f"<b>Most realistic</b> on {full} measured MERL materials ({LOSS_TITLES.get(loss, loss)}, mean "
                     f"fitted error): {top}"
                     + (f"; Torrance–Sparrow ranks {ts} of {len(rank)}" if ts else "") + ". "
                     + (f"Left out of this ranking (fitted to fewer materials so far): {', '.join(left)}. "
                        if left else "") + "<a href='#study'>Study</a>.")
        if len(st["losses"]) > 1:
            other = st["ranking"][st["losses"][1]]
            items.append(f"Under {LOSS_TITLES.get(st['losses'][1], st['losses'][1])} the top three are "
                         + ", ".join(f"{r['model']}" for r in other[:3]) + ".")
        cost = st["cost"].get(loss, [])
        if cost:
            cheapest = sorted(cost, key=lambda r: r["ops"])[:3]
            items.append("<b>Cheapest</b> (operations per evaluation, one light, three channels): "
                         + ", ".join(f"{_short(r['model'])} ({r['ops']:.0f})" for r in cheapest) + ".")
            front = [r for r in cost if r["pareto"]]
            items.append("<b>Most realism per operation</b> (the Pareto front of median error against operations): "
                         + " → ".join(f"{_short(r['model'])} ({r['ops']:.0f} ops, {r['median_error']:.3g})"
                                      for r in front)
                         + ". <a href='#study'>Error-against-cost plot</a>.")
        paper = st["paper"].get(loss, [])
        for r in paper[:2] + [r for r in paper if r["b"] not in ("blinn", "blinn_normalized", "phong_normalized")][:1]:
            items.append(f"{r['question'][0].upper() + r['question'][1:]}: {r['b']} fits better than {r['a']} on "
                         f"{r['b_better']} of {r['materials']} materials (median error ratio b/a "
                         f"{r['median_ratio_b_over_a']:.3f}).")
        dis = _rank_disagreements(rank)
        if dis:
            items.append("<b>Where the metrics disagree</b>: " + "; ".join(
                f"{_short(m)} ranks {a} by the BRDF loss and {b} by FLIP" for m, a, b in dis[:4])
                + ". The BRDF loss weighs every direction pair of the sampling; FLIP sees one sphere under one "
                  "light rig, dominated by the highlight peaks and the visible diffuse colour.")
    else:
        items.append("No model study results are installed (<code>make study</code>), so realism on measured "
                     "materials is not reported.")
    r = _realism(ctx)
    if "skip" not in r:
        res = r["results"]
        ts = next((i + 1 for i, (label, _, _) in enumerate(res) if label.startswith("torrance_sparrow")), None)
        items.append("<b>Realism in images</b> (the default scene's spheres with measured "
                     + ", ".join(r["assignment"].values()) + "; each model with the study's fits; mean HDR-FLIP over "
                     "the spheres): best " + ", ".join(f"<b>{_short(label)}</b> ({sc['flip']:.3f})"
                                                       for label, sc, _ in res[:3])
                     + f", worst {_short(res[-1][0])} ({res[-1][1]['flip']:.3f})"
                     + (f"; Torrance–Sparrow ranks {ts} of {len(res)}" if ts else "")
                     + ". <a href='#realism'>Realism in images</a>.")
    rec = []
    for b in (8, 12, 16):
        ok = [c for c in result.front if c.weight <= b]
        if ok:
            best = min(ok, key=lambda c: c.max_err)
            rec.append(f"≤ {b}: <b>{best.name}</b> (max error {best.max_err:.2g})")
    items.append("<b>Cheap xⁿ per budget</b> (weighted cost; exact pow costs 20), max error over n = 10…1000: "
                 + "; ".join(rec) + ". <a href='#simplification'>Front and code</a>.")
    items.append("<b>Visually lossless xⁿ</b> (the cheapest front form whose 99th-percentile HDR-FLIP ≤ "
                 f"{VISIBLE_FLIP:g} and ΔE2000 ≤ {JND_DELTA_E:g} on the default and the measured scene): "
                 + (f"<b>{lossless_rec['form']}</b>, weighted cost {lossless_rec['weight']:g}"
                    if lossless_rec is not None else "none: keep exact pow")
                 + ". <a href='#lossless'>Images</a>.")
    wb = _whole_brdf_results()
    if wb:
        items.append("<b>Cheap whole BRDFs</b> (weighted cost, mean relative error against measured materials; "
                     "<a href='#whole_brdf'>Whole BRDFs</a>):<ul>"
                     + "".join(f"<li>{_brdf_finding(BRDF_TARGETS[t], r['rows'])}.</li>" for t, r in wb.items())
                     + "</ul>")
    s.blocks.append(Block("text", text="<ul>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>"))


STAGES = [
    ("findings", "Findings", findings),
    ("study", "Measured materials", study),
    ("gallery", "Gallery", gallery),
    ("lobes", "Lobes", lobes),
    ("realism", "Realism in images", realism),
    ("cost", "Cost", cost),
    ("simplification", "Simplification", simplification),
    ("lossless", "Visually lossless", lossless),
    ("whole_brdf", "Whole BRDFs", whole_brdf),
    ("equivalences", "Equivalences", equivalences),
    ("methods", "Methods", methods),
]
