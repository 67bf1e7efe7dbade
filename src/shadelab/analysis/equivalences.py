"""Equivalent exponents and roughness, derived from fits: Phong n ↔ Blinn n′ ↔ Beckmann α.

The folk rules — a Blinn–Phong ``(N·H)^n′`` lobe looks like a Phong ``(R·V)^n`` lobe when
``n′ ≈ 4n`` (Fisher & Woo 1994, Graphics Gems IV), and a Beckmann lobe of RMS slope α like a
Blinn–Phong lobe when ``α = sqrt(2/(n′ + 2))`` (Walter et al. 2007, EGSR, §5.2) — are derived here
rather than assumed. For each exponent ``n``:

1. ``blinn_normalized`` (``kd = 0``; ``ks`` and ``n′`` free) is fitted to ``phong_normalized(n)``
   (``kd = 0``, ``ks = 1``), giving ``n′(n)``;
2. ``beckmann`` (``kd = 0``, no Fresnel; ``ks`` and ``α`` free) is fitted to
   ``blinn_normalized(n)`` read as a Blinn exponent, giving ``α(n)``;
3. ``beckmann`` is fitted to ``phong_normalized(n)``, giving ``α_phong(n)``, to be compared with the
   composed rule ``sqrt(2/(4n + 2))``.

The fits minimise the cosine-weighted L2 (:mod:`shadelab.analysis.brdf_metrics`) on a
:func:`~shadelab.analysis.brdf_metrics.lobe_grid` around the mirror direction at θi = 15°, 30°,
45°, 60° whose radius is three half-maximum widths of the reference lobe at θi = 30° (capped at
85°), viewing directions limited to θo ≤ 80° (Beckmann's 1/(4 cosθi cosθo) diverges at grazing
view), so narrow lobes (n = 1000: 4° wide) are resolved as well as broad ones. The free ``ks``
absorbs the different normalisations: the equivalence is one of lobe *shape*.

Spread
------
A fitted number is only as good as its optimum is well defined, so each fit is repeated over
``starts`` starts (the first from the naive guess, the others random, seed ``seed``) on each grid of
``grids`` (lobe-grid resolutions). The reported value is the best start on the first grid; its
*spread* (``*_lo``, ``*_hi``) is the minimum and maximum of the fitted parameter over every start of
every grid that reached the optimum of its grid (a final loss within :data:`SPREAD_TOL` of that grid's
best; the others found another local minimum and are counted in ``*_starts``, not in the spread). A
narrow spread says the fit does not depend on where it started or how finely the lobe is sampled.
"""

from __future__ import annotations

import numpy as np

from shadelab.analysis.brdf_metrics import lobe_grid, lobe_shape
from shadelab.analysis.fitting import fit_model
from shadelab.errors import ShadelabError
from shadelab.models.registry import REGISTRY, get_model

__all__ = ["SPREAD_TOL", "default_exponents", "equivalence_table", "plot_equivalences", "rule_alpha", "rule_blinn"]


def default_exponents(count: int = 16) -> np.ndarray:
    """``count`` log-spaced exponents from 1 to 1000."""
    return np.geomspace(1.0, 1000.0, int(count))


def rule_blinn(n):
    """The folk rule ``n′ = 4n`` for the Blinn exponent equivalent to a Phong exponent ``n``."""
    return 4.0 * np.asarray(n, dtype=float)


def rule_alpha(n_blinn):
    """``α = sqrt(2/(n′ + 2))`` (Walter et al. 2007) for a Blinn exponent ``n′``."""
    return np.sqrt(2.0 / (np.asarray(n_blinn, dtype=float) + 2.0))


def _grid_for(reference, n_radial, n_azimuth):
    width = lobe_shape(reference, 30.0).width
    radius = 85.0 if not np.isfinite(width) else min(85.0, 1.5 * width)  # 3 half widths = 1.5 full widths
    return lobe_grid((15.0, 30.0, 45.0, 60.0), radius, n_radial, n_azimuth, theta_max=80.0)


#: A start counts in the spread when its final loss is at most this fraction above its grid's best.
SPREAD_TOL = 0.01


def _fit_spread(start, reference, key, grids, **kw):
    """Fit ``start`` to ``reference`` on each grid of ``grids``; returns the first grid's fit, the
    spread (min, max) of the fitted ``key`` over the starts at their grid's optimum, and
    "(at the optimum)/(all starts)"."""
    first, values, total = None, [], 0
    for grid in grids:
        fit = fit_model(start, reference, grid=grid, **kw)
        first = first or fit
        total += len(fit.starts)
        values += [st.params[key] for st in fit.starts if st.loss <= (1.0 + SPREAD_TOL) * fit.residual]
    return first, (float(min(values)), float(max(values))), f"{len(values)}/{total}"


