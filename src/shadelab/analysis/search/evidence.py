"""Image-space evidence: the default scene rendered with each form against the exact power."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from shadelab.errors import ShadelabError
from shadelab.terms.power import SPEC_POWERS

from .candidates import Candidate, SearchResult
from .timing import fcos_throughput, fcos_timings, timing_loop

#: temporary power names are never reused in a process (a name is bound to one function for good)
_TEMP_IDS = itertools.count()


class _TemporaryPowers:
    """Registers candidate formulas under temporary names in SPEC_POWERS (and removes them)."""

    def __init__(self, fns: dict[str, Callable]):
        self.fns = fns

    def __enter__(self):
        from shadelab.terms.power import register_power

        for k, fn in self.fns.items():
            register_power(k, fn, exact=False, summary="search candidate")
        return self

    def __exit__(self, *exc):
        for k in self.fns:
            SPEC_POWERS.pop(k, None)


def _scene_with_power(scene, power: str | None, target: str, fisher_woo: bool = False):
    """The scene with every material of the target family using ``power`` (built directly, so that
    temporary powers not in the Option's choices can be used)."""
    from shadelab.illumination.material import Material
    from shadelab.models.base import Model
    from shadelab.models.registry import get_family
    from shadelab.models.translation import translate

    mats = {}
    for key, mat in scene.materials.items():
        fam = mat.model.family
        if fam.name not in ("blinn", "phong", "blinn_normalized", "phong_normalized"):
            mats[key] = mat
            continue
        # the paper's intensity form with the material's own exponent (not a converted lobe width)
        src = translate(mat.model, target, n=mat.model.params()["n"])
        if fisher_woo:
            # Fisher & Woo 1994: (R·V)^n ≈ (N·H)^(4n), i.e. the Blinn model with four times the exponent
            model = Model(get_family("blinn"), {"power": "pow", "specular_gate": src.options["specular_gate"]},
                          {**src.values, "n": np.asarray(src.values["n"]) * 4.0})
        elif power is None:
            model = src
        else:
            model = Model(src.family, {**src.options, "power": power}, src.values)
        mats[key] = Material(model, mat.ka)
    return scene.with_materials(mats)


def image_evidence(candidates: Sequence[Candidate], *, target: str = "blinn", width: int = 320, height: int = 180,
                   out_dir: str | Path | None = None, shadows: bool = False, timing_size: int = 1 << 16) -> list[dict]:
    """Render the default scene with the exact power and with each candidate: FLIP, ΔE₀₀ (means over
    the pixels of the spheres whose power changes) and the measured shading speedup against the exact
    render (:func:`speedups`'s measurement).

    The scene's Blinn materials are switched to ``target`` (``blinn`` or ``phong``, the paper's
    intensity form, parameters kept); for a phong target the Fisher & Woo candidate is rendered as
    Blinn with exponent 4n. The speedup is that of the compiled BRDF evaluation
    (:func:`fcos_throughput`, the n = 100 material): exact ns/eval over the candidate's.

    Returns one dict per render — first the exact one — with ``name, flip, delta_e, fcos_ns,
    speedup`` and, when ``out_dir`` is given, the paths of the PNGs written there (``render_png``:
    the tone-mapped render; ``flip_png``: the FLIP error map through
    :func:`shadelab.analysis.image_metrics.error_heatmap`, vmax = 1). Sets each candidate's
    ``flip`` and ``delta_e``.
    """
    from shadelab.analysis import image_metrics as im
    from shadelab.render import default_scene, save_image
    from shadelab.render import render as _render
    from shadelab.render.image_io import write_png

    if target not in ("blinn", "phong"):
        raise ShadelabError(f"image evidence needs target blinn or phong, got {target!r}")

    def render(scene, **kw):
        # The reference NumPy shading: the compiled kernels cache generated code per registered
        # option name, which a temporary candidate power must not enter (a later candidate under
        # the same name would reuse it).
        return _render(scene, backend="numpy", **kw)

    from shadelab.analysis.search.lossless import object_mask
    from shadelab.render.gbuffer import raycast

    base = default_scene()
    exact_scene = _scene_with_power(base, None, target)
    probe = "glossy_green"  # the n = 100 material: its model is what the speedup is measured on

    ref = render(exact_scene, width=width, height=height, shadows=shadows)
    # the metrics over the pixels of the objects whose power changes (not the floor, not the background)
    mask = object_mask(raycast(exact_scene, width=width, height=height, shadows=shadows), exact_scene)
    t_ref = fcos_throughput(exact_scene.materials[probe].model, size=timing_size)
    rows = [{"name": "exact (pow)", "flip": 0.0, "delta_e": 0.0, "fcos_ns": t_ref, "speedup": 1.0}]
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        p = out / "render_exact.png"
        save_image(p, ref, tonemap=base.tonemap, exposure=base.exposure)
        rows[0]["render_png"] = str(p)
    temp = {f"_search_{next(_TEMP_IDS)}": c.fn for c in candidates}
    with _TemporaryPowers(temp):
        for (key, _fn), c in zip(temp.items(), candidates, strict=True):
            fw = c.name == "fisher_woo1994" and target == "phong"
            scene = _scene_with_power(base, key, target, fisher_woo=fw)
            img = np.maximum(render(scene, width=width, height=height, shadows=shadows), 0.0)
            t = fcos_throughput(scene.materials[probe].model, size=timing_size)
            metrics = im.compare_images(ref, img, mask=mask)
            c.flip, c.delta_e = metrics["flip"], metrics["delta_e_ciede2000"]
            row = {"name": c.name + (" (as blinn, n' = 4n)" if fw else ""), "flip": c.flip, "delta_e": c.delta_e,
                   "fcos_ns": t, "speedup": t_ref / t}
            if out is not None:
                safe = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in c.name)[:60]
                p = out / f"render_{safe}.png"
                save_image(p, img, tonemap=base.tonemap, exposure=base.exposure)
                d = out / f"flip_{safe}.png"
                write_png(d, im.error_heatmap(im.flip_map(ref, img), vmax=1.0))
                row["render_png"], row["flip_png"] = str(p), str(d)
            rows.append(row)
    # the exact form timed again at the end: the reference is the faster of the two timings, so
    # that load on the machine during the first one does not inflate the speedups
    t_again = fcos_throughput(exact_scene.materials[probe].model, size=timing_size)
    if t_again < t_ref:
        rows[0]["fcos_ns"] = t_again
        for r in rows:
            r["speedup"] = t_again / r["fcos_ns"]
    return rows


