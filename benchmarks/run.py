"""shadelab benchmarks: the compiled kernels side by side with C, NumPy and Mitsuba 3, in one run.

Run from the repository root::

    .venv/bin/python -m benchmarks            # full run, writes docs/benchmarks.md
    .venv/bin/python -m benchmarks --quick    # smoke run (small sizes), writes benchmarks/_build/quick.md

Sections (each a table in the report, times are best-of-N, measurements interleaved so that the
machine's load hits every contender alike):

1. G-buffer shading with formula (5) (``blinn``), 1920×1080, 4 point lights, n = 100 and 1000,
   float32: shadelab's kernel vs the C reference (``benchmarks/c``, gcc -O3 -march=native
   -ffast-math -fopenmp, all cores) vs plain NumPy.
2. GGX BRDF evaluation on 10⁶ direction pairs: shadelab ``eval_fcos`` vs NumPy ``Model.fcos`` vs
   Mitsuba 3 ``llvm_ad_rgb`` (in a subprocess when Mitsuba is not importable here; skipped with the
   reason when it cannot run).
3. Every specular power of ``SPEC_POWERS`` inside the same kernel, n = 1, 100, 1000.
4. Scaling in pixels (256² … 4K) and lights (1 … 64).
5. Peak memory of a 7680×4320 render (subprocess, ``ru_maxrss``).
"""

from __future__ import annotations

import argparse
import copy
import datetime
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "benchmarks" / "_build"
if str(ROOT) not in sys.path:  # also runnable as `python benchmarks/run.py`
    sys.path.insert(0, str(ROOT))

import numba  # noqa: E402

import shadelab  # noqa: E402
from benchmarks import baselines, sections  # noqa: E402
from benchmarks.mitsuba_ggx import direction_pairs  # noqa: E402
from shadelab.illumination.shading import shade_numpy as shadelab_numpy  # noqa: E402
from shadelab.kernels import eval_fcos, shade_points  # noqa: E402
from shadelab.mathops import formula  # noqa: E402
from shadelab.models.base import Model  # noqa: E402
from shadelab.terms.power import SPEC_POWERS  # noqa: E402
from shadelab.vecmath import LIBMVEC  # noqa: E402


def with_power(model, power_name: str):
    """``model`` with another specular power (also one registered after the model family was built)."""
    return Model(model.family, {**model.options, "power": power_name}, model.values)


# ------------------------------------------------------------------------------------------------
# timing helpers
# ------------------------------------------------------------------------------------------------


def best_of(cases: dict, repeats: int, budget_s: float = 20.0, rounds: list | None = None) -> dict[str, float]:
    """Best time of each callable, running them in rotation (interleaved) ``repeats`` times.

    A case slower than ``budget_s / repeats`` per call is run fewer times (at least once more after
    its warm-up). ``rounds``: a list that receives each rotation's times (a dict of the cases it ran).
    """
    for fn in cases.values():  # warm-up: compile, page in
        fn()
    best = {k: np.inf for k in cases}
    spent = dict.fromkeys(cases, 0.0)
    for _ in range(repeats):
        times = {}
        for k, fn in cases.items():
            if spent[k] > budget_s and np.isfinite(best[k]):
                continue
            t0 = time.perf_counter()
            fn()
            dt = time.perf_counter() - t0
            spent[k] += dt
            best[k] = min(best[k], dt)
            times[k] = dt
        if rounds is not None:
            rounds.append(times)
    return best


def rotation_times(rounds: list, keys) -> dict:
    """Each case's time as its median share of a rotation (every case measured once, milliseconds apart)
    times the median rotation's length: the cases' proportions, robust to the machine's speed changing
    between rotations, where the best times of two cases can fall in different phases of it."""
    full = [r for r in rounds if all(k in r for k in keys)]
    totals = [sum(r[k] for k in keys) for r in full]
    return {k: float(np.median([r[k] / tot for r, tot in zip(full, totals, strict=True)]) * np.median(totals))
            for k in keys}


def rotation_ratio(rounds: list, a, b) -> float:
    """The median over rotations of ``t(a) / t(b)`` measured in the same rotation (milliseconds apart):
    on a shared machine the best times of two cases can fall in different phases of its speed."""
    ratios = [r[a] / r[b] for r in rounds if a in r and b in r]
    return float(np.median(ratios)) if ratios else float("nan")


#: the CPU features that decide vector widths (lscpu's flags, in this order)
SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512_vnni")


def machine() -> dict:
    from shadelab.machine import cpu_model

    model = cpu_model()
    flags, march = [], "unknown"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Flags:"):
                have = set(line.split(":", 1)[1].split())
                flags = [f for f in SIMD_FLAGS if f in have]
    except (OSError, subprocess.CalledProcessError):
        pass
    try:  # what -march=native means for the C reference on this CPU
        out = subprocess.run(["gcc", "-march=native", "-Q", "--help=target"], capture_output=True, text=True,
                             check=True).stdout
        march = next((ln.split()[-1] for ln in out.splitlines() if ln.strip().startswith("-march=")), march)
    except (OSError, subprocess.CalledProcessError):
        pass
    import llvmlite

    return {
        "cpu": model,
        "cpu_flags": " ".join(flags) or "unknown",
        "march_native": march,
        "cores": os.cpu_count(),
        "threads": numba.get_num_threads(),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "llvmlite": llvmlite.__version__,
        "shadelab": shadelab.__version__,
        "libmvec": LIBMVEC or "none",
        "load": os.getloadavg()[0],
    }


# ------------------------------------------------------------------------------------------------
# 1. G-buffer shading, formula (5)
# ------------------------------------------------------------------------------------------------


def blinn_model(mat, n, power_name="pow"):
    """Formula (5): the paper's blinn with the benchmark material, exponent ``n`` and a specular power."""
    m = shadelab.get_model("blinn", ka=mat["ka"], kd=mat["kd"], ks=mat["ks"], n=float(n))
    return m if power_name == "pow" else with_power(m, power_name)


class GBuffer:
    def __init__(self, width, height, nlights, dtype=np.float32):
        P, N = baselines.gbuffer(width, height, dtype=dtype)
        self.P = P.reshape(-1, 3)
        self.N = N.reshape(-1, 3)
        self.npx = width * height
        self.width, self.height = width, height
        self.lpos, self.lint = baselines.default_lights(nlights)
        self.lights = (np.ones(nlights, dtype=np.int64), self.lpos, self.lint)  # point lights, no falloff
        self.mat = baselines.default_material()
        self.eye = baselines.GBUFFER_EYE
        self.out = np.empty_like(self.P)  # shared by the C reference and the kernels of this dtype
        self._out = {self.P.dtype: self.out}

    def rows(self, step: int) -> GBuffer:
        """Every ``step``-th row of this frame (same camera, lights and material)."""
        sub = copy.copy(self)
        sub.P = np.ascontiguousarray(self.P.reshape(self.height, self.width, 3)[::step].reshape(-1, 3))
        sub.N = np.ascontiguousarray(self.N.reshape(self.height, self.width, 3)[::step].reshape(-1, 3))
        sub.npx = sub.P.shape[0]
        sub.out = np.empty_like(sub.P)
        sub._out = {sub.P.dtype: sub.out}
        return sub

    def kernel(self, model, dtype=np.float32):
        P = self.P if self.P.dtype == dtype else self.P.astype(dtype)
        N = self.N if self.N.dtype == dtype else self.N.astype(dtype)
        # one output buffer per dtype for every case: the cases then differ only in their formula,
        # not in where their output lands (buffer placement alone moved times by ±10 %)
        out = self._out.setdefault(np.dtype(dtype), np.empty_like(P))
        amb = self.mat["Ia"] * self.mat["ka"]
        return lambda: shade_points(model, P, N, eye=self.eye, lights=self.lights, ambient_term=amb, dtype=dtype,
                                    out=out)


def bench_shading(width, height, repeats, threads):
    lib = baselines.build_c_reference(BUILD)
    g = GBuffer(width, height, 4)
    rows = []
    errors = {}
    for n in (100.0, 1000.0):
        args = dict(eye=g.eye, lpos=g.lpos, lint=g.lint, n=n, **g.mat)
        m = blinn_model(g.mat, n)
        point_lights = [shadelab.PointLight(p, i) for p, i in zip(g.lpos, g.lint, strict=True)]

        def c_ref(a=args):
            return baselines.shade_c(lib, g.P, g.N, threads=threads, out=g.out, **a)

        def numpy_f32(a=args):
            return baselines.shade_numpy(g.P, g.N, dtype=np.float32, **a)

        def numpy_ref(m=m, pl=point_lights):
            return shadelab_numpy(m, g.P, g.N, g.eye, pl, ambient=g.mat["Ia"])

        cases = {
            "shadelab kernel f32 (pow)": g.kernel(m),
            "shadelab kernel f64 (pow)": g.kernel(m, np.float64),
            "C f32 (gcc, OpenMP, omp simd)": c_ref,
            "NumPy f32 (benchmarks/baselines.py)": numpy_f32,
            "shadelab shade_numpy f64 (reference)": numpy_ref,
        }
        t = best_of(cases, repeats)
        # accuracy of the float32 kernel against float64 (the shadelab kernel in float64)
        ref = shade_points(m, g.P.astype(np.float64), g.N.astype(np.float64), eye=g.eye, lights=g.lights,
                           ambient_term=g.mat["Ia"] * g.mat["ka"], dtype=np.float64)
        scale = float(np.abs(ref).max())
        for label, mm in (("pow", m),):
            out = shade_points(mm, g.P, g.N, eye=g.eye, lights=g.lights, ambient_term=g.mat["Ia"] * g.mat["ka"],
                               dtype=np.float32)
            errors[f"n={n:g} {label}"] = float(np.abs(out - ref).max()) / scale
        c = baselines.shade_c(lib, g.P, g.N, threads=threads, **args)
        errors[f"n={n:g} C"] = float(np.abs(c - ref).max()) / scale
        tc = t["C f32 (gcc, OpenMP, omp simd)"]
        for k, v in t.items():
            rows.append({"n": n, "case": k, "seconds": v, "mpx_s": g.npx / v / 1e6, "vs_C": tc / v})
    return {"rows": rows, "errors": errors, "c_build": lib.build_info, "size": (width, height)}