def equivalence_table(exponents=None, *, n_radial: int = 12, n_azimuth: int = 12, starts: int = 2,
                      seed: int = 0, beckmann: bool = True, grids=None) -> list[dict]:
    """Fitted equivalences for each exponent, with their spread over starts and grids (module notes).

    Parameters
    ----------
    exponents : sequence of float, optional
        Phong / Blinn exponents, in [1, 10000]; default :func:`default_exponents` (16 values).
    n_radial, n_azimuth : int
        Resolution of the lobe grid per incidence angle (the grid of the reported values).
    starts : int
        Starts per fit (per grid).
    beckmann : bool
        Also fit the Beckmann α (needs the ``beckmann`` model in the registry).
    grids : sequence of (n_radial, n_azimuth), optional
        Further lobe-grid resolutions for the spread (default: none, the spread is over starts only).

    Returns
    -------
    list of dict
        One row per exponent: ``n``; ``blinn_fit`` (n′), ``blinn_rule`` (4n), ``blinn_ratio`` (n′/n),
        ``blinn_residual``; and with Beckmann ``alpha_fit``, ``alpha_rule`` (sqrt(2/(n+2))),
        ``alpha_residual``, ``alpha_phong_fit``, ``alpha_phong_rule`` (sqrt(2/(4n+2))),
        ``alpha_phong_residual``. Residuals are the fits' cosine-weighted L2 relative to the RMS of
        the reference on the same grid. Each fitted value ``X_fit`` has its spread ``X_lo``, ``X_hi``
        and ``X_starts`` ("at the optimum / all", e.g. "6/6") beside it, ``X`` one of ``blinn``,
        ``alpha``, ``alpha_phong``; ``lo ≤ X_fit ≤ hi`` always.
    """
    ns = default_exponents() if exponents is None else np.asarray(exponents, dtype=float)
    if beckmann and "beckmann" not in REGISTRY:
        raise ShadelabError("equivalences: the beckmann model is not registered")
    sizes = [(int(n_radial), int(n_azimuth))] + [(int(a), int(b)) for a, b in (grids or ())]
    kw = {"fixed": {"kd": 0.0}, "starts": starts, "seed": seed}
    rows = []
    for n in ns:
        n = float(n)
        phong = get_model("phong_normalized", kd=0.0, ks=1.0, n=n)
        grid_p = [_grid_for(phong, *sz) for sz in sizes]
        start = get_model("blinn_normalized", kd=0.0, ks=1.0, n=n)  # the naive guess n′ = n, not the rule
        fb, (lo, hi), used = _fit_spread(start, phong, "n", grid_p, **kw)
        row = {"n": n, "blinn_fit": fb.params["n"], "blinn_rule": float(rule_blinn(n)),
               "blinn_ratio": fb.params["n"] / n, "blinn_residual": fb.residual / _rms(phong, grid_p[0]),
               "blinn_lo": lo, "blinn_hi": hi, "blinn_starts": used}
        if beckmann:
            blinn = get_model("blinn_normalized", kd=0.0, ks=1.0, n=n)
            grid_b = [_grid_for(blinn, *sz) for sz in sizes]
            bk = get_model("beckmann", kd=0.0, ks=1.0, alpha=0.5)
            fa, (alo, ahi), aused = _fit_spread(bk, blinn, "alpha", grid_b, free=("ks", "alpha"), **kw)
            fp, (plo, phi), pused = _fit_spread(bk, phong, "alpha", grid_p, free=("ks", "alpha"), **kw)
            row.update({
                "alpha_fit": fa.params["alpha"], "alpha_rule": float(rule_alpha(n)),
                "alpha_residual": fa.residual / _rms(blinn, grid_b[0]),
                "alpha_lo": alo, "alpha_hi": ahi, "alpha_starts": aused,
                "alpha_phong_fit": fp.params["alpha"], "alpha_phong_rule": float(rule_alpha(4.0 * n)),
                "alpha_phong_residual": fp.residual / _rms(phong, grid_p[0]),
                "alpha_phong_lo": plo, "alpha_phong_hi": phi, "alpha_phong_starts": pused,
            })
        rows.append(row)
    return rows


