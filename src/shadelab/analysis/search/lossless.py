"""Is a cheap xⁿ visually lossless? Image evidence on two scenes, and the cheapest form below a threshold.

For every form (a :class:`~.candidates.Candidate`: the search's front, a published form, exact
``pow``), the specular power of the scene's Blinn materials is replaced by the form and the scene is
shaded again on **one** G-buffer per scene (:func:`shadelab.render.raycast` once,
:func:`shadelab.render.shade_gbuffer` per form, the NumPy path as the report's gallery does, so no
kernel is compiled per form). The render is compared with the exact-``pow`` render of the same
G-buffer by :func:`shadelab.analysis.image_metrics.compare_images` over the **object pixels** only:
the pixels of the materials whose power was replaced (the spheres), never the unchanged floor or the
background, which would dilute the error.

The two scenes (:func:`evidence_scenes`):

- ``default``: shadelab's default scene, Blinn spheres with n = 10, 100, 1000 (formula (5));
- ``measured``: the same spheres with the Blinn fits of three measured materials from the shipped
  study results (:data:`MEASURED_MATERIALS`, Ngan 2005 loss; fitted kd, ks and n, n = 28, 228 and
  896 — non-integer exponents, which the exact-for-integers ``binary`` form rounds).

The threshold
-------------
FLIP's per-pixel value approximates the difference a viewer perceives when alternating between the
reference and the test image, 0 meaning none (Andersson et al. 2020, abstract); HDR-FLIP takes the
largest LDR-FLIP value over the exposures a viewer might pick (Andersson et al. 2021). We found no
numeric level in either paper below which a difference is not perceptible; the authors' publication
page adds, in hindsight, that when one number is used it should be the mean FLIP value rather than
the weighted median the paper advocated. shadelab therefore anchors the threshold to the classic
just-noticeable difference of colour science and measures it through FLIP itself: a uniform mid-grey
field against the same field one CIELAB lightness unit brighter (L* 50 → 51: ΔE₀₀ = 1.0, about one
JND by the usual convention; CIEDE2000 as in Sharma et al. 2005) has LDR-FLIP **0.0575** at every
pixel (flip-evaluator 1.7, its default 67 pixels per degree; also 0.0575 at L* = 30 and 70: FLIP's
HyAB colour distance counts a pure lightness step by |ΔL| whatever L; a chroma step Δa* = 1 gives
0.035; ``tests/test_lossless.py`` recomputes the lightness step). :data:`VISIBLE_FLIP` is that JND
rounded down, **0.05**, and :data:`JND_DELTA_E` is ΔE₀₀ = 1.

Both are applied to the **99th percentile** over object pixels, not to the mean: a cheap xⁿ errs in
the highlights, a few per cent of a sphere's pixels, so a mean over the object dilutes a visible
highlight error by the unchanged diffuse rest (the mean is what FLIP's authors recommend for
*ranking* images, and it is reported too). The maximum (``flip_max``, reported) is one pixel, at the
mercy of where a pixel centre falls in a highlight; the p99 is stable across image sizes. For the
search's front the two agree closely (320 × 180, default scene: powlin m = 8 p99 0.106, max 0.129;
powpoly m = 128 p99 0.039, max 0.046), so the verdicts do not hang on the choice. A form is
**visually lossless** when its p99 FLIP ≤ 0.05 and its p99 ΔE₀₀ ≤ 1 on every scene;
:func:`recommend` names the cheapest such form.

Measured (``shadelab simplify --images``, seed 0, full search, 320 × 180, both scenes)
-------------------------------------------------------------------------------------
The cheapest visually lossless form is **powpoly m = 32, quadratic** (weighted cost 10, pow: 20; max
function error 6.6e-3): p99 FLIP 0.031 / 0.022, p99 ΔE₀₀ 0.087 / 0.095 (default / measured scene).
Function error alone does not decide: powlin m = 16 has the same max error (6.7e-3) at cost 8 and is
visible (p99 FLIP 0.094 / 0.117, p99 ΔE₀₀ 1.15 on the measured scene). The quick search (the
report's) has no m = 32 form; its recommendation is powpoly m = 128, quadratic (cost 12: p99 FLIP
0.039 / 0.005). Every front form errs most on the n = 10 sphere of the default scene.

References
----------
.. [1] P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson, K. Åström, M. D. Fairchild, "FLIP:
   A Difference Evaluator for Alternating Images", Proc. ACM Comput. Graph. Interact. Tech. 3(2),
   15:1–15:23 (HPG 2020), doi:10.1145/3406183.
.. [2] P. Andersson, J. Nilsson, P. Shirley, T. Akenine-Möller, "Visualizing Errors in Rendered High
   Dynamic Range Images", Eurographics 2021 short papers.
.. [3] G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 color-difference formula", Color Research &
   Application 30(1), 21–30, 2005.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np

from shadelab.errors import ShadelabError

from .candidates import Candidate
from .evidence import _TEMP_IDS, _scene_with_power, _TemporaryPowers

__all__ = ["VISIBLE_FLIP", "JND_DELTA_E", "AMPLIFY", "MEASURED_MATERIALS", "SCENES", "evidence_scenes",
           "measured_scene", "image_evidence", "recommend", "format_evidence", "object_mask", "difference_images"]

#: p99 HDR-FLIP over object pixels at or below which a form counts as not visible: the FLIP value of a
#: one-JND lightness step (0.0575, module notes) rounded down
VISIBLE_FLIP = 0.05
#: p99 CIEDE2000 at or below which a form counts as not visible: one just-noticeable difference
JND_DELTA_E = 1.0
#: the measured materials of the ``measured`` scene: the study's Blinn fits with the lowest, a middle
#: and the highest exponent inside the search's range n ∈ [10, 1000] (28.2, 228.1, 896.5)
MEASURED_MATERIALS = ("silver-metallic-paint2", "gold-metallic-paint3", "hematite")
SCENES = ("default", "measured")
#: the difference images show |render − exact| on a scale whose top is the exact renders' brightest
#: object pixel divided by this factor (one scale for every form and scene)
AMPLIFY = 32.0


def _lobe_keys(scene) -> list[str]:
    """The scene's materials whose power a form replaces (the Blinn/Phong family), in scene order."""
    return [k for k, m in scene.materials.items()
            if getattr(getattr(m.model, "family", None), "name", None) in ("blinn", "phong", "blinn_normalized",
                                                                            "phong_normalized")]