def speedup_models(candidates: Sequence[Candidate], *, target: str = "blinn") -> tuple:
    """The models :func:`speedups` times: the compiled BRDF of the default scene's n = 100 material
    (``target``'s intensity form) with exact pow, then one ``(name, candidate, model)`` per candidate with
    it as the power (registered under a temporary name while its model is made: the formula keeps the
    function). Returns ``(exact model, rows)``; :func:`compile_speedups` compiles their loops ahead."""
    from shadelab.render import default_scene

    if target not in ("blinn", "phong"):
        raise ShadelabError(f"speedups need target blinn or phong, got {target!r}")
    base = default_scene()
    probe = "glossy_green"
    exact = _scene_with_power(base, None, target).materials[probe].model
    rows = []
    temp = {f"_search_{next(_TEMP_IDS)}": c.fn for c in candidates}
    with _TemporaryPowers(temp):
        for key, c in zip(temp, candidates, strict=True):
            fw = c.name == "fisher_woo1994" and target == "phong"
            model = _scene_with_power(base, key, target, fisher_woo=fw).materials[probe].model
            rows.append((c.name + (" (as blinn, n' = 4n)" if fw else ""), c, model))
    return exact, rows


def compile_speedups(models: tuple) -> None:
    """Compile the timing loops of :func:`speedup_models`'s ``models`` now (0.3–0.6 s each), so that
    :func:`speedups` given them only times: the report does it while it waits for its kernels."""
    exact, rows = models
    for model in (exact, *(m for _, _, m in rows)):
        timing_loop(model)


def speedups(candidates: Sequence[Candidate], *, target: str = "blinn", timing_size: int = 1 << 16,
             repeats: int = 5, models: tuple | None = None) -> list[dict]:
    """The compiled BRDF of the default scene's n = 100 material (``target``'s intensity form) with
    each candidate as its power: ns per evaluation (:func:`fcos_timings`: the median of ``repeats``
    timings after a warm-up, with their min and max) and the speedup over exact pow, whose timings
    are taken before *and* after the candidates (both sets pooled), so that load during one timing
    moves the reference less. No renders: the images are :mod:`shadelab.analysis.search.lossless`'s.
    ``models``: :func:`speedup_models` of the same candidates, made (and compiled) before. First row: the
    exact form."""
    exact, made = models if models is not None else speedup_models(candidates, target=target)
    before = fcos_timings(exact, size=timing_size, repeats=repeats)
    rows = [{"name": name, "weight": c.weight, "max_err": c.max_err,
             "t": fcos_timings(model, size=timing_size, repeats=repeats)} for name, c, model in made]
    ref = np.concatenate([before, fcos_timings(exact, size=timing_size, repeats=repeats)])
    rows.insert(0, {"name": "exact (pow)", "weight": 20.0, "max_err": 0.0, "t": ref})
    t_ref = float(np.median(ref))
    for r in rows:
        t = r.pop("t")
        r.update(fcos_ns=float(np.median(t)), fcos_ns_min=float(t.min()), fcos_ns_max=float(t.max()),
                 speedup=t_ref / float(np.median(t)), speedup_low=t_ref / float(t.max()),
                 speedup_high=t_ref / float(t.min()))
    return rows


def evidence_forms(result: SearchResult, target: str = "blinn", best: int = 3) -> list[Candidate]:
    """The forms the image evidence shows: the ``best`` most accurate cheap forms of the front, the
    ``best`` most accurate published forms, and for a phong target Fisher & Woo's substitute."""
    front = [c for c in result.front if c.source != "exact"][-best:]
    pubs = sorted((p for p in result.published if p.source == "published"), key=lambda p: (p.max_err, p.name))
    fw = [p for p in result.published if p.name == "fisher_woo1994"] if target == "phong" else []
    return front + pubs[:best] + [p for p in fw if p not in pubs[:best]]