# ------------------------------------------------------------------------------------------------
# 1b. the public API and the cheap forms against C code of the same form
# ------------------------------------------------------------------------------------------------

#: weighted-cost budget of the fallback recommendation when no front form is visually lossless (the
#: simplification goal: max error ≤ 1e-3 over n = 10..1000 at a cost ≤ 12; pow alone costs 20)
RECOMMENDED_BUDGET = 12.0
#: the Lyon form of the issue (γ = 16: four squarings)
LYON = "lyon1993_k4"
def _source_digest(fn) -> str:
    """Digest of a benchmark formula's source, for its registered name: the kernel cache keys kernels to
    shadelab's sources and the power's name, not to a function defined here."""
    import hashlib
    import inspect

    return hashlib.sha256(inspect.getsource(fn).encode()).hexdigest()[:10]


@formula
def spec_pow_none(x, n):
    """No specular power at all: 0 for every x (the speed-of-light row: everything but the power).

    Written without a float literal: the float32 kernels retype the constants of shadelab's own
    formulas only (:mod:`shadelab.kernels._f32`), and a ``0.0`` here would widen the float32 kernel's
    specular term, and with it the sum over lights, to float64."""
    return n - n


#: the registered name of the speed-of-light power (no specular power: the specular term is ks·0)
NO_POWER = "bench_no_power_" + _source_digest(spec_pow_none)


def recommended_form():
    """The recommended form as the report names it: the cheapest member of the quick search's front
    (seed 0, n = 10..1000) that is visually lossless on both evidence scenes
    (:func:`shadelab.analysis.search.lossless.recommend`; the best within :data:`RECOMMENDED_BUDGET` if
    none is), registered as a power under a name that carries a digest of its emitted C code (its
    coefficients), and that C code."""
    import hashlib

    from shadelab.analysis import search as S
    from shadelab.analysis.search import lossless as ll
    from shadelab.terms.power import register_power

    result = S.search((10.0, 1000.0), seed=0, quick=True)
    forms = [c for c in result.front if c.source != "exact"]
    pick = ll.recommend(ll.image_evidence(forms))
    if pick is not None:
        best, rule = next(c for c in forms if c.name == pick["form"]), (
            f"the cheapest visually lossless form of the quick search's front (p99 HDR-FLIP {pick['flip_p99']:.3g}, "
            f"p99 ΔE2000 {pick['delta_e_p99']:.3g} on the two evidence scenes)")
    else:
        best = min((c for c in forms if c.weight <= RECOMMENDED_BUDGET), key=lambda c: c.max_err)
        rule = f"no front form is visually lossless: the quick search's best within cost {RECOMMENDED_BUDGET:g}"
    c_src = S.emit(best.fn, "c", name="spec_pow_recommended")
    name = "bench_rec_" + hashlib.sha256(c_src.encode()).hexdigest()[:10]
    register_power(name, best.fn, exact=False, summary=f"recommended: {best.name}")
    return {"power": name, "candidate": best.name, "expr": best.expr, "max_err": best.max_err,
            "weight": best.weight, "c": c_src, "rule": rule}


def bench_forms(width, height, repeats, threads):
    """shade() (the public API) vs the shade_points kernel vs C code of the same form, float32,
    for exact pow, Lyon γ = 16, the recommended form and no power at all (the speed of light)."""
    from shadelab.analysis.search import emit
    from shadelab.terms.power import register_power

    register_power(NO_POWER, spec_pow_none, exact=False, summary="no specular power (speed of light)")
    rec = recommended_form()
    lib = baselines.build_c_reference(BUILD)
    forms_lib = baselines.build_c_forms({"lyon": emit(SPEC_POWERS[LYON].fn, "c", name="spec_pow_lyon"),
                                         "rec": rec["c"], "none": "0"}, BUILD)
    g = GBuffer(width, height, 4)
    n = 100.0
    args = dict(eye=g.eye, lpos=g.lpos, lint=g.lint, n=n, **g.mat)
    point_lights = [shadelab.PointLight(p, i) for p, i in zip(g.lpos, g.lint, strict=True)]
    forms = {"exact pow": ("pow", lib, None), f"Lyon γ = 16 ({LYON})": (LYON, forms_lib, "lyon"),
             f"recommended ({rec['candidate']})": (rec["power"], forms_lib, "rec"),
             "no specular power (speed of light)": (NO_POWER, forms_lib, "none")}
    cases, models = {}, {}
    for label, (power, clib, key) in forms.items():
        m = blinn_model(g.mat, n, power)
        models[label] = m
        # shade() into a reused result (out=, the kernel's and C's buffer), and into a new one each call
        cases[(label, "shade")] = (lambda m=m: shadelab.shade(m, g.P, g.N, g.eye, point_lights, ambient=g.mat["Ia"],
                                                              out=g.out))
        cases[(label, "shade_new")] = (lambda m=m: shadelab.shade(m, g.P, g.N, g.eye, point_lights,
                                                                  ambient=g.mat["Ia"]))
        cases[(label, "kernel")] = g.kernel(m)
        cases[(label, "C")] = (lambda clib=clib, key=key: baselines.shade_c(clib, g.P, g.N, threads=threads,
                                                                            out=g.out, form=key, **args))
    rounds = []
    t = best_of(cases, repeats, rounds=rounds)
    rows, errors = [], {}
    for label, (_power, clib, key) in forms.items():
        # ratios: medians of each rotation's own ratio (cases milliseconds apart): the best times of two
        # cases can fall in different phases of a shared machine's speed (from best times, Lyon's
        # shade()/kernel read 1.49 in a make bench of 2026-12-21 and 1.04 in a run ten minutes before)
        def ratio(a, b, label=label):
            return rotation_ratio(rounds, (label, a), (label, b))

        rows.append({"form": label, "shade": t[(label, "shade")], "shade_new": t[(label, "shade_new")],
                     "kernel": t[(label, "kernel")], "C": t[(label, "C")],
                     "kernel_vs_C": ratio("C", "kernel"), "shade_vs_C": ratio("C", "shade"),
                     "shade_over_kernel": ratio("shade", "kernel")})
        # same form on both sides: the kernel's float32 result against the C code's
        k = shade_points(models[label], g.P, g.N, eye=g.eye, lights=g.lights,
                         ambient_term=g.mat["Ia"] * g.mat["ka"], dtype=np.float32)
        c = baselines.shade_c(clib, g.P, g.N, threads=threads, form=key, **args)
        errors[label] = float(np.abs(k - c).max()) / float(np.abs(c).max())
    c_pow = t[("exact pow", "C")]
    c_speed = {"seconds": c_pow, "mpx_s": g.npx / c_pow / 1e6, "ns_px_light": c_pow / (g.npx * 4) * 1e9}
    return {"rows": rows, "errors": errors, "size": (width, height), "n": n, "recommended": rec,
            "c_build": forms_lib.build_info, "c_reference": c_speed}


# ------------------------------------------------------------------------------------------------
# 2. GGX evaluation
# ------------------------------------------------------------------------------------------------


def _mitsuba(n_pairs, repeats, alpha, distribution="ggx", conductor=False):
    script = ROOT / "benchmarks" / "mitsuba_ggx.py"
    candidates = [sys.executable]
    extra = os.environ.get("SHADELAB_MITSUBA_PYTHON")  # a Python with Mitsuba, if not this one
    if extra and Path(extra).exists():
        candidates.append(extra)
    reasons = []
    for py in candidates:
        res = subprocess.run([py, str(script), "--n-pairs", str(n_pairs), "--repeats", str(repeats), "--alpha",
                              str(alpha), "--distribution", distribution, *(["--conductor"] if conductor else [])],
                             capture_output=True, text=True)
        if res.returncode != 0:
            reasons.append(f"{py}: exit {res.returncode}: {res.stderr.strip()[-300:]}")
            continue
        data = json.loads(res.stdout.strip().splitlines()[-1])
        if "skipped" in data:
            reasons.append(f"{py}: {data['skipped']}")
            continue
        data["python"] = "this Python" if py == sys.executable else "$SHADELAB_MITSUBA_PYTHON"
        return data
    return {"skipped": "; ".join(reasons)}


