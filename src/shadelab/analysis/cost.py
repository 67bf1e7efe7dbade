"""The cost model: exact operation counts and measured throughput of models, lights and powers.

Counts come from tracing the very formulas the array API and the kernels run
(:mod:`shadelab.analysis.opcount`): shared subexpressions count once, parameter-only work is
*setup* (per material, not per evaluation), and the weighted cost is in add-equivalents
(:data:`~shadelab.analysis.opcount.WEIGHTS`).

Levels
------
per evaluation
    one ``fcos(N, L, V)`` for three colour channels (:func:`model_cost`), with a per-term breakdown
    (:func:`~shadelab.analysis.opcount.count_model_terms`);
per light
    the overhead of one light besides the BRDF: its direction and attenuation
    (:func:`shadelab.illumination.lights.light_vector`) and the accumulation
    ``I += Il · att · fcos`` for three channels (:func:`light_cost`);
per pixel
    ``view + n_lights · (light + fcos + accumulate)``: the view vector ``normalize(eye − P)``, the
    ambient term (``Ia · ka`` is setup) and the lights, traced as one program so that nothing is
    counted twice (:func:`pixel_cost`).

Powers
------
:func:`power_costs` counts every way of computing ``xⁿ`` registered in
:data:`~shadelab.terms.power.SPEC_POWERS` (the exact ones and every cheap form, as they register)
over a range of ``n``; :func:`power_times` measures them on arrays. Repeated multiplication costs
``n − 1`` multiplications, binary exponentiation ``⌊log₂ n⌋ + popcount(n) − 1``, ``exp(n log x)`` a
log, a multiply and an exp, libm's ``pow`` one call, whatever ``n``.

Measured times are wall-clock medians of repeated runs on this machine, in nanoseconds per value; they
are for ranking, not for absolute claims (docs/benchmarks.md holds the controlled benchmarks).
"""

from __future__ import annotations

import time

import numpy as np

from shadelab.analysis.opcount import (
    CATEGORIES,
    WEIGHTS,
    OpCount,
    channel_params,
    count_model,
    count_model_terms,
    count_ops,
    tracing,
    variable,
)
from shadelab.errors import ShadelabError
from shadelab.geometry import normalize3
from shadelab.illumination.lights import KIND_DIRECTIONAL, KIND_POINT, KIND_POINT_FALLOFF, light_vector
from shadelab.models.registry import REGISTRY, get_model
from shadelab.terms.power import SPEC_POWERS

__all__ = [
    "LIGHT_KINDS",
    "cost_row",
    "light_cost",
    "model_cost",
    "model_cost_table",
    "pixel_cost",
    "plot_power_costs",
    "power_costs",
    "power_times",
    "throughput",
]

#: light kinds by name, as the scene files spell them
LIGHT_KINDS = {"directional": KIND_DIRECTIONAL, "point": KIND_POINT, "point_falloff": KIND_POINT_FALLOFF}

# generic positions for tracing (values only matter for parameter control flow)
_P = (0.1, 0.2, 0.3)
_EYE = (0.0, 1.0, 5.0)
_NRM = (0.0, 0.0, 1.0)


def cost_row(count: OpCount) -> dict:
    """A flat table row of one :class:`OpCount`: every category, ``total``, ``weighted``, ``setup``."""
    row = count.row()
    row["total"] = count.total
    row["weighted"] = count.weighted
    row["setup"] = sum(count.uniform.values())
    return row


def model_cost(model, channels: int = 3) -> dict:
    """Operation counts of one evaluation of ``model`` (a Model or a registry name).

    Returns
    -------
    dict
        ``{"model", "count": OpCount, "terms": {term: OpCount}}``; the terms sum to ``count``.
    """
    model = get_model(model) if isinstance(model, str) else model
    return {"model": model.name, "count": count_model(model, channels), "terms": count_model_terms(model, channels)}


def model_cost_table(models=None) -> list[dict]:
    """One :func:`cost_row` per model (default: every registered model with default parameters)."""
    names = list(REGISTRY) if models is None else list(models)
    rows = []
    for name in names:
        model = get_model(name) if isinstance(name, str) else name
        rows.append({"model": model.name, **cost_row(count_model(model))})
    return rows


