"""Whole-BRDF simplification: every combination of exact and approximated terms (D, V, F) of a
physically based target, scored by cost and realism, and its Pareto front.

A combination is one complete BRDF ``fcos = kd/π·(N·L) + ks·D·V·F·(N·L)`` (zero unless N·L > 0 and
N·V > 0; ``V = G/(4 (N·L)(N·V))``), a formula composed in a closure from the term functions of
:mod:`shadelab.terms` (exact) and :mod:`shadelab.terms.approx` (cheap), with the parameters
``kd, ks`` (RGB), ``alpha`` (roughness: GGX α, Beckmann slope, Torrance–Sparrow facet angle m; a
Blinn–Phong D uses ``n = 2/α² − 2``, Walter et al. 2007) and ``f0`` (RGB; the exact Fresnel uses the
dielectric index ``η = (1 + √f0)/(1 − √f0)``).

Targets (the exact form first): ``ggx`` (GGX D, exact height-correlated Smith V, exact dielectric F),
``cook_torrance`` (Beckmann D, V-groove, exact dielectric F: Cook & Torrance 1982's own choice) and
``torrance_sparrow`` (Gaussian facet-angle D, V-groove, exact dielectric F).

Scores
------
- **cost**: the weighted op count of the whole formula for one channel
  (:func:`shadelab.analysis.opcount.count_model`, add-equivalents), and the measured ns per direction
  pair of the compiled kernel :func:`shadelab.kernels.eval_fcos` (float64, unit directions), every
  combination timed in the same run on the same pairs.
- **realism**: the relative cosine-weighted L2 error ``‖fcos − fcos_meas‖_w / ‖fcos_meas‖_w``
  (Ngan et al. 2005's weighting, :func:`shadelab.analysis.brdf_metrics.direction_grid`, θ ≤ 80°: MERL
  is unreliable nearer grazing) against measured materials (:func:`shadelab.get_measured`), averaged
  over the materials. **Re-scored, not refitted**: the exact form is fitted to each material once
  (:func:`shadelab.analysis.fitting.fit_model`, loss ``l2_cosine``) and each combination is scored
  with the exact form's parameters substituted — what a renderer does when it swaps a term under the
  artist's material. A refit would let ``ks`` and ``alpha`` absorb part of a term's error and hide
  it; ``refit=True`` also reports that (one start from the exact fit), as ``refit_err``.
  ``exact_err`` is the same norm against the exact form (fidelity to the target).

Temporary kernels: the combinations are not registry models. For the timing, their family is entered
into the registry and the kernel cache pointed at a private temporary folder for the duration
(:func:`_temporary_kernels`), both undone afterwards, so neither the registry nor the shared kernel
cache keeps them.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import shutil
import statistics
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shadelab.errors import ShadelabError
from shadelab.geometry import dot3, half3
from shadelab.mathops import TINY, formula, select
from shadelab.models.base import ModelFamily, Option, Param
from shadelab.models.conversions import (
    ior_from_f0,
    k_schlick_beckmann1994,
    k_schlick_ggx_karis2013,
    phong_from_alpha_walter2007,
)
from shadelab.terms import approx as A
from shadelab.terms.angles import cos_theta_d
from shadelab.terms.diffuse import fd_lambert
from shadelab.terms.fresnel import f_dielectric, f_schlick
from shadelab.terms.microfacet import (
    d_beckmann,
    d_ggx,
    d_torrance_sparrow,
    g_smith_correlated,
    g_v_groove,
    lambda_beckmann,
    smith_t2_iso,
)

from .front import pareto_front

__all__ = ["TARGETS", "ENGINES", "BrdfRow", "BrdfSearchResult", "whole_brdf_search", "brdf_formula",
           "brdf_family", "emit_brdf", "kernel_speedups"]

D_CHOICES = ("ggx", "beckmann", "torrance_sparrow", "blinn_phong", "blinn_phong_sg")
V_CHOICES = ("smith_ggx_correlated", "smith_ggx_separable", "hammon2017", "schlick_ggx", "smith_beckmann_correlated",
             "schlick_beckmann", "v_groove", "kelemen", "neumann", "implicit")
F_CHOICES = ("dielectric", "schlick", "schlick_sg", "constant")

#: per target: the exact (D, V, F), then the choices searched in full and in quick runs
TARGETS = {
    "ggx": dict(exact=("ggx", "smith_ggx_correlated", "dielectric"), alpha_max=1.0,
                d=("ggx",), v=("smith_ggx_correlated", "smith_ggx_separable", "hammon2017", "schlick_ggx",
                               "v_groove", "kelemen", "neumann", "implicit"),
                f=F_CHOICES,
                quick=dict(d=("ggx",), v=("smith_ggx_correlated", "hammon2017", "schlick_ggx", "implicit"),
                           f=("dielectric", "schlick", "schlick_sg"))),
    "cook_torrance": dict(exact=("beckmann", "v_groove", "dielectric"), alpha_max=1.0,
                          d=("beckmann", "blinn_phong", "blinn_phong_sg"),
                          v=("v_groove", "smith_beckmann_correlated", "schlick_beckmann", "kelemen", "neumann",
                             "implicit"),
                          f=F_CHOICES,
                          quick=dict(d=("beckmann", "blinn_phong_sg"), v=("v_groove", "kelemen", "implicit"),
                                     f=("dielectric", "schlick"))),
    "torrance_sparrow": dict(exact=("torrance_sparrow", "v_groove", "dielectric"), alpha_max=0.5,
                             d=("torrance_sparrow", "beckmann", "blinn_phong", "blinn_phong_sg"),
                             v=("v_groove", "smith_beckmann_correlated", "schlick_beckmann", "kelemen", "neumann",
                                "implicit"),
                             f=F_CHOICES,
                             quick=dict(d=("torrance_sparrow", "beckmann", "blinn_phong_sg"),
                                        v=("v_groove", "kelemen"), f=("dielectric", "schlick"))),
}

#: choices of real engines, (D, V, F) -> label
ENGINES = {
    ("ggx", "schlick_ggx", "schlick_sg"): "UE4 (Karis 2013)",
    ("ggx", "smith_ggx_correlated", "schlick"): "Filament",
    ("ggx", "hammon2017", "schlick"): "Filament low quality",
    ("beckmann", "v_groove", "schlick"): "Cook–Torrance + Schlick",
    ("blinn_phong", "implicit", "schlick"): "normalised Blinn–Phong (Hoffman 2010)",
}

#: measured materials of the realism score (a plastic, a paint, metals, a phenolic)
MATERIALS = ("blue-acrylic", "gold-metallic-paint", "red-phenolic", "nickel", "gray-plastic", "steel")
QUICK_MATERIALS = ("blue-acrylic", "red-phenolic")


def brdf_formula(d: str, v: str, f: str) -> tuple:
    """``(fcos, core)`` of the combination: ``core(nl, nv, nh, vh, kd, ks, alpha, f0)`` is the BRDF on
    the cosines (what an engine writes), ``fcos`` the registry-style formula on the nine components
    of N, L, V and the parameters ``p = (kd, ks, alpha, f0)`` of one channel."""
    if d not in D_CHOICES or v not in V_CHOICES or f not in F_CHOICES:
        raise ShadelabError(f"unknown combination D={d!r}, V={v!r}, F={f!r}; D: {', '.join(D_CHOICES)}; "
                            f"V: {', '.join(V_CHOICES)}; F: {', '.join(F_CHOICES)}")

    @formula
    def core(nl, nv, nh, vh, kd, ks, a, f0):
        if d == "ggx":
            dd = d_ggx(nh, a)
        elif d == "beckmann":
            dd = d_beckmann(nh, a)
        elif d == "torrance_sparrow":
            dd = d_torrance_sparrow(nh, a)
        elif d == "blinn_phong":
            dd = A.d_blinn_phong(nh, phong_from_alpha_walter2007(a))
        else:
            dd = A.d_blinn_phong_sg(nh, phong_from_alpha_walter2007(a))
        if v == "smith_ggx_correlated":
            vis = A.v_smith_ggx_correlated_heitz2014(nl, nv, a)
        elif v == "smith_ggx_separable":
            vis = A.v_smith_ggx_separable(nl, nv, a)
        elif v == "hammon2017":
            vis = A.v_smith_ggx_correlated_fast_hammon2017(nl, nv, a)
        elif v == "schlick_ggx":
            vis = A.v_schlick_ggx_karis2013(nl, nv, k_schlick_ggx_karis2013(a))
        elif v == "schlick_beckmann":
            vis = A.v_schlick_ggx_karis2013(nl, nv, k_schlick_beckmann1994(a))
        elif v == "kelemen":
            vis = A.v_kelemen2001(vh)
        elif v == "neumann":
            vis = A.v_neumann1999(nl, nv)
        elif v == "implicit":
            vis = A.v_implicit()
        else:
            if v == "v_groove":
                g = g_v_groove(nh, nl, nv, vh)
            else:  # smith_beckmann_correlated
                g = g_smith_correlated(lambda_beckmann(smith_t2_iso(nl, a)), lambda_beckmann(smith_t2_iso(nv, a)))
            # V = G/(4 nl nv); guard: nl·nv → 0 is floored at TINY (those pairs are gated to 0 below)
            vis = 0.25 * g / np.maximum(nl * nv, TINY)
        if f == "dielectric":
            ff = f_dielectric(vh, ior_from_f0(f0))
        elif f == "schlick":
            ff = f_schlick(vh, f0, 1.0)
        elif f == "schlick_sg":
            ff = A.f_schlick_sg_lagarde2012(vh, f0)
        else:
            ff = f0
        out = (fd_lambert(kd) + ks * dd * vis * ff) * nl
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
        nh = dot3(nx, ny, nz, hx, hy, hz)
        vh = cos_theta_d(lx, ly, lz, vx, vy, vz, hx, hy, hz)
        return core(nl, nv, nh, vh, p[0], p[1], p[2], p[3])

    return fcos, core


_FAMILIES: dict[str, ModelFamily] = {}


def brdf_family(target: str) -> ModelFamily:
    """The (unregistered) family of the combinations of ``target``: options ``d, v, f``, parameters
    ``kd, ks, alpha, f0`` (one object per target and process, so its formulas are built once)."""
    if target not in TARGETS:
        raise ShadelabError(f"unknown whole-BRDF target {target!r}; choose one of: {', '.join(TARGETS)}")
    fam = _FAMILIES.get(target)
    if fam is None:
        spec = TARGETS[target]
        d0, v0, f0 = spec["exact"]
        params = (Param("kd", 0.2, 0.0, 1.0, "diffuse albedo", color=True),
                  Param("ks", 1.0, 0.0, 10.0, "specular scale", color=True),
                  Param("alpha", 0.3, 1e-3, spec["alpha_max"], "roughness", scale="log", width="slope"),
                  Param("f0", 0.04, 0.0, 0.99, "reflectance at normal incidence", color=True))
        fam = ModelFamily(
            name=f"brdf_search_{target}", build=lambda d, v, f: brdf_formula(d, v, f)[0], params=params,
            options=(Option("d", D_CHOICES, d0, "distribution"), Option("v", V_CHOICES, v0, "visibility"),
                     Option("f", F_CHOICES, f0, "Fresnel")),
            category="search", summary=f"whole-BRDF search combinations for {target}")
        _FAMILIES[target] = fam
    return fam


@dataclass
class BrdfRow:
    """One combination: its terms, cost and realism."""

    d: str
    v: str
    f: str
    ops: int = 0
    weight: float = 0.0
    ns_per_eval: float = math.nan
    max_err: float = math.nan  # realism error (mean relative L2 against the measured materials)
    exact_err: float = math.nan  # mean relative L2 against the exact form with the same parameters
    refit_err: float = math.nan
    per_material: dict = field(default_factory=dict)
    engine: str = ""

    @property
    def name(self) -> str:
        return f"D={self.d} V={self.v} F={self.f}"

    def row(self) -> dict:
        return {"name": self.name, "d": self.d, "v": self.v, "f": self.f, "ops": self.ops, "weight": self.weight,
                "ns_per_eval": self.ns_per_eval, "realism_err": self.max_err, "exact_err": self.exact_err,
                "refit_err": self.refit_err, "engine": self.engine}


@dataclass
class BrdfSearchResult:
    target: str
    rows: list
    front: list
    exact: BrdfRow
    materials: tuple
    fits: dict
    recommended: list
    seconds: float
    settings: dict

    def table(self) -> str:
        return format_brdf_table(self)

    def plot_png(self, path: str | Path | None = None) -> bytes:
        """The front plot as PNG bytes (also written to ``path`` when given)."""
        return plot_brdf_front(self, path)

    def code(self, lang: str = "c") -> str:
        return emit_brdf([r for _, r in self.recommended], lang, self.target)


@contextlib.contextmanager
def _temporary_kernels(family: ModelFamily):
    """The family entered into the registry and the kernel cache pointed at a private temporary
    folder, both undone on exit (see the module notes)."""
    from shadelab.models.registry import REGISTRY

    tmp = tempfile.mkdtemp(prefix="shadelab-brdf-search-")
    old = os.environ.get("SHADELAB_KERNEL_CACHE")
    added = family.name not in REGISTRY
    if added:
        REGISTRY[family.name] = family
    os.environ["SHADELAB_KERNEL_CACHE"] = tmp
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("SHADELAB_KERNEL_CACHE", None)
        else:
            os.environ["SHADELAB_KERNEL_CACHE"] = old
        if added:
            REGISTRY.pop(family.name, None)
        shutil.rmtree(tmp, ignore_errors=True)


def _pairs(size: int, seed: int = 7) -> tuple:
    """``size`` random unit light and view directions in the upper hemisphere (N = +z)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        v = rng.normal(size=(size, 3))
        v[:, 2] = np.abs(v[:, 2])
        out.append(v / np.linalg.norm(v, axis=1, keepdims=True))
    return np.array([0.0, 0.0, 1.0]), out[0], out[1]