#: rounds of (shadelab, Mitsuba, shadelab) in a comparison with Mitsuba: this machine's speed drifts by
#: up to 2× between runs (one round's ratio moved from 0.74× to 1.16× between two runs of 2026-12-21), so
#: each round's ratio compares runs seconds apart and the median round is reported
MITSUBA_ROUNDS = 5


#: alternations of (Mitsuba, every shadelab case) in one process: the ratio is the median over the
#: alternations of Mitsuba's time / the case's, measured milliseconds apart (on a shared machine one
#: round of the subprocess method's seconds-apart runs read 0.35× to 2.4×)
ALTERNATIONS = 30
#: the pause before each contender's calls in an alternation: Dr.Jit's worker threads spin for a few
#: milliseconds after a call (2 × 10 ms of CPU in the 200 ms after one), which slowed the next
#: contender's two threads (measured: shadelab's median 3.3 ms right after Mitsuba, 2.2 ms 2 ms later)
PAUSE_S = 0.03
#: calls of a contender after the pause: the first :data:`WARMUP_CALLS` are its warm-up (timed, reported
#: as "after a pause"), the best of the rest its steady-state time. The first calls after an idle pause
#: pay for the machine's wake-up, not the kernel's work, and for both contenders: measured 2026-12-21 (AMD
#: EPYC, 2 threads, GGX on 10⁶ pairs), the medians of calls 1..6 after a 30 ms pause were 1.73, 1.20, 0.87,
#: 0.69, 0.63, 0.60 ms for one shadelab case, 1.41, 1.04, 0.79, 0.68, 0.64, 0.67 ms for another on the same
#: data; the best of calls 1–3 then measured mostly the wake-up
CALLS = 5
WARMUP_CALLS = 2


def _against_mitsuba(cases: dict, spec: dict, repeats: int, n_pairs: int, label: str):
    """Rows of ``cases`` against Mitsuba's ``eval`` of ``spec`` (``alpha``, and ``distribution`` or
    ``conductor``, as :func:`_mitsuba` takes them): each case's best time and ``vs_mitsuba``, the median of
    the per-alternation ratios (:data:`ALTERNATIONS` alternations in this process, where Mitsuba imports
    here: steady state, and ``vs_mitsuba_after_pause`` of the first :data:`WARMUP_CALLS` calls; else
    :data:`MITSUBA_ROUNDS` rounds of a Mitsuba subprocess, :func:`_against_mitsuba_rounds`).
    Returns the rows and Mitsuba's result (``method`` says which)."""
    from benchmarks.mitsuba_ggx import MitsubaUnavailable, mitsuba_ggx_eval

    best_of(cases, 1)  # every shadelab kernel compiled before Mitsuba loads its own LLVM
    fresnel = CONDUCTOR if spec.get("conductor") else {}
    try:
        call, info = mitsuba_ggx_eval(n_pairs, spec["alpha"], distribution=spec.get("distribution", "ggx"),
                                      **fresnel)
    except MitsubaUnavailable:
        return _against_mitsuba_rounds(cases, lambda: _mitsuba(n_pairs, repeats, spec["alpha"],
                                                               spec.get("distribution", "ggx"),
                                                               spec.get("conductor", False)),
                                       repeats, n_pairs, label)
    t0 = time.perf_counter()
    value = call()  # the trace and JIT compilation (or a load from Dr.Jit's kernel cache)
    warmup = time.perf_counter() - t0
    mean_eval = float(np.asarray(value[0], dtype=np.float64).mean())
    contenders = {"Mitsuba": call, **cases}
    times = {k: [] for k in contenders}  # per alternation: (best of the first WARMUP_CALLS, best of the rest)
    for _ in range(ALTERNATIONS):
        for k, fn in contenders.items():
            time.sleep(PAUSE_S)
            ts = []
            for _ in range(CALLS):
                t0 = time.perf_counter()
                fn()
                ts.append(time.perf_counter() - t0)
            times[k].append((min(ts[:WARMUP_CALLS]), min(ts[WARMUP_CALLS:])))
    tm = np.array(times.pop("Mitsuba"))
    rows = []
    for k, ts in times.items():
        ts = np.array(ts)
        r, r_first = tm[:, 1] / ts[:, 1], tm[:, 0] / ts[:, 0]
        rows.append({"case": k, "seconds": float(ts[:, 1].min()), "mpairs_s": n_pairs / ts[:, 1].min() / 1e6,
                     "vs_mitsuba": float(np.median(r)), "quartiles": (float(np.percentile(r, 25)),
                                                                      float(np.percentile(r, 75))),
                     "vs_mitsuba_after_pause": float(np.median(r_first))})
    mi = {**info, "seconds": float(tm[:, 1].min()), "median_seconds": float(np.median(tm[:, 1])),
          "warmup_seconds": warmup, "mean_eval": mean_eval, "python": "this Python", "method": "alternating"}
    rows.append({"case": label.format(**mi), "seconds": mi["seconds"], "mpairs_s": n_pairs / mi["seconds"] / 1e6,
                 "vs_mitsuba": 1.0, "vs_mitsuba_after_pause": 1.0})
    return rows, mi


def _against_mitsuba_rounds(cases: dict, mitsuba, repeats: int, n_pairs: int, label: str):
    """Rows of ``cases`` against ``mitsuba()`` (a :func:`_mitsuba` result) over :data:`MITSUBA_ROUNDS`
    rounds: each case's best time over all rounds, and ``vs_mitsuba``, the median over rounds of Mitsuba's
    best / the case's best of that round (shadelab measured before and after Mitsuba in each round).
    Returns the rows and the fastest Mitsuba result (with ``round_seconds``, its best of each round)."""
    best, ratios, mi, mi_rounds = {}, {k: [] for k in cases}, None, []
    for _ in range(MITSUBA_ROUNDS):
        t = best_of(cases, repeats)
        m = mitsuba()
        if "seconds" not in m:  # no Mitsuba here: shadelab's times alone, one round
            best = t
            mi = m
            break
        t2 = best_of(cases, repeats)
        mi_rounds.append(m["seconds"])
        if mi is None or m["seconds"] < mi["seconds"]:
            mi = m
        for k in cases:
            tk = min(t[k], t2[k])
            best[k] = min(best.get(k, np.inf), tk)
            ratios[k].append(m["seconds"] / tk)
    rows = [{"case": k, "seconds": v, "mpairs_s": n_pairs / v / 1e6} for k, v in best.items()]
    if "seconds" in mi:
        mi["round_seconds"] = mi_rounds
        mi["method"] = "rounds"
        for r in rows:
            r["vs_mitsuba"] = float(np.median(ratios[r["case"]]))
            r["round_ratios"] = ratios[r["case"]]
        rows.append({"case": label.format(**mi), "seconds": mi["seconds"], "mpairs_s": n_pairs / mi["seconds"] / 1e6,
                     "vs_mitsuba": 1.0})
    return rows, mi


#: the GGX row the target applies to (unit directions, as Mitsuba's eval takes them)
UNIT_F32 = "shadelab eval_fcos f32, assume_unit"
#: the same on column-major (n, 3) arrays: component arrays, the layout of Mitsuba's Dr.Jit inputs
SOA_F32 = "shadelab eval_fcos f32, assume_unit, component arrays (SoA)"
#: the same with one value a pair written (``channels=1``, a grey model): with F = 1 Mitsuba's result is
#: one Dr.Jit array for the three channels, so this is the like-for-like output
MONO_F32 = SOA_F32 + ", channels=1 (one array out, as Mitsuba's)"


#: OMP_WAIT_POLICY as the user set it (None: not set), read by :func:`main` before it sets its own
_USER_WAIT_POLICY: str | None = None