def _kind(light: str) -> int:
    if light not in LIGHT_KINDS:
        raise ShadelabError(f"unknown light kind {light!r}; choose one of: {', '.join(LIGHT_KINDS)}")
    return LIGHT_KINDS[light]


def light_cost(light: str = "point", channels: int = 3, shadows: bool = False) -> OpCount:
    """Operations of one light besides the BRDF: ``light_vector`` plus ``I += Il·att·vis·fcos``.

    The BRDF values (one per channel) are free inputs here: their cost is :func:`model_cost`'s.
    """
    kind = _kind(light)
    with tracing() as tape:
        px, py, pz = (variable(tape, v) for v in _P)
        fc = [variable(tape, 0.5) for _ in range(channels)]
        acc = [variable(tape, 0.1) for _ in range(channels)]
        q = [variable(tape, v, True) for v in (1.0, 2.0, 3.0)]
        inten = [variable(tape, 1.0, True) for _ in range(channels)]
        vis = variable(tape, 1.0)
        _, _, _, att = light_vector(kind, *q, px, py, pz)
        for c in range(channels):
            term = inten[c] * att * fc[c]
            if shadows:
                term = term * vis
            acc[c] = acc[c] + term
    return OpCount(dict(tape.varying), dict(tape.uniform))


def pixel_cost(model, n_lights: int = 1, *, light: str = "point", shadows: bool = False,
               channels: int = 3) -> OpCount:
    """Operations per pixel of the integral formula with ``n_lights`` lights of one kind.

    ``view + n_lights · (light_vector + fcos + accumulate)``, traced as one program: the view vector
    is ``normalize(eye − P)`` (eye uniform), the ambient term ``Ia·ka`` is setup, every light has its
    own (uniform) position and intensity, the normal is given unit length.
    """
    model = get_model(model) if isinstance(model, str) else model
    if int(n_lights) != n_lights or n_lights < 0:
        raise ShadelabError(f"pixel cost: n_lights must be a non-negative integer, got {n_lights!r}")
    kind = _kind(light)
    with tracing() as tape:
        px, py, pz = (variable(tape, v) for v in _P)
        nx, ny, nz = (variable(tape, v) for v in _NRM)
        ex, ey, ez = (variable(tape, v, True) for v in _EYE)
        vx, vy, vz = normalize3(ex - px, ey - py, ez - pz)
        params = channel_params(tape, model, channels)
        acc = [variable(tape, 0.05, True) for _ in range(channels)]  # Ia·ka, setup
        for j in range(int(n_lights)):
            q = [variable(tape, 1.0 + j + k, True) for k in range(3)]
            inten = [variable(tape, 1.0, True) for _ in range(channels)]
            vis = variable(tape, 1.0) if shadows else None
            lx, ly, lz, att = light_vector(kind, *q, px, py, pz)
            for c in range(channels):
                fc = model.formula(nx, ny, nz, lx, ly, lz, vx, vy, vz, params[c])
                term = inten[c] * att * fc
                if shadows:
                    term = term * vis
                acc[c] = acc[c] + term
    return OpCount(dict(tape.varying), dict(tape.uniform))


# --- measured throughput ---------------------------------------------------------------------------