def _time_models(models: Sequence, size: int, repeats: int = 7) -> list[float]:
    """ns per pair of :func:`shadelab.kernels.eval_fcos` for each model, same pairs, same run: the median
    of ``repeats`` timings after a compiling call and a warm-up, the models taking turns in every round
    (a change of the machine's load then hits all of them alike, not the few timed at that moment)."""
    from shadelab.kernels import eval_fcos

    N, L, V = _pairs(size)
    for m in models:
        eval_fcos(m, N, L[:64], V[:64], assume_unit=True)  # compile
        eval_fcos(m, N, L, V, assume_unit=True)  # warm-up
    times = [[] for _ in models]
    for _ in range(repeats):
        for i, m in enumerate(models):
            t = time.perf_counter()
            eval_fcos(m, N, L, V, assume_unit=True)
            times[i].append(time.perf_counter() - t)
    return [statistics.median(t) / size * 1e9 for t in times]


def _rel_err(fm, fr, w) -> float:
    return float(np.sqrt(np.sum(w[:, None] * (fm - fr) ** 2) / max(np.sum(w[:, None] * fr**2), 1e-300)))


def whole_brdf_search(target: str, *, quick: bool = False, materials: Sequence[str] | None = None,
                      refit: bool = False, timing_pairs: int | None = None, budgets=(0.6, 0.75, 0.9, 1.0),
                      choices: dict | None = None, progress=None) -> BrdfSearchResult:
    """Search the combinations of ``target`` (``ggx``, ``cook_torrance``, ``torrance_sparrow``).

    ``quick``: fewer choices per term and two materials (same scores otherwise). ``materials``: MERL
    names (default :data:`MATERIALS`, quick :data:`QUICK_MATERIALS`). ``refit``: also refit each
    combination (see the module notes). ``timing_pairs``: direction pairs of the timing (default
    2¹⁸, quick 2¹⁴). ``budgets``: fractions of the exact form's weighted cost; for each, the
    recommended form is the front member of lowest realism error within that cost. ``choices``:
    ``{"d": (...), "v": (...), "f": (...)}`` instead of the target's own (the exact form is always in).

    Returns a :class:`BrdfSearchResult`: ``rows`` (every combination), ``front`` (Pareto front in
    weighted cost and realism error, by increasing cost), ``exact``, ``recommended`` ((budget, row)
    pairs), ``plot_png()``, ``table()``, ``code(lang)``.
    """
    from shadelab.analysis.brdf_metrics import direction_grid
    from shadelab.analysis.fitting import fit_model
    from shadelab.analysis.opcount import count_model
    from shadelab.models.base import Model
    from shadelab.models.measured import get_measured

    t0 = time.perf_counter()
    fam = brdf_family(target)
    spec = TARGETS[target]
    choices = choices or (spec["quick"] if quick else spec)
    mats = tuple(materials) if materials else (QUICK_MATERIALS if quick else MATERIALS)
    grid = direction_grid(8, 6, theta_max=80.0) if quick else direction_grid(10, 8, theta_max=80.0)
    N = np.broadcast_to(grid.N, grid.L.shape)
    w = grid.weight
    exact_opts = dict(zip(("d", "v", "f"), spec["exact"], strict=True))
    combos = [c for c in itertools.product(choices["d"], choices["v"], choices["f"])]
    if spec["exact"] not in combos:
        combos.insert(0, spec["exact"])
    combos.sort(key=lambda c: c != spec["exact"])
    ref_vals, fits, exact_vals = {}, {}, {}
    for i, name in enumerate(mats):
        meas = get_measured(name)
        ref_vals[name] = np.asarray(meas.fcos(N, grid.L, grid.V), float)
        fits[name] = fit_model(fam.make(**exact_opts), meas, grid=grid, starts=1, max_nfev=120 if quick else 300)
        exact_vals[name] = fits[name].model.fcos(N, grid.L, grid.V)
        if progress:
            progress(0.3 * (i + 1) / len(mats))
    rows = []
    for j, (d, v, f) in enumerate(combos):
        r = BrdfRow(d, v, f, engine=ENGINES.get((d, v, f), ""))
        errs, exs, refs = [], [], []
        for name in mats:
            m = Model(fam, {"d": d, "v": v, "f": f}, fits[name].model.values)
            fm = m.fcos(N, grid.L, grid.V)
            e = _rel_err(fm, ref_vals[name], w)
            errs.append(e)
            exs.append(_rel_err(fm, exact_vals[name], w))
            r.per_material[name] = e
            if refit:
                rf = fit_model(m, get_measured(name), grid=grid, starts=1, max_nfev=150)
                refs.append(_rel_err(rf.model.fcos(N, grid.L, grid.V), ref_vals[name], w))
        r.max_err, r.exact_err = float(np.mean(errs)), float(np.mean(exs))
        r.refit_err = float(np.mean(refs)) if refs else math.nan
        cnt = count_model(fam.make(d=d, v=v, f=f), channels=1)
        r.ops, r.weight = cnt.total, cnt.weighted
        rows.append(r)
        if progress:
            progress(0.3 + 0.3 * (j + 1) / len(combos))
    size = timing_pairs or (1 << 14 if quick else 1 << 18)
    with _temporary_kernels(fam):
        times = _time_models([fam.make(d=r.d, v=r.v, f=r.f) for r in rows], size)
    for r, t in zip(rows, times, strict=True):
        r.ns_per_eval = t
    if progress:
        progress(1.0)
    exact = rows[0]
    front = pareto_front(rows)
    recommended = []
    for b in budgets:
        ok = [r for r in front if r.weight <= b * exact.weight + 1e-9]
        if ok:
            recommended.append((b, min(ok, key=lambda r: (r.max_err, r.weight))))
    return BrdfSearchResult(target, rows, front, exact, mats, {k: v.params for k, v in fits.items()}, recommended,
                            time.perf_counter() - t0,
                            {"quick": quick, "grid": (grid.L.shape[0],), "timing_pairs": size, "refit": refit,
                             "budgets": tuple(budgets)})