def _ggx_in_child(n_pairs, repeats):
    """:func:`bench_ggx` in a fresh interpreter with OpenMP's default wait policy: this process sets
    ``OMP_WAIT_POLICY=PASSIVE`` for the C reference (:func:`main`), and Numba's threads share that
    runtime, so here they would sleep between calls while Dr.Jit's spin (measured: GGX 0.65–0.76×
    Mitsuba in this process, 1.19–1.42× in a fresh one, minutes apart)."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY" or _USER_WAIT_POLICY is not None}
    code = ("import json, sys, numba; from benchmarks.run import bench_ggx; "
            f"numba.set_num_threads({numba.get_num_threads()}); "
            f"json.dump(bench_ggx({int(n_pairs)}, {int(repeats)}), sys.stdout)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT)
    if res.returncode != 0:
        raise RuntimeError(f"the GGX benchmark's process failed: {res.stderr.strip()[-2000:]}")
    return json.loads(res.stdout)


def bench_ggx(n_pairs, repeats):
    alpha = 0.3
    V, L = direction_pairs(n_pairs, seed=0)
    # the local shading frame, N = +z for every pair, as Mitsuba's BSDF.eval has it: one normal,
    # broadcast (a stride-0 view, which eval_fcos passes to the kernel as one vector)
    N32 = np.broadcast_to(np.array([0.0, 0.0, 1.0], dtype=np.float32), V.shape)
    # Mitsuba's roughconductor: GGX, Smith separable masking, F = 1 (eta = 0, k = 1 default)
    m = shadelab.get_model("ggx", kd=0.0, ks=1.0, alpha=alpha, fresnel="none", masking="smith_separable")
    L64, V64 = (np.ascontiguousarray(a, dtype=np.float64) for a in (L, V))
    N64 = np.broadcast_to(np.array([0.0, 0.0, 1.0]), V.shape)
    # unit: the like-for-like case (Mitsuba's eval takes unit local-frame directions and does not
    # normalise them); the other rows normalise N, L, V per pair as Model.fcos does
    # component arrays (column-major (n, 3)): the layout of Mitsuba's inputs, read without deinterleaving
    Lc, Vc = np.asfortranarray(L), np.asfortranarray(V)
    # a result array kept between calls, as Dr.Jit's allocator keeps its memory
    kept = np.empty((3, n_pairs), np.float32).T
    cases = {
        MONO_F32: lambda: eval_fcos(m, N32, Lc, Vc, dtype=np.float32, assume_unit=True, channels=1),
        SOA_F32: lambda: eval_fcos(m, N32, Lc, Vc, dtype=np.float32, assume_unit=True),
        SOA_F32 + ", out= (a kept result array)": lambda: eval_fcos(m, N32, Lc, Vc, dtype=np.float32, assume_unit=True,
                                                                   out=kept),
        UNIT_F32: lambda: eval_fcos(m, N32, L, V, dtype=np.float32, assume_unit=True),
        "shadelab eval_fcos f32": lambda: eval_fcos(m, N32, L, V, dtype=np.float32),
        "shadelab eval_fcos f64, assume_unit": lambda: eval_fcos(m, N64, L64, V64, dtype=np.float64,
                                                                 assume_unit=True),
        "shadelab eval_fcos f64": lambda: eval_fcos(m, N64, L64, V64, dtype=np.float64),
    }
    rows, mi = _against_mitsuba(cases, {"alpha": alpha}, repeats, n_pairs,
                                "Mitsuba {mitsuba_version} {variant} ({threads} threads)")
    numpy_ref = "NumPy Model.fcos f64"  # 200 ms a call: once, not in every round
    t_np = best_of({numpy_ref: lambda: m.fcos(N64, L64, V64)}, 3)[numpy_ref]
    row = {"case": numpy_ref, "seconds": t_np, "mpairs_s": n_pairs / t_np / 1e6}
    if "seconds" in mi:
        row["vs_mitsuba"] = mi["seconds"] / t_np
    rows.insert(len(cases), row)
    mean = float(eval_fcos(m, N64, L64, V64)[:, 0].mean())
    ref = eval_fcos(m, N64, L64, V64)
    scale = float(np.abs(ref).max())
    errors = {}
    for k, case in cases.items():
        got = case().astype(np.float64)
        errors[k] = float(np.abs(got - (ref[:, 0] if got.ndim == 1 else ref)).max()) / scale
    return {"rows": rows, "mitsuba": mi, "n_pairs": n_pairs, "mean_fcos": mean, "alpha": alpha, "errors": errors,
            "beckmann": _bench_beckmann(N32, L, V, Lc, Vc, alpha, repeats),
            "conductor": _bench_conductor(N32, L, V, Lc, Vc, alpha, repeats)}


#: the RGB conductor of benchmarks/mitsuba_ggx.py --conductor
CONDUCTOR = {"eta": (0.2, 0.9, 1.1), "k": (3.9, 2.4, 2.2)}


def _bench_conductor(N32, L, V, Lc, Vc, alpha, repeats):
    """GGX with an RGB conductor's Fresnel term on both sides: Mitsuba's F = 1 result is one value for the
    three channels (one array written), shadelab's three arrays; with a coloured F both compute and
    write three channels."""
    n_pairs = L.shape[0]
    m = shadelab.get_model("ggx", kd=0.0, ks=1.0, alpha=alpha, fresnel="conductor", masking="smith_separable",
                           **CONDUCTOR)
    cases = {"shadelab eval_fcos f32, assume_unit, component arrays (SoA), conductor":
             lambda: eval_fcos(m, N32, Lc, Vc, dtype=np.float32, assume_unit=True),
             "shadelab eval_fcos f32, assume_unit, conductor":
             lambda: eval_fcos(m, N32, L, V, dtype=np.float32, assume_unit=True)}
    rows, mi = _against_mitsuba(cases, {"alpha": alpha, "conductor": True}, repeats, n_pairs,
                                "Mitsuba {mitsuba_version} {variant} conductor ({threads} threads)")
    ref = m.fcos(np.array([0.0, 0.0, 1.0]), L.astype(np.float64), V.astype(np.float64))
    return {"rows": rows, "mitsuba": mi, "mean_fcos": float(ref[:, 0].mean())}


def _bench_beckmann(N32, L, V, Lc, Vc, alpha, repeats):
    """Beckmann measured as GGX is: Mitsuba's Beckmann roughconductor (Smith separable, Walter et al.
    2007's rational G1, F = 1) against shadelab's ``beckmann`` with the same terms; and Cook–Torrance
    (Beckmann D, V-groove G, Schlick F: no Mitsuba counterpart) on the same pairs."""
    n_pairs = L.shape[0]
    bk = shadelab.get_model("beckmann", kd=0.0, ks=1.0, alpha=alpha, fresnel="none", masking="smith_separable",
                            g1="walter")
    ct = shadelab.get_model("cook_torrance", kd=0.0, ks=1.0, m=alpha)
    cases = {"shadelab beckmann eval_fcos f32, assume_unit, component arrays (SoA), channels=1":
             lambda: eval_fcos(bk, N32, Lc, Vc, dtype=np.float32, assume_unit=True, channels=1),
             "shadelab beckmann eval_fcos f32, assume_unit, component arrays (SoA)":
             lambda: eval_fcos(bk, N32, Lc, Vc, dtype=np.float32, assume_unit=True),
             "shadelab beckmann eval_fcos f32, assume_unit":
             lambda: eval_fcos(bk, N32, L, V, dtype=np.float32, assume_unit=True),
             "shadelab cook_torrance eval_fcos f32, assume_unit (V-groove G, Schlick F)":
             lambda: eval_fcos(ct, N32, L, V, dtype=np.float32, assume_unit=True)}
    rows, mi = _against_mitsuba(cases, {"alpha": alpha, "distribution": "beckmann"}, repeats, n_pairs,
                                "Mitsuba {mitsuba_version} {variant} beckmann ({threads} threads)")
    ref64 = bk.fcos(np.array([0.0, 0.0, 1.0]), L.astype(np.float64), V.astype(np.float64))
    mean = float(ref64[:, 0].mean())
    return {"rows": rows, "mitsuba": mi, "mean_fcos": mean}


# ------------------------------------------------------------------------------------------------
# 3. specular powers inside the kernel
# ------------------------------------------------------------------------------------------------


SUBSAMPLE = 16


def bench_powers(width, height, repeats):
    g = GBuffer(width, height, 4)
    rows = []
    # the forms whose cost grows with n by design run on every SUBSAMPLE-th row of the same frame,
    # scaled back up (time is linear in pixels, section 4): repeated at n = 1000 would take minutes
    small = g.rows(SUBSAMPLE)
    scale = g.npx / small.npx
    names = list(SPEC_POWERS)
    for name in names:
        gb, k = (small, scale) if name in GROWING else (g, 1.0)
        # the three exponents interleaved in one rotation: load changes hit all three alike; the ratio is
        # the median of the rotations' own ratios (the best times alone moved it by 20 % between runs)
        rounds = []
        best = best_of({n: gb.kernel(blinn_model(gb.mat, n, name)) for n in (1.0, 100.0, 1000.0)}, repeats,
                       budget_s=5.0, rounds=rounds)
        times = {n: k * t for n, t in best.items()}
        rows.append({"power": name, "exact": SPEC_POWERS[name].exact, "summary": SPEC_POWERS[name].summary,
                     "t": times, "flat": rotation_ratio(rounds, 1000.0, 1.0)})
    ref = next(r for r in rows if r["power"] == "pow")["t"][100.0]
    for r in rows:
        r["vs_pow"] = ref / r["t"][100.0]
    return {"rows": rows, "size": (width, height)}


# ------------------------------------------------------------------------------------------------
# 4. scaling
# ------------------------------------------------------------------------------------------------


def bench_scaling(sizes, lights, light_size, repeats):
    # all sizes (and below, all light counts) interleaved in one rotation: a change of machine load
    # hits every size alike (the G-buffers of all sizes together are ≈ 0.5 GB)
    # a case's time: its median share of a rotation times the median rotation (rotation_times)
    gsizes = {(w, h): GBuffer(w, h, 4) for w, h in sizes}
    rounds = []
    best_of({wh: g.kernel(blinn_model(g.mat, 100.0)) for wh, g in gsizes.items()}, repeats, rounds=rounds)
    tsizes = rotation_times(rounds, list(gsizes))
    pix = [{"size": (w, h), "px": w * h, "seconds": tsizes[(w, h)], "ns_px": tsizes[(w, h)] / (w * h) * 1e9}
           for w, h in sizes]
    del gsizes
    gbufs = {m_l: GBuffer(*light_size, m_l) for m_l in lights}
    rounds = []
    best_of({m_l: g.kernel(blinn_model(g.mat, 100.0)) for m_l, g in gbufs.items()}, repeats, rounds=rounds)
    times = rotation_times(rounds, list(gbufs))
    npx = light_size[0] * light_size[1]
    lig = [{"lights": m_l, "slots": light_slots(m_l), "seconds": times[m_l],
            "ns_px_light": times[m_l] / (npx * m_l) * 1e9} for m_l in lights]
    # two or more lights: the kernel that shades two per pass, whose work is affine in its light slots;
    # one light has a kernel of its own (its row stands apart)
    paired = [r for r in lig if r["lights"] >= 2]
    fit = affine_fit([r["slots"] for r in paired], [r["seconds"] for r in paired]) if len(paired) >= 2 else None
    return {"pixels": pix, "lights": lig, "light_size": light_size, "lights_fit": fit, "rotations": repeats}


def light_slots(lights: int) -> int:
    """Lights the shade kernel evaluates: two per pass, so an odd number is shaded as the next even
    one (the last light beside itself at intensity 0); one light has a kernel of its own."""
    return lights if lights <= 1 else 2 * ((lights + 1) // 2)


def affine_fit(x, t) -> dict:
    """Least-squares t = a + b·x, relative residuals (weights 1/t): linear scaling with a fixed part
    (per pixel: loading P and N, normalising V, the store) is affine, not proportional."""
    x, t = np.asarray(x, dtype=float), np.asarray(t, dtype=float)
    A = np.stack([np.ones_like(x), x], axis=1) / t[:, None]
    (a, b), *_ = np.linalg.lstsq(A, np.ones_like(t), rcond=None)
    resid = (a + b * x - t) / t
    return {"a": float(a), "b": float(b), "max_rel_residual": float(np.abs(resid).max())}


# ------------------------------------------------------------------------------------------------
# 5. peak memory
# ------------------------------------------------------------------------------------------------

# VmHWM (peak resident set of this process image): unlike getrusage's ru_maxrss, which Linux carries
# over from the parent through fork + execve, it starts afresh in the new process.
_MEMORY_SCRIPT = """
import sys, time
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
import shadelab
base = hwm()
w, h = int(sys.argv[1]), int(sys.argv[2])
scene = shadelab.default_scene()
t0 = time.perf_counter()
img = shadelab.render(scene, width=w, height=h)
dt = time.perf_counter() - t0
print(base, hwm(), dt, img.nbytes, bool(scene.shadows), float(img.mean()))
"""


def bench_memory(width, height):
    res = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, str(width), str(height)], capture_output=True,
                         text=True, cwd=ROOT)
    if res.returncode != 0:
        lines = res.stderr.strip().splitlines() or [f"exit {res.returncode}"]
        return {"error": lines[-1][-800:], "size": (width, height)}  # the error itself, not the traceback
    base, peak, dt, nbytes, shadows, mean = res.stdout.split()
    return {"size": (width, height), "base_bytes": int(base), "peak_bytes": int(peak), "seconds": float(dt),
            "image_bytes": int(nbytes), "shadows": shadows == "True"}


# ------------------------------------------------------------------------------------------------
# 7. start-up
# ------------------------------------------------------------------------------------------------

#: commands of the start-up table: what a user waits for before anything is computed
STARTUP = {
    "python -c pass": "pass",
    "import numpy": "import numpy",
    "import shadelab": "import shadelab",
    "shadelab --help": "import sys; sys.argv = ['shadelab', '--help']; from shadelab.surfaces.cli import main; main()",
}


def bench_startup(repeats):
    """Wall time of each :data:`STARTUP` command in a fresh interpreter: the median of ``repeats``
    runs taken in rotation (hyperfine-like; the first run of each is a warm-up of the file cache)."""
    times = {k: [] for k in STARTUP}
    for r in range(repeats + 1):
        for k, code in STARTUP.items():
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           check=True, cwd=ROOT)
            if r:
                times[k].append(time.perf_counter() - t0)
    numpy_s = float(np.median(times["import numpy"]))
    return {"rows": [{"case": k, "median": float(np.median(v)), "min": min(v), "max": max(v),
                      "vs_numpy": float(np.median(v)) / numpy_s} for k, v in times.items()], "repeats": repeats}


# ------------------------------------------------------------------------------------------------
# report
# ------------------------------------------------------------------------------------------------


def _fmt_t(s):
    return f"{s * 1e3:.1f} ms" if s < 10 else f"{s:.1f} s"


#: specular powers whose cost grows with n by construction (not "fast paths")
GROWING = {"repeated": "n − 1 multiplications", "binary": "log2(n) squarings"}

NOTES = """
## Notes