def _rms(reference, grid) -> float:
    from shadelab.analysis.brdf_metrics import evaluate_fcos

    fc = evaluate_fcos(reference, grid)
    return float(np.sqrt(np.sum(grid.weight[:, None] * fc * fc) / 3.0))


def _with_spread(ax, ns, rows, key, style, label, rule=None):
    """The fitted values (divided by ``rule`` when given) as a line, and their spread over starts and
    grids as error bars where the rows carry one (:func:`equivalence_table`)."""
    scale = np.ones(len(ns)) if rule is None else np.asarray(rule, dtype=float)
    y = np.array([r[f"{key}_fit"] for r in rows]) / scale
    line = ax.plot(ns, y, style, label=label)[0]
    if all(f"{key}_lo" in r for r in rows):
        lo = np.array([r[f"{key}_lo"] for r in rows]) / scale
        hi = np.array([r[f"{key}_hi"] for r in rows]) / scale
        ax.errorbar(ns, y, yerr=[y - lo, hi - y], fmt="none", ecolor=line.get_color(), capsize=3, lw=1)


def plot_equivalences(rows, path=None):
    """Fitted n′ against the rule 4n and fitted α against sqrt(2/(n+2)) over n (top row, log–log),
    and below them the same fits divided by their rule, where the spread over starts and grids (error
    bars, where the rows carry it) is visible at all: on the log–log panels it is thinner than the line.

    Returns the matplotlib Figure; with ``path`` it is also written atomically (PNG, SVG or PDF).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from shadelab.analysis.logaxes import log_scale

    ns = np.array([r["n"] for r in rows])
    has_alpha = all("alpha_fit" in r for r in rows)
    cols = 2 if has_alpha else 1
    fig, axes = plt.subplots(2, cols, figsize=(5.5 * cols, 7.4), squeeze=False, sharex=True,
                             gridspec_kw={"height_ratios": [3, 2]})
    ax, ratio = axes[0, 0], axes[1, 0]
    _with_spread(ax, ns, rows, "blinn", "o-", "fitted Blinn n′ (to Phong n)")
    ax.plot(ns, rule_blinn(ns), "k--", label="rule n′ = 4n")
    log_scale(ax, "y")
    ax.set_xlabel("Phong exponent n")
    ax.set_ylabel("equivalent Blinn–Phong exponent n′")
    ax.set_title("Phong n ↔ Blinn n′")
    ax.legend()
    _with_spread(ratio, ns, rows, "blinn", "o-", "n′ / 4n", rule=rule_blinn(ns))
    ratio.set_ylabel("fit / rule (bars: spread)")
    if has_alpha:
        ax, ratio_a = axes[0, 1], axes[1, 1]
        _with_spread(ax, ns, rows, "alpha", "o-", "fitted Beckmann α (to Blinn n)")
        ax.plot(ns, rule_alpha(ns), "k--", label="rule α = sqrt(2/(n+2))")
        _with_spread(ax, ns, rows, "alpha_phong", "s-", "fitted Beckmann α (to Phong n)")
        ax.plot(ns, rule_alpha(4.0 * ns), "k:", label="rule α = sqrt(2/(4n+2))")
        log_scale(ax, "y")
        ax.set_xlabel("exponent n")
        ax.set_ylabel("equivalent Beckmann RMS slope α")
        ax.set_title("Blinn n / Phong n ↔ Beckmann α")
        ax.legend(fontsize="small")
        _with_spread(ratio_a, ns, rows, "alpha", "o-", "α / sqrt(2/(n+2))", rule=rule_alpha(ns))
        _with_spread(ratio_a, ns, rows, "alpha_phong", "s-", "α (Phong) / sqrt(2/(4n+2))", rule=rule_alpha(4.0 * ns))
        ratio_a.set_ylabel("fit / rule (bars: spread)")
    for r in axes[1]:
        r.axhline(1.0, color="k", lw=0.8, ls="--")
        log_scale(r, "x")
        r.set_xlabel("exponent n")
        r.grid(True, alpha=0.3)
        r.legend(fontsize="small")
    # fixed margins (the report crops a figure to its content): tight_layout measured every log axis's
    # ticks for ≈ 0.45 s of the quick report's second process (2026-12-21)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.95, wspace=0.3, hspace=0.15)
    if path is not None:
        from shadelab.render.image_io import atomic_path

        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=str(path).rsplit(".", 1)[-1].lower(), bbox_inches="tight")
    return fig