def measured_scene(materials: Sequence[str] = MEASURED_MATERIALS, *, base=None, results=None):
    """The default scene's spheres with Blinn fitted to measured materials (``study`` results).

    The fits are the study's ``blinn`` rows (loss Ngan 2005) of ``materials``; they go onto the
    base scene's specular spheres in order of exponent (the lowest fitted n on the sphere of the
    lowest n), each keeping its sphere's ``ka``. Returns ``(scene, labels)``, ``labels`` mapping the
    scene's material keys to ``"NAME (n = …)"``.
    """
    from shadelab.analysis.study.results import load_results, shipped_results
    from shadelab.illumination.material import Material
    from shadelab.models.registry import get_model
    from shadelab.render import default_scene

    base = default_scene() if base is None else base
    rows, _ = load_results(shipped_results() if results is None else results)
    fits = {}
    for r in rows:
        if (r.get("model") == "blinn" and r.get("kind") == "fit" and r.get("loss") == "ngan2005" and not r.get("error")
                and r.get("material") in materials):
            fits[r["material"]] = json.loads(r["params"])
    missing = [m for m in materials if m not in fits]
    if missing:
        raise ShadelabError(f"no Blinn fit in the study results for {', '.join(missing)}")
    keys = sorted(_lobe_keys(base), key=lambda k: float(np.max(base.materials[k].model.params()["n"])))
    if len(keys) != len(materials):
        raise ShadelabError(f"the scene has {len(keys)} Blinn/Phong materials; {len(materials)} measured "
                            "materials were asked for")
    order = sorted(materials, key=lambda m: float(fits[m]["n"]))
    mats, labels = dict(base.materials), {}
    for key, name in zip(keys, order, strict=True):
        p = fits[name]
        mats[key] = Material(get_model("blinn", kd=tuple(p["kd"]), ks=tuple(p["ks"]), n=float(p["n"])),
                             base.materials[key].ka)
        labels[key] = f"{name} (n = {float(p['n']):.4g})"
    return base.with_materials(mats), labels


def evidence_scenes(names: Sequence[str] = SCENES) -> dict:
    """``name -> (scene, labels)`` for ``default`` and ``measured`` (labels: material key -> text)."""
    from shadelab.render import default_scene

    out = {}
    for name in names:
        if name == "default":
            scene = default_scene()
            out[name] = (scene, {k: f"{k} (n = {float(np.max(scene.materials[k].model.params()['n'])):g})"
                                 for k in _lobe_keys(scene)})
        elif name == "measured":
            out[name] = measured_scene()
        else:
            raise ShadelabError(f"unknown evidence scene {name!r}; use one of {', '.join(SCENES)}")
    return out


def object_mask(gbuf, scene) -> np.ndarray:
    """The pixels of the materials a form changes (the Blinn spheres): True there, False on the
    floor and the background."""
    keys = [gbuf.materials.index(k) for k in _lobe_keys(scene) if k in gbuf.materials]
    return np.isin(gbuf.material_id, keys) & gbuf.mask