- **Vector pow.** `power="pow"` (`terms/power.py` `spec_pow_libm`) is `shadelab.mathops.power`
  (`shadelab/vecmath.py`): a libm `pow` call that carries LLVM's `vector-function-abi-variant` attribute
  naming glibc's libmvec (`_ZGVdN8vv_powf`, `_ZGVdN4vv_pow` …), the vector library GCC uses for the C
  reference. Numba's LLVM has no vector library configured (no SVML in the PyPI llvmlite; LLVM ignores
  `-vector-library=` set through llvmlite), so a plain `x**n` would be a scalar call in a vector loop.
- **Underflow.** glibc's vector pow leaves its fast path for lanes whose result is tiny (x**1000 for
  x < 0.7): without care, n = 1000 costs 1.7× n = 1 (the C reference's `powf` shows the same effect).
  `vecmath.power` returns 0 where x**n < 2**-500 (float32: 2**-100), which makes the cost flat in n.
  `vecmath.exp` (the `exp` of `sg`, `explog`, Beckmann, Ward, Torrance–Sparrow) is built the same way
  in float64: libmvec's vector exp, 0 below e**-700; in float32 it is inline code (≤ 1.3 ulp), 0 below
  e**-80.
- **float32.** The float32 kernels run each formula's float32 variant
  (`shadelab/kernels/_f32.py`): the same function object's bytecode with its float constants, float
  globals/closure values and `np.pi`-style numpy constants retyped as `np.float32`, and its calls to other
  formulas redirected to their float32 variants (derived the same way, memoised). Numba then types the
  whole formula in float32, and the loops run 8 float32 lanes (AVX2) as the C reference and Mitsuba do.
  No formula is written twice; the float64 path, NumPy and the op counter use the original function.
  The error of float32 against float64 is stated next to each table (the exponent amplifies it: at
  n = 1000 a relative input error ε becomes ≈ 1000 ε in x**n, for C too). The `f64` rows are the same
  kernels in float64 (4 lanes): the arithmetic the float32 path did before it had float32 variants.
- **The shading kernel.** Per tile of points (one L1 buffer, structure of arrays), each light's
  unit direction and weight are formed first (`kernels/_tiles.py`, one loop per light kind), then the
  formula's loop runs over the tile, two lights per pass (the point's loads, the parameters and the sums
  shared; the two evaluations overlap), as GCC does to the C reference by unrolling its light loop by
  two. Until 2026-12-19 the light-kind test sat inside the formula's loop (LLVM made it masked loads and
  selects) and one light was shaded per pass: Lyon γ = 16 was 0.85× C and the recommended form 0.70–0.76×
  then. The lights' loops are written into the frame's source (`kernels/_tiles.py`): until 2026-12-21
  they were a compiled helper, and each of its array arguments cost an atomic reference count up and
  down per light and tile (seven a light pair; on two threads on cache lines both threads share): 10 %
  of the no-specular kernel's time in a profile. The tile holds 128 float32 points or 64 float64 (its
  20 buffers in 10 KiB, `kernels._codegen.tile_points`): the tile's loads of P and N come from memory,
  and a perf profile put the samples on them; in a short tile they arrive while the previous tile is
  shaded. Measured 2026-12-21 on Zen 5, one thread, against the C reference: no specular power 0.41×
  at 512 points → 0.82× at 128, Lyon γ = 16 0.87× → 1.21× (512 points measured best while each tile
  also paid the reference counts). The speed-of-light row stays below C: the kernel's integral formula
  weighs each light by attenuation × visibility, normalises N and keeps NaN-propagating guards, which
  the C reference, specialised to unshadowed point lights and unit normals, does not have; with a
  specular power to compute, that fixed work is a small part.
- **Cheap forms and underflow.** The powpoly bases are clamped where their m-th power would leave
  float32's normal range (`underflow_start`, per material): the recommended form's t(1000)/t(1) was 2.2,
  then 1.47, from squarings through subnormal numbers; the emitted C code carries the same clamp.