def _directions(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)

    def hemi(k):
        v = rng.normal(size=(k, 3))
        v[:, 2] = np.abs(v[:, 2])
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    return np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3)), hemi(n), hemi(n)


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(max(int(repeat), 1)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def throughput(model, *, n: int = 100_000, repeat: int = 5, backend: str = "numpy", seed: int = 0) -> float:
    """Measured evaluations of ``fcos`` (three channels) per second on ``n`` random direction pairs.

    ``backend="numpy"`` runs the formula on arrays (the reference path); ``"kernel"`` the compiled
    :func:`shadelab.kernels.eval_fcos` (one warm-up call first, so compilation is not timed).
    """
    model = get_model(model) if isinstance(model, str) else model
    N, L, V = _directions(int(n), seed)
    if backend == "numpy":
        comps = [a[:, i, None] for a in (N, L, V) for i in range(3)]
        p = [model.values[q.name] for q in model.family.params]

        def run():
            with np.errstate(all="ignore"):
                model.formula(*comps, p)
    elif backend == "kernel":
        try:
            from shadelab.kernels import eval_fcos
        except ImportError:
            raise ShadelabError("the compiled kernels are not available in this installation") from None
        N = np.ascontiguousarray(N)

        def run():
            eval_fcos(model, N, L, V)

        run()  # compile / load from cache outside the timing
    else:
        raise ShadelabError(f"unknown backend {backend!r}; choose numpy or kernel")
    return n / _median_time(run, repeat)


# --- powers ----------------------------------------------------------------------------------------


def _powers(powers):
    names = list(SPEC_POWERS) if powers is None else list(powers)
    for name in names:
        if name not in SPEC_POWERS:
            raise ShadelabError(f"unknown power {name!r}; registered: {', '.join(SPEC_POWERS)}")
    return names


def power_costs(n_values, powers=None) -> list[dict]:
    """Op counts of ``x**n`` for every registered power (or ``powers``) and every ``n``.

    Rows: ``power, exact, n`` and the :func:`cost_row` columns (``x`` varying, ``n`` uniform, so an
    ``n``-only precomputation of a cheap form is ``setup``).
    """
    rows = []
    for name in _powers(powers):
        sp = SPEC_POWERS[name]
        for n in n_values:
            count = count_ops(sp.fn, [0.7], [float(n)])
            rows.append({"power": name, "exact": sp.exact, "n": float(n), **cost_row(count)})
    return rows


def power_times(n_values, powers=None, *, size: int = 4096, repeat: int = 5, seed: int = 0) -> list[dict]:
    """Measured NumPy time of ``x**n`` per value (ns) for every power and ``n``; rows ``power, n, ns``."""
    x = np.random.default_rng(seed).uniform(0.0, 1.0, int(size))
    rows = []
    for name in _powers(powers):
        fn = SPEC_POWERS[name].fn
        for n in n_values:
            n_arr = float(n)
            seconds = _median_time(lambda fn=fn, n_arr=n_arr: fn(x, n_arr), repeat)
            rows.append({"power": name, "n": float(n), "ns": seconds / size * 1e9})
    return rows


def plot_power_costs(cost_rows, time_rows=None, path=None):
    """Plot weighted op count (and, if given, measured time) against ``n`` per power.

    Exact ways are solid lines, approximations dashed; one legend for both panels, beside them.
    Returns the matplotlib Figure; with ``path`` it is also written (atomically) as PNG/SVG/PDF.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from shadelab.analysis.logaxes import log_scale

    names = list(dict.fromkeys(r["power"] for r in cost_rows))
    colours = matplotlib.colormaps["tab20"].colors
    style = {}
    for i, name in enumerate(names):
        exact = SPEC_POWERS[name].exact if name in SPEC_POWERS else True
        style[name] = dict(color=colours[i % len(colours)], linestyle="-" if exact else "--",
                           linewidth=2.0 if exact else 1.2, marker=".")
    panels = 2 if time_rows else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.5 * panels, 4.6), squeeze=False)
    series = [(axes[0, 0], cost_rows, "weighted", "weighted operations per x**n (add-equivalents)", "op count of x**n")]
    if time_rows:
        series.append((axes[0, 1], time_rows, "ns", "measured time per value (ns, NumPy arrays)",
                       "measured time of x**n"))
    for ax, rows, key, ylabel, title in series:
        for name in names:
            rs = [r for r in rows if r["power"] == name]
            if rs:
                # zero cost (x**1 needs no operation) has no place on a log axis: left out of the line
                ax.plot([r["n"] for r in rs], [r[key] if r[key] > 0 else np.nan for r in rs], label=name,
                        **style[name])
        log_scale(ax, "x")
        log_scale(ax, "y")
        ax.set_xlabel("exponent n")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, which="major", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.tight_layout()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small",
               title="x**n by (dashed: approximate)", title_fontsize="small", ncol=1 if len(names) <= 18 else 2)
    if path is not None:
        from shadelab.render.image_io import atomic_path

        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=str(path).rsplit(".", 1)[-1].lower(), bbox_inches="tight")
    return fig


__all__ += ["CATEGORIES", "WEIGHTS"]