def _shade(gbuf, scene, power: str):
    """The G-buffer shaded with every Blinn material's xⁿ computed by the registered ``power``.

    Negative radiance (a form that undershoots below 0) is clamped at 0, as a display would: FLIP
    and CIELAB take non-negative linear RGB."""
    from shadelab.render import shade_gbuffer

    materials = _scene_with_power(scene, power, "blinn").materials
    return np.maximum(shade_gbuffer(gbuf, scene, materials, backend="numpy"), 0.0)


def image_evidence(forms: Sequence[Candidate], *, width: int = 320, height: int = 180,
                   scenes: Sequence[str] = SCENES, keep_images: bool = False, progress=None) -> list[dict]:
    """Render each form on each scene against exact ``pow``: mean and p99 HDR-FLIP and CIEDE2000 over
    the object pixels, and the object with the largest mean FLIP.

    Parameters
    ----------
    forms : sequence of Candidate
        Forms of ``x**n`` (``fn(x, n)`` formulas); each is registered under a temporary power name
        for the renders and removed afterwards.
    width, height : int
        Image size (ray cast once per scene at the pixel centres). Default 320 × 180.
    scenes : sequence of str
        Any of :data:`SCENES`. Default both.
    keep_images : bool
        Also keep, per row, ``diff`` (the per-pixel |render − exact| averaged over RGB, linear
        units, 0 outside the objects), ``exact`` and ``image`` (linear HDR renders) and ``mask``.
    progress : callable, optional
        Called with the fraction done.

    Returns
    -------
    list of dict
        One row per (form, scene), forms in the given order: ``form, weight, max_err, scene, flip,
        flip_p99, flip_max, delta_e, delta_e_p99, worst, worst_flip, pixels``. ``flip`` and ``delta_e`` are the
        means of :func:`compare_images` with the object mask; the p99 values are percentiles of
        the same per-pixel maps (the ΔE₀₀ map with the white level compare_images uses: the
        reference's maximum over the mask). ``worst`` names the object (material, with its
        exponent) of the largest mean FLIP.
    """
    from shadelab.analysis import image_metrics as im
    from shadelab.render import raycast

    if not forms:
        raise ShadelabError("image evidence needs at least one form")
    prepared = []
    for name, (scene, labels) in evidence_scenes(scenes).items():
        gbuf = raycast(scene, width=width, height=height)
        mask = object_mask(gbuf, scene)
        if not mask.any():
            raise ShadelabError(f"scene {name!r}: no object pixel at {width}×{height}")
        ref = _shade(gbuf, scene, "pow")
        prepared.append((name, scene, labels, gbuf, mask, ref, im.ObjectMaps(ref, mask)))
    temp = {f"_lossless_{next(_TEMP_IDS)}": c.fn for c in forms}
    rows, total, done = [], len(temp) * len(prepared), 0
    with _TemporaryPowers(temp):
        for key, c in zip(temp, forms, strict=True):
            for name, scene, labels, gbuf, mask, ref, maps in prepared:
                img = _shade(gbuf, scene, key)
                fmap, demap = maps(img)
                per_object = {k: float(fmap[gbuf.material_id == gbuf.materials.index(k)].mean())
                              for k in labels if (gbuf.material_id == gbuf.materials.index(k)).any()}
                worst = max(per_object, key=per_object.get)  # ties (all 0: identical renders) go to the first
                row = {"form": c.name, "weight": float(c.weight), "max_err": float(c.max_err), "scene": name,
                       "flip": float(np.mean(fmap[mask])), "flip_p99": float(np.percentile(fmap[mask], 99)),
                       "flip_max": float(fmap[mask].max()),
                       "delta_e": float(np.mean(demap[mask])), "delta_e_p99": float(np.percentile(demap[mask], 99)),
                       "worst": labels[worst] if per_object[worst] > 0 else "none: identical",
                       "worst_flip": per_object[worst],
                       "pixels": int(mask.sum())}
                if keep_images:
                    row.update(diff=np.where(mask, np.abs(img - ref).mean(axis=-1), 0.0), exact=ref, image=img,
                               mask=mask)
                rows.append(row)
                done += 1
                if progress is not None:
                    progress(done / total)
    return rows