- **GGX vs Mitsuba.** Mitsuba's `eval` takes unit local-frame directions and does not normalise them;
  `eval_fcos(..., assume_unit=True)` is that contract (no square roots and divisions for N, L, V per pair);
  N is the local frame's +z, one broadcast normal, as in Mitsuba's local-frame `eval` (until 2026-12-18
  this benchmark passed a materialised (n, 3) array of normals, which cost the kernel half its speed).
  Mitsuba's inputs are Dr.Jit arrays, one per component: the target's row gives `eval_fcos` that layout
  (column-major `(n, 3)` arrays, read without deinterleaving); the row-major row is the usual NumPy
  layout. Beckmann's float32 `exp` is inline code since 2026-12-21 (`shadelab.vecmath`): the call of
  libmvec's vector `expf` before, which saved and restored the loop's registers, took 42 % of its time
  in a profile, where Dr.Jit inlines its own polynomial; its D is written with one division (`1/c²`;
  `1/α²` is a loop constant). With per-channel parameters LLVM merges the three channels' arithmetic but
  not their calls (measured 2026-12-18: three calls of one formula with the same arguments cost 1.46×
  one call). Inlining every formula at Numba's IR level
  (`register_jitable(inline="always")`) merges them, but made compilation 3–6× slower and GGX and Blinn
  slower to run, so it is not done. The isotropic Smith Λ is computed from the cosines,
  tan²θ = (1 − c²)/c² (`smith_t2_iso`), not through a tangent frame (the anisotropic form keeps `frame3`).
- **Thread count.** shadelab runs `numba.get_num_threads()` threads (each a contiguous range of 128-point
  tiles); results are bit-identical for any thread count (tests/test_kernels.py).
- **Memory.** The renderer processes 64-row bands and the cameras make the rays of one band at a
  time (`Camera.rays(width, height, rows=...)`), so the peak is the float32 image plus the band's
  temporaries and the scene.
- **Denormals.** `repeated` at n = 1000 in float32 multiplies many lanes through the subnormal range
  (x**k below 1.2e-38), where each multiplication costs tens of cycles on x86 (no flush-to-zero is set
  in the kernels, to keep IEEE results); this, not the n − 1 multiplications alone, is its t(1000)/t(1).
"""


def targets(res) -> list[str]:
    """The issue's targets, each with the measured value and PASS / NOT MET."""
    out = []

    def line(ok, text):
        out.append(f"- {'PASS' if ok else '**NOT MET**'}: {text}")

    sh = res.get("shading")
    if sh:
        for n in (100.0, 1000.0):
            rows = {r["case"]: r for r in sh["rows"] if r["n"] == n}
            for k, r in rows.items():
                if k.startswith("shadelab kernel f32"):
                    line(r["vs_C"] >= 0.8, f"shading throughput ≥ 0.8× C, n={n:g}, {k}: {r['vs_C']:.2f}×")
    fm = res.get("forms")
    if fm:
        for r in fm["rows"]:
            if r["form"].startswith(("Lyon", "recommended")):
                line(r["shade_vs_C"] >= 0.8, f"{r['form']} through shade() ≥ 0.8× C of the same form: "
                     f"{r['shade_vs_C']:.2f}× (kernel alone {r['kernel_vs_C']:.2f}×)")
            line(r["shade_over_kernel"] <= 1.15, f"shade() ≤ 1.15× its kernel, {r['form']}: "
                 f"{r['shade_over_kernel']:.2f}")
    gg = res.get("ggx")
    if gg and "seconds" in gg["mitsuba"]:
        for r in gg["rows"]:
            if r["case"] == MONO_F32:
                line(r["vs_mitsuba"] >= 1.0, f"GGX evaluation ≥ 1.0× Mitsuba llvm, {r['case']} (like for like: "
                     f"unit directions, float32, inputs in Mitsuba's layout, one value a pair written as "
                     f"Mitsuba's F = 1 result is): {r['vs_mitsuba']:.2f}×")
            elif r["case"] in (SOA_F32, UNIT_F32):
                out.append(f"- (three channels written where Mitsuba writes one: {r['case']}: "
                           f"{r['vs_mitsuba']:.2f}× Mitsuba)")
            elif r["case"].startswith("shadelab"):
                out.append(f"- (not the target's case: {r['case']}: {r['vs_mitsuba']:.2f}× Mitsuba)")
    elif gg:
        out.append(f"- SKIPPED: GGX vs Mitsuba ({gg['mitsuba']['skipped']})")
    bk = gg.get("beckmann") if gg else None
    cd = gg.get("conductor") if gg else None
    if cd and "seconds" in cd["mitsuba"]:
        for r in cd["rows"][:-1]:
            out.append(f"- (not the target's case: {r['case']}, both sides writing three channels: "
                       f"{r['vs_mitsuba']:.2f}× Mitsuba's conductor)")
    if bk and "seconds" in bk["mitsuba"]:
        r = bk["rows"][0]
        line(r["vs_mitsuba"] >= 1.0, f"Beckmann evaluation ≥ 1.0× Mitsuba llvm (measured as GGX is), {r['case']}: "
             f"{r['vs_mitsuba']:.2f}×")
    pw = res.get("powers")
    if pw:
        for r in pw["rows"]:
            if r["power"] in GROWING:
                out.append(f"- (by design not flat: {r['power']}, {GROWING[r['power']]}: t(1000)/t(1) = "
                           f"{r['flat']:.2f})")
            else:
                line(r["flat"] <= 1.1, f"flat in n, t(n=1000)/t(n=1) ≤ 1.1, power={r['power']}: {r['flat']:.2f}")
    sc = res.get("scaling")
    if sc:
        ns = [r["ns_px"] for r in sc["pixels"] if r["px"] >= 512 * 512]
        if ns:
            spread = max(ns) / min(ns)
            line(spread <= 1.25, f"linear in pixels (512² … 4K): ns/pixel varies by {spread:.2f}× (≤ 1.25)")
        nl = [r["ns_px_light"] for r in sc["lights"] if r["lights"] >= 4]
        if nl:  # the earlier criterion, kept for comparison: it counts the fixed part per frame as
            # non-linearity (ns/(pixel·light) falls as the fixed part is shared by more lights)
            out.append(f"- (for comparison, not a target: ns/(pixel·light) over 4 … 64 lights varies by "
                       f"{max(nl) / min(nl):.2f}×; this spread was the criterion until 2026-12-16)")
        fit = sc.get("lights_fit")
        if fit:
            r = fit["max_rel_residual"]
            line(r <= 0.1, f"linear in lights (2 … 64, two per pass: an odd count costs the next even one): "
                 f"t = a + b·slots fits every point within {100 * r:.1f} % (≤ 10 %); a = {fit['a'] * 1e3:.2f} ms, "
                 f"b = {fit['b'] * 1e3:.3f} ms per light")
    st = res.get("startup")
    if st:
        rows = {r["case"]: r for r in st["rows"]}
        imp, hlp = rows["import shadelab"], rows["shadelab --help"]
        line(imp["median"] <= 0.5, f"`import shadelab` ≤ 0.5 s: {imp['median']:.2f} s (load average "
             f"{os.getloadavg()[0]:.1f}; {imp['vs_numpy']:.1f}× `import numpy`)")
        line(hlp["median"] <= 0.3, f"`shadelab --help` ≤ 0.3 s: {hlp['median']:.2f} s ({hlp['vs_numpy']:.1f}× "
             "`import numpy`)")
    mem = res.get("memory")
    if mem and "peak_bytes" in mem:
        w, h = mem["size"]
        line(mem["peak_bytes"] < 2 * 2**30, f"{w}×{h} render under 2 GB: peak RSS {mem['peak_bytes'] / 2**30:.2f} GiB")
    return out


def _pairs_table(rows, against: str | None) -> list[str]:
    """Markdown rows of a direction-pair benchmark (time, M pairs/s, and the ratio to ``against`` if given)."""
    out = ["| contender | time | M pairs/s |" + (f" throughput vs {against} |" if against else ""),
           "|---|---|---|" + ("---|" if against else "")]
    pause = against and any("vs_mitsuba_after_pause" in r for r in rows)
    if pause:
        out[0] += " the first calls after a pause |"
        out[1] += "---|"
    out += [f"| {r['case']} | {_fmt_t(r['seconds'])} | {r['mpairs_s']:.1f} |"
            + (f" {r['vs_mitsuba']:.2f}× |" if against else "")
            + ((f" {r['vs_mitsuba_after_pause']:.2f}× |" if "vs_mitsuba_after_pause" in r else " |") if pause else "")
            for r in rows]
    return out + [""]