def kernel_speedups(result: BrdfSearchResult, pairs: int = 10**6, repeats: int = 5) -> list[dict]:
    """ns per pair of the exact form and of each recommended form in :func:`shadelab.kernels.eval_fcos`
    on ``pairs`` unit direction pairs (float64), in one run, and the speedup exact/form. The exact form
    is timed first and last; the faster of its two timings is the reference."""
    fam = brdf_family(result.target)
    forms = [result.exact] + [r for _, r in result.recommended if r is not result.exact]
    models = [fam.make(d=r.d, v=r.v, f=r.f) for r in forms]
    with _temporary_kernels(fam):
        times = _time_models(models + models[:1], pairs, repeats)
    ref = min(times[0], times[-1])
    return [{"name": r.name, "weight": r.weight, "ns_per_eval": t, "speedup": ref / t}
            for r, t in zip(forms, [ref] + times[1:-1], strict=True)]


# --- output -----------------------------------------------------------------------------------------


def format_brdf_table(result: BrdfSearchResult, rows: Sequence[BrdfRow] | None = None) -> str:
    rows = result.rows if rows is None else rows
    front = {id(r) for r in result.front}
    head = (f"{'form (D, V, F)':<52} {'weight':>6} {'ops':>4} {'ns/eval':>8} {'realism':>8} {'vs exact':>8}"
            f" {'refit':>7}  engine")
    lines = [head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: (r.weight, r.max_err)):
        mark = "*" if id(r) in front else " "
        lines.append(f"{mark}{r.name[:51]:<51} {r.weight:>6.0f} {r.ops:>4d} {r.ns_per_eval:>8.2f} {r.max_err:>8.4f} "
                     f"{r.exact_err:>8.4f} {r.refit_err:>7.4f}  {r.engine}")
    lines.append("(* on the Pareto front; realism = mean relative cosine-weighted L2 error against the measured "
                 f"materials {', '.join(result.materials)}, the exact form's fits substituted; vs exact = the same "
                 "against the exact form; ns/eval: compiled eval_fcos, float64, median of 7 timings, the forms "
                 "taking turns)")
    if result.recommended:
        lines.append("")
        lines.append("recommended per cost budget (fraction of the exact form's weighted cost):")
        for b, r in result.recommended:
            lines.append(f"  ≤ {b:.0%} ({b * result.exact.weight:.0f}): {r.name}  (weight {r.weight:.0f}, "
                         f"realism {r.max_err:.4f}; exact {result.exact.max_err:.4f})")
    return "\n".join(lines)