def recommend(rows: Sequence[dict], threshold: float = VISIBLE_FLIP, *, delta_e: float = JND_DELTA_E) -> dict | None:
    """The cheapest form that is visually lossless on every scene of ``rows``, or None.

    A form passes when, on each scene it was rendered on, its ``flip_p99 ≤ threshold`` and its
    ``delta_e_p99 ≤ delta_e`` (defaults :data:`VISIBLE_FLIP` and :data:`JND_DELTA_E`; the module
    notes say why these numbers and why the 99th percentile). Ties in cost go to the smaller
    largest p99 FLIP. Returns ``{"form", "weight", "max_err", "flip_p99", "delta_e_p99"}`` with the
    worst p99 values over the scenes.
    """
    if not (np.isfinite(threshold) and threshold > 0):
        raise ShadelabError(f"the FLIP threshold must be a positive number, got {threshold}")
    if not (np.isfinite(delta_e) and delta_e > 0):
        raise ShadelabError(f"the ΔE₀₀ threshold must be a positive number, got {delta_e}")
    forms: dict[str, dict] = {}
    for r in rows:
        f = forms.setdefault(r["form"], {"form": r["form"], "weight": r["weight"], "max_err": r["max_err"],
                                         "flip_p99": 0.0, "delta_e_p99": 0.0})
        f["flip_p99"] = max(f["flip_p99"], r["flip_p99"])
        f["delta_e_p99"] = max(f["delta_e_p99"], r["delta_e_p99"])
    ok = [f for f in forms.values() if f["flip_p99"] <= threshold and f["delta_e_p99"] <= delta_e]
    return min(ok, key=lambda f: (f["weight"], f["flip_p99"])) if ok else None


def format_evidence(rows: Sequence[dict], threshold: float = VISIBLE_FLIP, *, delta_e: float = JND_DELTA_E) -> str:
    """The evidence as a text table and the recommendation in one sentence (``shadelab simplify``)."""
    head = (f"{'form':<34} {'cost':>5} {'scene':<9} {'FLIP':>7} {'p99':>7} {'ΔE00':>7} {'p99':>7}  worst object")
    lines = ["image evidence: exact pow against each form, object pixels only (HDR-FLIP and CIEDE2000; "
             f"p99 = 99th percentile; {rows[0]['pixels'] if rows else 0} pixels on the first scene)", head]
    for r in rows:
        lines.append(f"{r['form'][:34]:<34} {r['weight']:>5g} {r['scene']:<9} {r['flip']:>7.4f} {r['flip_p99']:>7.4f} "
                     f"{r['delta_e']:>7.3f} {r['delta_e_p99']:>7.3f}  {r['worst']}")
    rec = recommend(rows, threshold, delta_e=delta_e)
    crit = (f"p99 HDR-FLIP ≤ {threshold:g} (one CIELAB lightness JND measured through FLIP is 0.0575) and "
            f"p99 ΔE00 ≤ {delta_e:g} on every scene")
    if rec is None:
        lines.append(f"no form is visually lossless ({crit}): keep exact pow")
    else:
        lines.append(f"recommended (visually lossless): {rec['form']}, weighted cost {rec['weight']:g}, the cheapest "
                     f"form with {crit} (its worst: FLIP p99 {rec['flip_p99']:.4f}, ΔE00 p99 {rec['delta_e_p99']:.3f})")
    return "\n".join(lines)


def difference_images(rows: Sequence[dict], *, amplify: float = AMPLIFY,
                      vmax: float | None = None) -> tuple[float, list[np.ndarray]]:
    """Amplified difference pictures of rows made with ``keep_images=True``, on one absolute scale.

    Each picture is the per-pixel |render − exact| (linear RGB, mean over the channels, object pixels
    only) through :func:`~shadelab.analysis.image_metrics.error_heatmap` with a colour bar
    (:func:`~shadelab.analysis.image_metrics.with_colorbar`). The scale's top ``vmax`` is, unless
    given, the brightest object pixel of the exact renders over all rows divided by ``amplify``
    (default :data:`AMPLIFY` = 32: a difference of 1/32 of the peak is drawn at full brightness;
    larger ones saturate), rounded to two significant digits so that the colour bar reads cleanly.
    Returns ``(vmax, pictures)`` in the order of ``rows``.
    """
    from shadelab.analysis import image_metrics as im

    if not (np.isfinite(amplify) and amplify >= 1):
        raise ShadelabError(f"amplify must be a number ≥ 1, got {amplify}")
    if any("diff" not in r for r in rows):
        raise ShadelabError("difference images need rows from image_evidence(..., keep_images=True)")
    if vmax is None:
        peak = max(float(r["exact"][r["mask"]].max()) for r in rows)
        vmax = float(f"{peak / amplify:.2g}")
    if not (np.isfinite(vmax) and vmax > 0):
        raise ShadelabError(f"vmax must be a positive number, got {vmax}")
    return vmax, [im.with_colorbar(im.error_heatmap(r["diff"], vmax=vmax), vmax, "|render - exact|, linear")
                  for r in rows]