def _mitsuba_method(mi: dict, rows: list[dict]) -> str:
    """How the ratios to Mitsuba were taken, with the spread of ``rows``' ratios."""
    def short(case):
        return case.removeprefix("shadelab ").removeprefix("eval_fcos ")

    if mi.get("method") == "alternating":
        return (f"Mitsuba and every shadelab row ran in alternation in this process, {ALTERNATIONS} times, each "
                f"{CALLS} calls after a pause of {PAUSE_S * 1e3:.0f} ms (Dr.Jit's workers spin for a few ms after a "
                f"call): the best of the first {WARMUP_CALLS} is the time after a pause (the machine waking up: "
                "caches, threads), the best of the other "
                f"{CALLS - WARMUP_CALLS} the steady state (Mitsuba's median {_fmt_t(mi['median_seconds'])}); a "
                "time is the best steady state of all, a ratio the median of the alternations' own ratios (the "
                "machine's speed drifts; quartiles of the steady-state ratios: "
                + "; ".join(f"{short(r['case'])}: {r['quartiles'][0]:.2f}–{r['quartiles'][1]:.2f}" for r in rows)
                + ").")
    return (f"Times are the best over {len(mi['round_seconds'])} rounds of (shadelab, Mitsuba, shadelab); the "
            "ratio is the median over the rounds of each round's own ratio (the machine's speed drifts between "
            "rounds). Mitsuba's best per round: " + ", ".join(_fmt_t(x) for x in mi["round_seconds"]) + "; "
            "the rows' ratio per round: " + "; ".join(
                f"{short(r['case'])}: " + ", ".join(f"{x:.2f}" for x in r["round_ratios"]) for r in rows) + ".")


def _mitsuba_block(part: dict, intro: str, against: str, tail: str) -> list[str]:
    """Markdown of one more comparison with Mitsuba on the GGX section's pairs: ``intro``, the table against
    ``against``, the channel-0 means and ``tail`` (or why Mitsuba was skipped)."""
    out = ["", intro, ""]
    has_mi = "seconds" in part["mitsuba"]
    out += _pairs_table(part["rows"], against if has_mi else None)
    if has_mi:
        out.append(f"Mean of channel 0: Mitsuba {part['mitsuba']['mean_eval']:.6f}, shadelab (NumPy, f64) "
                   f"{part['mean_fcos']:.6f}. {tail} " + _mitsuba_method(part["mitsuba"], part["rows"][:-1]))
    else:
        out.append(f"Mitsuba skipped: {part['mitsuba']['skipped']}")
    return out