def _spread(ys: list[float], gap: float, lo: float, hi: float) -> list[float]:
    """Positions as near ``ys`` as possible, in the same order, at least ``gap`` apart, within [lo, hi]."""
    order = sorted(range(len(ys)), key=lambda i: ys[i])
    pos = [ys[i] for i in order]
    for _ in range(200):
        moved = False
        for k in range(1, len(pos)):
            if pos[k] - pos[k - 1] < gap:
                mid = 0.5 * (pos[k] + pos[k - 1])
                pos[k - 1], pos[k] = mid - gap / 2 - 1e-9, mid + gap / 2 + 1e-9
                moved = True
        shift = max(0.0, lo - pos[0]) if pos else 0.0
        shift -= max(0.0, pos[-1] + shift - hi) if pos else 0.0
        pos = [p + shift for p in pos]
        if not moved:
            break
    out = [0.0] * len(ys)
    for k, i in enumerate(order):
        out[i] = pos[k]
    return out


def plot_brdf_front(result: BrdfSearchResult, path: str | Path | None = None) -> bytes:
    """Weighted cost against realism error: every combination, the front as a step line, the exact
    form and the engines' choices labelled in a column at the right with leader lines (labels spread
    apart vertically, so they never collide). Returns the PNG bytes; writes ``path`` when given."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shadelab.analysis.logaxes import log_scale

    fig, ax = plt.subplots(figsize=(10.0, 5.8), dpi=120)
    rows = result.rows
    ax.scatter([r.weight for r in rows], [r.max_err for r in rows], s=14, c="0.6", label="combinations", zorder=1)
    fr = result.front
    ax.step([r.weight for r in fr], [r.max_err for r in fr], where="post", color="C0", lw=1.8,
            label="Pareto front", zorder=2)
    ax.scatter([r.weight for r in fr], [r.max_err for r in fr], s=28, color="C0", zorder=2)
    rec = {id(r) for _, r in result.recommended}
    ax.scatter([r.weight for r in rows if id(r) in rec], [r.max_err for r in rows if id(r) in rec], s=90,
               facecolor="none", edgecolor="C2", lw=1.6, label="recommended (per budget)", zorder=3)
    log_scale(ax, "y")
    ys = [r.max_err for r in rows]
    ylo, yhi = min(ys) / 1.3, max(ys) * 1.3
    ax.set_ylim(ylo, yhi)
    xmax = max(r.weight for r in rows)
    ax.set_xlim(0.0, xmax * 1.55)
    labelled = [(r, "exact " + result.target if r is result.exact else r.engine) for r in rows
                if r.engine or r is result.exact]
    fig.canvas.draw()
    if labelled:
        # spread in log10(y), the axis's own scale; gap = one label height
        ly = np.log10([r.max_err for r, _ in labelled])
        gap = (np.log10(yhi) - np.log10(ylo)) * 0.055
        pos = _spread(list(ly), gap, np.log10(ylo) + gap / 2, np.log10(yhi) - gap / 2)
        for (r, text), y in zip(labelled, pos, strict=True):
            color = "C3" if r is not result.exact else "k"
            ax.scatter([r.weight], [r.max_err], marker="D", s=34, color=color, edgecolor="k", lw=0.5, zorder=4)
            ax.annotate(f"{text}: {r.d}/{r.v}/{r.f}", (r.weight, r.max_err), xytext=(xmax * 1.05, 10**y),
                        textcoords="data", fontsize=6.5, color=color, va="center",
                        arrowprops=dict(arrowstyle="-", color=color, lw=0.6, alpha=0.7))
    ax.set_xlabel("cost per evaluation, one channel [add-equivalents: traced op count × weights]")
    ax.set_ylabel("realism error [mean relative cos-weighted L2 vs measured]")
    ax.set_title(f"Whole-BRDF simplification of {result.target}: cost against realism "
                 f"({len(result.materials)} MERL materials, exact fits substituted)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    data = buf.getvalue()
    if path is not None:
        from shadelab.render.image_io import atomic_path

        path = Path(path)
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(data)
    return data


# --- emitted code -----------------------------------------------------------------------------------


def _core_program(core):
    from shadelab.analysis.opcount import Tracer, tracing, variable

    with tracing() as tape:
        xs = [variable(tape, v) for v in (0.8, 0.7, 0.95, 0.9)]
        us = [variable(tape, v, True) for v in (0.2, 1.0, 0.3, 0.04)]
        out = core(*xs, *us)
    from shadelab.analysis.search.emitter import reachable

    nodes = [(tr.id, key[0], key[1], tr.uniform) for key, tr in tape.nodes.items()]
    okey = ("t", out.id) if isinstance(out, Tracer) else ("c", float(out))
    return xs, us, reachable(nodes, okey), okey


_ARGS = ("nl", "nv", "nh", "vh", "kd", "ks", "alpha", "f0")


def emit_brdf(rows: Sequence[BrdfRow], lang: str, target: str) -> str:
    """Each combination as one complete function ``name(nl, nv, nh, vh, kd, ks, alpha, f0)`` returning
    the cosine-weighted BRDF of one channel, in ``c``, ``glsl`` or ``python`` (constants in full
    precision, per-material setup first); the emitted Python is checked against the formula."""
    from .emitter import LANGUAGES, _comment, _expression, _literal, prelude

    if lang not in LANGUAGES:
        raise ShadelabError(f"unknown language {lang!r}; choose one of {', '.join(LANGUAGES)}")
    parts = [prelude(lang)]
    for r in rows:
        _, core = brdf_formula(r.d, r.v, r.f)
        name = f"brdf_{target}_{r.d}_{r.v}_{r.f}"
        doc = [f"{r.name}: weighted cost {r.weight:g}, realism error {r.max_err!r}",
               "fcos = f * max(N.L, 0) of one channel; nl, nv, nh, vh = N.L, N.V, N.H, V.H"]
        src = _emit_core(core, lang, name, doc, _literal, _expression, _comment)
        py = _emit_core(core, "python", "f", (), _literal, _expression, _comment)
        env: dict = {}
        exec(compile(prelude("python") + "\n\n" + py, "<shadelab.emit>", "exec"), env)  # noqa: S102 (own code)
        for args in ((0.8, 0.7, 0.95, 0.9, 0.2, 1.0, 0.3, 0.04), (0.3, 0.9, 0.8, 0.6, 0.5, 0.7, 0.1, 0.9),
                     (0.05, 0.02, 0.99, 0.3, 0.0, 1.0, 0.6, 0.5)):
            want, got = float(core(*args)), env["f"](*args)
            if not abs(got - want) <= 1e-12 * max(1.0, abs(want)):
                raise ShadelabError(f"{r.name}: the emitted code does not reproduce the formula ({got} vs {want})")
        parts.append(src)
    return "\n\n".join(parts)


def _emit_core(core, lang, fname, doc, _literal, _expression, _comment) -> str:
    xs, us, nodes, okey = _core_program(core)
    names = {t.id: a for t, a in zip(xs + us, _ARGS, strict=True)}

    def ref(k):
        return names[k[1]] if k[0] == "t" else _literal(k[1], lang)

    nodes = sorted(nodes, key=lambda node: not node[3])
    t = {"c": "double", "glsl": "float"}.get(lang)
    b = {"c": "int", "glsl": "bool"}.get(lang)
    from .emitter import _BOOL

    body, setup_done = [], False
    for idx, (i, op, args, uniform) in enumerate(nodes):
        if idx == 0 and uniform:
            body += _comment(lang, ["per-material setup (parameters only)"])
        if not uniform and not setup_done:
            body += _comment(lang, ["per evaluation"])
            setup_done = True
        names[i] = f"v{len(names) - len(_ARGS)}"
        expr = _expression(op, args, lang, ref)
        body.append(f"{names[i]} = {expr}" if lang == "python" else f"const {b if op in _BOOL else t} {names[i]} = "
                    f"{expr};")
    result = ref(okey)
    if lang == "python":
        lines = [f"def {fname}({', '.join(_ARGS)}):"] + [f"    {s}" for s in body] + [f"    return {result}"]
    else:
        sig = ", ".join(f"{t} {a}" for a in _ARGS)
        lines = [f"{t} {fname}({sig}) {{"] + [f"    {s}" for s in body] + [f"    return {result};", "}"]
    return "\n".join(_comment(lang, doc) + lines) + "\n"
