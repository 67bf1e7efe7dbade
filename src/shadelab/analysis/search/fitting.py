"""Fitting the coefficients of a parametric form: minimax per exponent, then closed forms in 1/n.

A family is a *core* ``core(x, n, *p)`` with explicit coefficients ``p``. Its search form is
``core(x, n, c_1(n), …)`` whose coefficients are closed forms ``c(n) = c0 + c1/n + … + c_d/n^d``:
well defined for every n, evaluated once per material (setup, not counted per evaluation).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import minimize

from shadelab.mathops import formula
from shadelab.terms import cheap

from .metrics import angle_grid

#: largest degree in 1/n of a closed form tried by :func:`best_closed_form`
MAX_DEGREE = 3


def fit_grid(n: float, points: int = 600) -> np.ndarray:
    """The cosines the fits minimise over: a uniform grid in θ plus a denser one over the lobe."""
    theta = angle_grid(n, uniform=points // 3, lobe=points)
    return np.cos(theta)


def minimax(core: Callable, n: float, p0, x: np.ndarray, maxiter: int = 1500) -> tuple[np.ndarray, float]:
    """Coefficients minimising ``max |core(x, n, *p) − x**n|`` over ``x`` (Nelder–Mead from ``p0``)."""
    t = x**n

    def obj(p):  # ≈ 20,000 calls in a quick search: the array's own max, no errstate context per call
        e = np.abs(core(x, n, *p) - t).max()
        return e if np.isfinite(e) else 1e9

    with np.errstate(all="ignore"):
        best = minimize(obj, np.asarray(p0, float), method="Nelder-Mead",
                        options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": maxiter})
        # one restart from the optimum: Nelder–Mead's simplex often stalls on a max-type objective
        again = minimize(obj, best.x, method="Nelder-Mead",
                         options={"xatol": 1e-8, "fatol": 1e-11, "maxiter": maxiter})
    r = again if again.fun <= best.fun else best
    return np.asarray(r.x, float), float(r.fun)


def fit_per_n(core: Callable, p0, ns: Sequence[float], *, points: int = 600,
              maxiter: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """Minimax coefficients of ``core(x, n, *p)`` at each exponent, fitted from the largest n down
    (where the lobe's shape in n(1 − x) no longer changes, so ``p0`` is a good start), each fit started
    from the previous optimum (continuation). Returns (params (len(ns), k), max errors), in increasing n."""
    params, errs = [], []
    p = np.asarray(p0, float)
    for n in sorted(ns, reverse=True):
        p, e = minimax(core, float(n), p, fit_grid(float(n), points), maxiter)
        params.append(p)
        errs.append(e)
    return np.array(params[::-1]), np.array(errs[::-1])


def fit_closed_form(ns: Sequence[float], params: np.ndarray, degree: int = 2) -> tuple[tuple[float, ...], ...]:
    """Least-squares closed forms ``c(n) = c0 + c1/n + … + c_d/n^d`` of each column of ``params``,
    in full float precision, padded with zeros to at least three terms (c0, c1, c2)."""
    w = 1.0 / np.asarray(sorted(ns), float)
    A = np.stack([w**k for k in range(degree + 1)], axis=1)
    out = []
    for j in range(params.shape[1]):
        coef, *_ = np.linalg.lstsq(A, params[:, j], rcond=None)
        out.append(tuple(float(c) for c in coef) + (0.0,) * max(0, 2 - degree))
    return tuple(out)


@formula
def coef_of_n(c, n):
    """A fitted coefficient as a closed form in n: ``c[0] + c[1]/n + c[2]/n² + …`` (Horner in 1/n;
    setup cost only)."""
    w = 1.0 / n
    acc = c[len(c) - 1]
    for i in range(len(c) - 2, -1, -1):
        acc = c[i] + w * acc
    return acc


def closed_form(core: Callable, consts: Sequence[Sequence[float]], name: str = "candidate") -> Callable:
    """A formula ``f(x, n) = core(x, n, c_1(n), …)`` with the closed forms ``c_i(n)`` of
    :func:`coef_of_n`; ``f.core`` and ``f.consts`` keep what it was built from."""
    consts = tuple(tuple(float(v) for v in c) for c in consts)
    args = ", ".join(f"_cn(C{i}, n)" for i in range(len(consts)))
    src = f"def {name}(x, n):\n    return core(x, n, {args})\n"
    env = {"core": core, "_cn": coef_of_n, **{f"C{i}": c for i, c in enumerate(consts)}}
    exec(compile(src, f"<shadelab.search {name}>", "exec"), env)  # noqa: S102 (generated formula)
    fn = formula(env[name])
    fn.core, fn.consts = core, consts
    return fn


def closed_form_error(core: Callable, consts, ns: Sequence[float], points: int = 300) -> float:
    """Largest error of the closed form over ``ns`` (on the fit grids)."""
    worst = 0.0
    with np.errstate(all="ignore"):
        for n in ns:
            x = fit_grid(float(n), points)
            e = np.max(np.abs(core(x, float(n), *(coef_of_n(c, float(n)) for c in consts)) - x**n))
            worst = max(worst, e if np.isfinite(e) else np.inf)
    return worst


def best_closed_form(core: Callable, ns: Sequence[float], params: np.ndarray, *, points: int = 300,
                     max_degree: int = 2):
    """The least-squares closed form of degree 0 … ``max_degree`` in 1/n (fitted to all exponents or
    to all but the smallest) whose largest error over ``ns`` is smallest.
    Returns (constants, largest error)."""
    best = None
    ns = sorted(ns)
    trials = [(degree, skip) for skip in (0, 1) for degree in range(max_degree + 1) if len(ns) - skip > degree]
    for degree, skip in trials:
        # skip = 1 leaves the smallest n out of the least squares: at n = 1 (x**1 is linear) the
        # optimum is degenerate and its coefficients are outliers that spoil the closed form
        consts = fit_closed_form(ns[skip:], params[skip:], degree)
        worst = closed_form_error(core, consts, ns, points)
        if best is None or worst < best[1] - 1e-12:
            best = (consts, worst)
    return best


#: the fitted catalogue forms: name -> (core, initial coefficients)
_CATALOGUE_FITS = {
    "beaudoin2002_m4": (cheap.POW_LINEAR_CORES[4], (1.0, 0.0)),
    "beaudoin2002_m8": (cheap.POW_LINEAR_CORES[8], (1.0, 0.0)),
    "beaudoin2002_m16": (cheap.POW_LINEAR_CORES[16], (1.0, 0.0)),
    "fit_cubic": (cheap.cubic_core, (0.2494, -3.5763, 4.6826)),
    "fit_cheb2": (cheap.cheb2_core, (0.3771, 0.4580, 0.1145)),
    "fit_two_cubics": (cheap.two_cubics_core, (1.2, 4.5)),
}

#: exponents the catalogue's closed forms were fitted on
FIT_NS = (1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0, 70.0, 100.0, 200.0, 300.0, 500.0, 1000.0)


def fit_catalogue(names: Sequence[str] | None = None) -> dict[str, tuple]:
    """Re-run the fits behind the shadelab-fitted catalogue forms; returns name -> closed-form
    constants (the values committed in :mod:`shadelab.terms.cheap`, which keep 6 significant digits):
    per-n minimax over θ at each of :data:`FIT_NS` (from n = 1000 down), then the least-squares
    closed form in 1/n of the degree (0–2) with the smallest largest error (:func:`best_closed_form`).
    Takes a few seconds."""
    out = {}
    for name, (core, p0) in _CATALOGUE_FITS.items():
        if names is not None and name not in names:
            continue
        params, _errs = fit_per_n(core, p0, FIT_NS)
        consts = best_closed_form(core, FIT_NS, params)[0]
        out[name] = tuple(tuple(float(f"{v:.6g}") for v in c) for c in consts)
    return out