def report(env, res, quick) -> str:
    L = []
    add = L.append
    add("# Benchmarks" + (" (quick smoke run: small sizes, not the reference numbers)" if quick else ""))
    add("")
    add("Generated by `.venv/bin/python -m benchmarks` (benchmarks/run.py); do not edit by hand.")
    add("Times are the best of N interleaved runs; ratios compare contenders measured in the same run.")
    add("")
    add(f"- machine: {env['cpu']}, {env['cores']} cores; threads used: {env['threads']} (shadelab and C); "
        f"load average at start {env['load']:.2f} (a shared machine: absolute numbers are noisy, ratios less so)")
    add(f"- CPU features: {env.get('cpu_flags', 'unknown')}; gcc -march=native = {env.get('march_native', 'unknown')}")
    fm = res.get("forms")
    if fm:
        c = fm["c_reference"]
        w, h = fm["size"]
        add(f"- the C reference's own speed here (formula (5), exact powf, {w}×{h}, 4 point lights, float32, "
            f"{env['threads']} threads): {_fmt_t(c['seconds'])} = {c['mpx_s']:.1f} Mpx/s = "
            f"{c['ns_px_light']:.2f} ns per pixel and light; compare machines by this line, and ratios within "
            "a run")
    add(f"- date: {env['date']}")
    add(f"- versions: Python {env['python']}, NumPy {env['numpy']}, Numba {env['numba']}, llvmlite "
        f"{env['llvmlite']}, shadelab {env['shadelab']}; vector libm: {env['libmvec']}")
    add("")
    add("## Targets")
    add("")
    L.extend(targets(res))
    sh = res.get("shading")
    if sh:
        bi = sh["c_build"]
        w, h = sh["size"]
        add("")
        add(f"## 1. G-buffer shading, formula (5): {w}×{h}, 4 point lights, float32")
        add("")
        add(f"C reference: `{bi['command']}` ({bi['compiler']}), {env['threads']} OpenMP threads.")
        add("")
        add("| n | contender | time | Mpx/s | throughput vs C |")
        add("|---|---|---|---|---|")
        for r in sh["rows"]:
            add(f"| {r['n']:g} | {r['case']} | {_fmt_t(r['seconds'])} | {r['mpx_s']:.1f} | {r['vs_C']:.2f}× |")
        add("")
        add("float32 error, max |x − ref| / max |ref| against the float64 kernel: " + ", ".join(
            f"{k}: {v:.1e}" for k, v in sh["errors"].items()))
    fm = res.get("forms")
    if fm:
        w, h = fm["size"]
        rec = fm["recommended"]
        add("")
        add(f"## 1b. The public API and the cheap forms against C code of the same form: {w}×{h}, 4 point "
            f"lights, n = {fm['n']:g}, float32")
        add("")
        add("`shade()` is `shadelab.shade(model, P, N, eye, lights, ambient=Ia, out=buf)` on float32 arrays (dtype "
            "follows the inputs) writing into a reused result, as the kernel and C do; \"new result\" is the same "
            "call without `out=` (a new result array each call); "
            "the kernel is `shadelab.kernels.shade_points` with prepared arrays and output; C is "
            "the reference's own tiled kernel (`benchmarks/c/shade_blinn_kernel.h`) with its power replaced by "
            "the same form, emitted by `shadelab.analysis.search.emit(fn, \"c\")` and compiled as float: "
            f"`{fm['c_build']['command']}`. The cases run in rotation; a time is the best of its calls, a "
            "ratio the median of the rotations' own ratios (cases milliseconds apart).")
        add("")
        add("| form | shade() | shade(), new result | kernel | C | kernel vs C | shade() vs C | shade() / kernel |")
        add("|---|---|---|---|---|---|---|---|")
        for r in fm["rows"]:
            add(f"| {r['form']} | {_fmt_t(r['shade'])} | {_fmt_t(r['shade_new'])} | {_fmt_t(r['kernel'])} | "
                f"{_fmt_t(r['C'])} | {r['kernel_vs_C']:.2f}× | {r['shade_vs_C']:.2f}× | {r['shade_over_kernel']:.2f} |")
        add("")
        add(f"Recommended form: {rec['candidate']} (weighted cost {rec['weight']:g}, max error {rec['max_err']:.2g} "
            f"over n = 10..1000), {rec['rule']}: {rec['expr']}. "
            "No specular power: the power returns 0 (`n − n`), so the specular term is ks·0 and both compilers "
            "drop the half vector. Kernel vs the C code of the same form, max |kernel − C| / max |C|: "
            + ", ".join(f"{k}: {v:.1e}" for k, v in fm["errors"].items()) + ".")
    gg = res.get("ggx")
    if gg:
        add("")
        add(f"## 2. GGX BRDF evaluation: {gg['n_pairs']:,} direction pairs (cosine-weighted hemisphere, "
            f"alpha = {gg['alpha']}, Smith separable masking, F = 1)")
        add("")
        add("Mitsuba's BSDF.eval takes its directions as Dr.Jit arrays, one array per component (SoA). The "
            "component-arrays row gives `eval_fcos` the same layout (column-major (n, 3) arrays, `np.asfortranarray`), "
            "read as it lies; the row-major rows take (n, 3) rows, which the loop deinterleaves (shuffles). With "
            "F = 1 the three channels of Mitsuba's result are one Dr.Jit variable, so it computes and writes one "
            "array of n values; `channels=1` (a grey model's one value a pair, bit for bit channel 0 of the "
            "three-channel result) does the same, the other rows write three. `eval_fcos` runs 10⁶ pairs on "
            "Numba's threading layer (`prange` over whole chunks; OpenMP here, as the C reference's), whose "
            "threads wait for work without Python's lock and spin briefly before they sleep, as Dr.Jit's do; "
            "this section runs in a fresh process with OpenMP's default wait policy (the others set PASSIVE for "
            "the C reference, whose runtime Numba's threads share).")
        add("")
        has_mi = "seconds" in gg["mitsuba"]
        L += _pairs_table(gg["rows"], "Mitsuba" if has_mi else None)
        if has_mi:
            mi = gg["mitsuba"]
            add(f"Mitsuba: {mi['variant']}, Dr.Jit {mi['drjit_version']}, LLVM {mi['llvm_version']}, run by "
                f"{mi['python']}; first call (trace + JIT) {mi['warmup_seconds']:.2f} s, not counted. Mean of "
                f"channel 0: Mitsuba {mi['mean_eval']:.6f}, shadelab {gg['mean_fcos']:.6f}.")
            add("")
            add(_mitsuba_method(mi, [r for r in gg["rows"] if r["case"] in (MONO_F32, UNIT_F32, SOA_F32)]))
        else:
            add(f"Mitsuba skipped: {gg['mitsuba']['skipped']}")
        if gg.get("errors"):
            add("")
            add("Error, max |x − ref| / max |ref| against `eval_fcos` f64 (normalising): "
                + ", ".join(f"{k.removeprefix('shadelab eval_fcos ')}: {v:.1e}" for k, v in gg["errors"].items())
                + " (assume_unit on these float32-rounded directions: their length differs from 1 by up to "
                  "≈ 1e-7, which the unnormalised evaluation keeps).")
    bk = gg.get("beckmann") if gg else None
    if bk:
        L += _mitsuba_block(
            bk, f"Beckmann and Cook–Torrance on the same pairs (alpha = m = {gg['alpha']}; Beckmann: Smith separable "
            "with Walter et al. 2007's rational G1, as Mitsuba's, F = 1):", "Mitsuba's Beckmann",
            "Cook–Torrance has other terms: its ratio is a cost comparison only.")
    cd = gg.get("conductor") if gg else None
    if cd:
        L += _mitsuba_block(
            cd, f"The same GGX with an RGB conductor's Fresnel term (eta = {CONDUCTOR['eta']}, k = {CONDUCTOR['k']}) "
            "on both sides. With F = 1 above, Mitsuba's result is one value for the three channels (one array "
            "written, a third of shadelab's output traffic); here both compute and write three channels:",
            "Mitsuba's conductor", "")
    pw = res.get("powers")
    if pw:
        w, h = pw["size"]
        add("")
        add(f"## 3. Specular powers inside the same kernel (blinn, {w}×{h}, 4 lights, float32)")
        add("")
        add(f"Rows marked * ({', '.join(GROWING)}): measured on every {SUBSAMPLE}th row of the same frame and "
            "scaled to the full frame. Times are the best of the rotations (the three exponents one after "
            "another in each); t(1000)/t(1) is the median of the rotations' own ratios.")
        add("")
        add("| power | exact | t(n=1) | t(n=100) | t(n=1000) | t(1000)/t(1) | speed vs pow (n=100) |")
        add("|---|---|---|---|---|---|---|")
        for r in pw["rows"]:
            t = r["t"]
            star = "*" if r["power"] in GROWING else ""
            add(f"| {r['power']}{star} | {'yes' if r['exact'] else 'no'} | {_fmt_t(t[1.0])} | {_fmt_t(t[100.0])} | "
                f"{_fmt_t(t[1000.0])} | {r['flat']:.2f} | {r['vs_pow']:.2f}× |")
    sc = res.get("scaling")
    if sc:
        add("")
        add("## 4. Scaling (blinn, n = 100, pow, float32)")
        add("")
        add(f"Sizes, and then light counts, run in rotation ({sc.get('rotations', '?')} rotations): a time is the "
            "case's median share of a rotation times the median rotation (the cases' proportions, whatever the "
            "machine's speed did between rotations).")
        add("")
        add("| pixels | time | ns / pixel |")
        add("|---|---|---|")
        for r in sc["pixels"]:
            w, h = r["size"]
            add(f"| {w}×{h} | {_fmt_t(r['seconds'])} | {r['ns_px']:.2f} |")
        add("")
        lw, lh = sc["light_size"]
        fit = sc.get("lights_fit")
        add(f"| lights ({lw}×{lh}) | light slots | time | ns / (pixel · light) | affine fit a + b·slots |")
        add("|---|---|---|---|---|")
        for r in sc["lights"]:
            pred = _fmt_t(fit["a"] + fit["b"] * r["slots"]) if fit and r["lights"] >= 2 else "(one-light kernel)"
            add(f"| {r['lights']} | {r['slots']} | {_fmt_t(r['seconds'])} | {r['ns_px_light']:.2f} | {pred} |")
        if fit:
            add("")
            add(f"Two or more lights: the kernel shades two per pass over a tile, an odd last one beside itself at "
                f"intensity 0 (light slots: the lights rounded up to even). Per light slot {fit['b'] * 1e3:.3f} ms "
                f"({fit['b'] / (lw * lh) * 1e9:.2f} ns per pixel and light) plus a fixed {fit['a'] * 1e3:.2f} ms per "
                "frame (loading points and normals, the view vectors, the store): ns / (pixel · light) falls with the "
                "light count because the fixed part is shared. One light has a kernel of its own (one light per "
                "pass), since a pair would shade it twice.")
    mem = res.get("memory")
    if mem:
        w, h = mem["size"]
        add("")
        add(f"## 5. Peak memory: `shadelab.render(default_scene(), width={w}, height={h})` (subprocess, VmHWM)")
        add("")
        if "error" in mem:
            add(f"failed: `{mem['error']}`")
        else:
            add(f"peak RSS {mem['peak_bytes'] / 2**30:.2f} GiB (after imports {mem['base_bytes'] / 2**30:.2f} GiB; "
                f"the float32 image itself {mem['image_bytes'] / 2**30:.2f} GiB), shadows "
                f"{'on' if mem['shadows'] else 'off'}, {mem['seconds']:.1f} s.")
    st = res.get("startup")
    if st:
        add("")
        add(f"## 7. Start-up: median of {st['repeats']} fresh interpreters (`python -c …`), in rotation")
        add("")
        add("| command | median | min | max | median / `import numpy` |")
        add("|---|---|---|---|---|")
        for r in st["rows"]:
            add(f"| {r['case']} | {_fmt_t(r['median'])} | {_fmt_t(r['min'])} | {_fmt_t(r['max'])} | "
                f"{r['vs_numpy']:.2f} |")
        add("")
        add("`import shadelab` loads neither Numba, llvmlite nor SciPy, `--help` neither Numba, llvmlite nor "
            "matplotlib (tests/test_fast_start.py); Numba loads with the first compiled kernel. `--help` still "
            "imports the `shadelab` package and, through `fit`'s option defaults, `shadelab.analysis.fitting` "
            "with `scipy.optimize`. On a loaded machine every row grows alike: the last column compares machines.")
    add(NOTES)
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="shadelab benchmarks")
    ap.add_argument("--quick", action="store_true", help="small sizes, few repeats (smoke run)")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--out", type=Path, default=None, help="report path (default docs/benchmarks.md; quick: "
                    "benchmarks/_build/quick.md)")
    ap.add_argument("--only", nargs="*", default=None, choices=["shading", "forms", "ggx", "powers", "scaling",
                                                                        "memory", "startup"])
    args = ap.parse_args(argv)
    # the C reference's OpenMP threads sleep between calls instead of spinning (libgomp's default spins
    # for a while after each parallel region): on 2 cores the spinning threads took CPU from whichever
    # contender ran next in the rotation (measured 2026-12-18: +25 % on the case after each C call).
    # Read by libgomp when it loads, before the first C call below.
    global _USER_WAIT_POLICY
    _USER_WAIT_POLICY = os.environ.get("OMP_WAIT_POLICY")
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    quick = args.quick
    repeats = args.repeats or (2 if quick else 7)
    threads = numba.get_num_threads()
    out = args.out or (BUILD / "quick.md" if quick else ROOT / "docs" / "benchmarks.md")
    only = set(args.only or ["shading", "forms", "ggx", "powers", "scaling", "memory", "startup"])
    env = machine()
    res = {}
    t_start = time.perf_counter()
    if "shading" in only:
        res["shading"] = bench_shading(*((480, 270) if quick else (1920, 1080)), repeats, threads)
        print("shading done", flush=True)
    if "forms" in only:
        res["forms"] = bench_forms(*((480, 270) if quick else (1920, 1080)), repeats, threads)
        print("forms done", flush=True)
    if "ggx" in only:
        res["ggx"] = _ggx_in_child(50_000 if quick else 1_000_000, repeats)
        print("ggx done", flush=True)
    if "powers" in only:
        # twice the repeats: these kernels take ~10 ms, where a scheduling hiccup is a large fraction
        res["powers"] = bench_powers(*((320, 180) if quick else (1920, 1080)), 2 * repeats)
        print("powers done", flush=True)
    if "scaling" in only:
        sizes = [(256, 256), (512, 512)] if quick else [(256, 256), (512, 512), (1024, 1024), (1920, 1080),
                                                        (3840, 2160)]
        lights = [1, 3, 4, 16] if quick else [1, 2, 3, 4, 8, 16, 32, 64]
        res["scaling"] = bench_scaling(sizes, lights, (128, 128) if quick else (512, 512), repeats)
        print("scaling done", flush=True)
    if "memory" in only:
        res["memory"] = bench_memory(*((640, 360) if quick else (7680, 4320)))
        print("memory done", flush=True)
    if "startup" in only:
        res["startup"] = bench_startup(3 if quick else 10)
        print("startup done", flush=True)
    text = report(env, res, quick)
    text += f"\nTotal benchmark time {time.perf_counter() - t_start:.0f} s; peak RSS of the benchmark process " \
            f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB.\n"
    explorer = sections.existing("explorer", out)  # written by benchmarks/bench_explorer.py
    if explorer:
        text += "\n" + explorer
    tail = sections.trailing(out)  # hand-written sections at the end (the model study)
    if tail:
        text += "\n" + tail
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out)
    BUILD.mkdir(parents=True, exist_ok=True)
    (BUILD / ("results_quick.json" if quick else "results.json")).write_text(
        json.dumps({"env": env, "results": res}, default=str, indent=1), encoding="utf-8")
    print(text)
    print(f"written: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
