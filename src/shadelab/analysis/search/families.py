"""The parametric families of the search: cores ``core(x, n, *p)`` whose coefficients p are fitted.

Notation: t = 1 − x, u = n·t, r = n/m. The exact target is ``x**n = exp(n·ln x)`` with
``ln x = −(t + t²/2 + t³/3 + …)``; every family below is a truncation of that series or of a power of
it, with fitted coefficients a_k whose limits for large n are the series' own (1, 1/2, 1/3):

- ``expser_d{d}``: series corrections inside the exponential, ``exp(−n·t·(a1 + a2·t + a3·t²))``;
- ``powpoly_m{m}_d{d}``: a polynomial base under log2(m) squarings, ``P(x)**m`` with P the Taylor
  polynomial (degree d in t) of ``exp(−r·(a1·t + a2·t² + a3·t³))`` — the issue's
  ``max(0, 1 − a·s − b·s²)**m`` in the coordinates where the coefficients are smooth in 1/n;
- ``ratpoly_m{m}_d2``: a rational base, ``(1/Q(x))**m`` with Q the Taylor polynomial of
  ``exp(+r·(a1·t + a2·t²))``;
- ``powlin_m{m}``: the linear base ``max(0, 1 + β − α(n/m)(1 − x))**m`` (Lyon, Beaudoin & Guardado);
- ``horner_s_d4``: a Horner polynomial in s = min(k·n(1 − x), 1) that ends at 0 (as ``cubic``);
- and the catalogue's shapes (scaled spherical Gaussian, clamped cubic, Chebyshev quadratic, two
  joined cubics of :mod:`shadelab.terms.cheap`).

All cores are branch-free in n as well as in x (choices on n are ``select``s), so a form traces to
the same operations for every n — which :mod:`.emitter` relies on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from shadelab.mathops import TINY, exp, formula, select
from shadelab.terms import cheap

# --- series in the exponent -----------------------------------------------------------------------


@formula
def _sg_core(x, n, a):
    return exp((a * n) * (x - 1.0))


@formula
def expser2_core(x, n, a1, a2):
    """``exp(t·(A1 + A2·t))``, A_k = −n·a_k (setup): 2 add, 2 mul, 1 exp per evaluation."""
    t = 1.0 - x
    return exp(t * ((-n * a1) + t * (-n * a2)))


@formula
def expser3_core(x, n, a1, a2, a3):
    """``exp(t·(A1 + t·(A2 + A3·t)))``, A_k = −n·a_k: 3 add, 3 mul, 1 exp per evaluation."""
    t = 1.0 - x
    return exp(t * ((-n * a1) + t * ((-n * a2) + t * (-n * a3))))


# --- polynomial bases under repeated squaring -------------------------------------------------------


@formula
def taylor_exp_coeffs(r, a1, a2, a3):
    """Coefficients (c1, c2, c3) of 1 + c1·t + c2·t² + c3·t³, the Taylor polynomial of
    ``exp(−r(a1·t + a2·t² + a3·t³))`` (for a3 = 0 and the t² term dropped: degree 2)."""
    c1 = -r * a1
    c2 = r * (r * (0.5 * a1 * a1) - a2)
    c3 = r * (r * (a1 * a2) - a3 - (r * r) * (a1 * a1 * a1) * (1.0 / 6.0))
    return c1, c2, c3


@formula
def monotone_start(c1, c2, c3):
    """Smallest x ∈ [0, 1] from which ``P = 1 + c1·t + c2·t² + c3·t³`` (t = 1 − x, c1 < 0) is monotone
    up to x = 1; −1 (no clamp) when P has no turning point for t > 0.

    P′(t) = c1 + 2c2·t + 3c3·t² is negative at t = 0; its smallest positive root is
    t* = −c1/(c2 + √(c2² − 3c1c3)) (the cancellation-free form of the quadratic formula), which exists
    iff the discriminant is ≥ 0 and c2 + √… > 0. Evaluating P at max(x, 1 − t*) keeps a convex base
    from rising again towards x = 0, where its m-th power would blow up. Guard: the denominator is
    floored at TINY (it is > 0 wherever the clamp is used)."""
    disc = c2 * c2 - 3.0 * c1 * c3
    den = c2 + np.sqrt(np.maximum(disc, 0.0))
    t_star = -c1 / np.maximum(den, TINY)
    return select(np.logical_and(disc >= 0.0, den > TINY), 1.0 - t_star, -1.0)


@formula
def underflow_start(c1, c2, b):
    """The x ∈ [0, 1] at which the quadratic base ``P = 1 + c1·t + c2·t²`` (t = 1 − x, c1 < 0) first
    falls to ``b`` from x = 1; −1 (no clamp) when it stays above ``b``.

    Evaluating P at max(x, this x) keeps P ≥ b, so that P**m never goes below b**m (2⁻¹²⁰ for the
    families' b): the squarings then never meet subnormal numbers, whose slow path made the cost grow
    with n (measured: t(n = 1000)/t(n = 1) = 1.47 in the shading kernel, float32), and the result
    changes by less than 2⁻¹²⁰ (what P**m was there). The root of c2·t² + c1·t + (1 − b) = 0 nearest
    0 in the cancellation-free form t = 2(1 − b)/(−c1 + √(c1² − 4c2(1 − b))), real iff the
    discriminant is ≥ 0. Guard: the denominator is floored at TINY (it is ≥ −c1 > 0 where used)."""
    disc = c1 * c1 - 4.0 * c2 * (1.0 - b)
    den = -c1 + np.sqrt(np.maximum(disc, 0.0))
    t_b = 2.0 * (1.0 - b) / np.maximum(den, TINY)
    return select(np.logical_and(disc >= 0.0, den > TINY), 1.0 - t_b, -1.0)


def make_powpoly_core(m: int, degree: int) -> Callable:
    """The core ``P(max(x, x0))**m`` with P the degree-2 or 3 Taylor base of :func:`taylor_exp_coeffs`
    (r = n/m), evaluated by Horner in x, and x0 from :func:`monotone_start` (degree 2: and from
    :func:`underflow_start`, per material): one cmp, ``degree`` mul and add, log2(m) squarings per
    evaluation."""
    k = int(round(np.log2(m)))
    if 2**k != m or k < 1 or degree not in (2, 3):
        raise ValueError(f"m must be a power of two ≥ 2 and degree 2 or 3, got m={m}, degree={degree}")
    inv_m = 1.0 / m
    # the base below which P**m leaves float32's normal range (2⁻¹²⁰: a margin of 2⁶ for the squarings'
    # rounding); see underflow_start
    floor = 2.0 ** (-120.0 / m)

    if degree == 2:
        @formula
        def powpoly_core(x, n, a1, a2):
            c1, c2, _c3 = taylor_exp_coeffs(n * inv_m, a1, a2, 0.0)
            x0 = np.maximum(monotone_start(c1, c2, 0.0), underflow_start(c1, c2, floor))
            # P in x: (1 + c1 + c2) + x(−c1 − 2c2) + x²·c2
            xx = np.maximum(x, x0)
            r = (1.0 + c1 + c2) + xx * ((-c1 - 2.0 * c2) + xx * c2)
            for _ in range(k):
                r = r * r
            return r
    else:
        @formula
        def powpoly_core(x, n, a1, a2, a3):
            c1, c2, c3 = taylor_exp_coeffs(n * inv_m, a1, a2, a3)
            x0 = monotone_start(c1, c2, c3)
            xx = np.maximum(x, x0)
            r = (1.0 + c1 + c2 + c3) + xx * ((-c1 - 2.0 * c2 - 3.0 * c3) + xx * ((c2 + 3.0 * c3) + xx * (-c3)))
            for _ in range(k):
                r = r * r
            return r

    return powpoly_core


def make_ratpoly_core(m: int) -> Callable:
    """The core ``(1/Q)**m``, Q = 1 + t·(C1 + C2·t) the Taylor polynomial of exp(+r(a1·t + a2·t²)):
    C1 = r·a1, C2 = r(r·a1²/2 + a2). Guard: C1, C2 are floored at 0 (setup), so Q ≥ 1 for t ≥ 0 and
    the division never meets a zero."""
    k = int(round(np.log2(m)))
    inv_m = 1.0 / m

    @formula
    def ratpoly_core(x, n, a1, a2):
        r = n * inv_m
        c1 = np.maximum(r * a1, 0.0)
        c2 = np.maximum(r * (r * (0.5 * a1 * a1) + a2), 0.0)
        t = 1.0 - x
        q = 1.0 / (1.0 + t * (c1 + t * c2))
        for _ in range(k):
            q = q * q
        return q

    return ratpoly_core


@formula
def _rational_core_base(x, n, a):
    # Guard: 1 + a·n(1 − x) > 0 needs a ≥ 0 (a fitted a < 0 would put a pole in the lobe).
    return 1.0 / (1.0 + (np.maximum(a, 0.0) * n) * (1.0 - x))


def _make_rational_core(m: int):
    k = int(round(np.log2(m)))

    @formula
    def rational_core(x, n, a):
        r = _rational_core_base(x, n, a)
        for _ in range(k):
            r = r * r
        return r

    return rational_core


# --- a Horner polynomial in s ---------------------------------------------------------------------------


@formula
def horner_s4_core(x, n, k, c1, c2, c3):
    """``max(0, 1 + s(c1 + s(c2 + s(c3 + s·c4))))``, s = min(k·n(1 − x), 1), c4 = −1 − c1 − c2 − c3
    (the quartic ends at 0 at s = 1, as :func:`shadelab.terms.cheap.cubic_core`)."""
    s = np.minimum((k * n) * (1.0 - x), 1.0)
    c4 = -1.0 - c1 - c2 - c3
    return np.maximum(1.0 + s * (c1 + s * (c2 + s * (c3 + s * c4))), 0.0)


#: the series' coefficients a_k → 1, 1/2, 1/3 as n → ∞: the start of every series fit
_SERIES = (1.0, 0.5, 1.0 / 3.0)


def parametric_families() -> dict[str, tuple[Callable, tuple, str]]:
    """name -> (core(x, n, *p), initial p, description) of the families the search fits."""
    fams = {}
    for m in (2, 4, 8, 16, 32, 64, 128, 256):
        core = cheap.POW_LINEAR_CORES.get(m) or cheap.make_pow_linear_core(m)
        fams[f"powlin_m{m}"] = (core, (1.0, 0.0), f"max(0, 1 + β − α(n/{m})(1−x))^{m}")
    for m in (1, 2, 4, 8):
        fams[f"rational_m{m}"] = (_make_rational_core(m), (1.0 / max(m - 1, 1),), f"(1/(1 + a·n(1−x)))^{m}")
    fams["sg_scaled"] = (_sg_core, (1.0,), "exp(a·n(x − 1))")
    fams["expser_d2"] = (expser2_core, _SERIES[:2], "exp(−n·t·(a1 + a2·t)), t = 1 − x")
    fams["expser_d3"] = (expser3_core, _SERIES, "exp(−n·t·(a1 + t·(a2 + a3·t))), t = 1 − x")
    for m in (32, 64, 128, 256):
        fams[f"powpoly_m{m}_d2"] = (make_powpoly_core(m, 2), _SERIES[:2],
                                    f"P(max(x, x0))^{m}, P = Taylor₂ of exp(−(n/{m})(a1·t + a2·t²))")
    # the cubic base only under 256 squarings: with m = 64 or 128 (r = n/m up to 16 or 8 over n ≤ 1000)
    # the closed forms of its three coefficients leave the cubic's monotone range at large n and the
    # m-th power overflows (measured: max error > 1e100 at n = 1000 for both)
    fams["powpoly_m256_d3"] = (make_powpoly_core(256, 3), _SERIES,
                               "P(max(x, x0))^256, P = Taylor₃ of exp(−(n/256)(a1·t + a2·t² + a3·t³))")
    for m in (64, 256):
        fams[f"ratpoly_m{m}_d2"] = (make_ratpoly_core(m), _SERIES[:2],
                                    f"(1/Q)^{m}, Q = Taylor₂ of exp(+(n/{m})(a1·t + a2·t²))")
    fams["cubic"] = (cheap.cubic_core, (0.2494, -3.5763, 4.6826), "max(0, cubic in min(k·n(1−x), 1))")
    fams["horner_s_d4"] = (horner_s4_core, (0.2, -3.0, 3.0, 0.5), "max(0, quartic in min(k·n(1−x), 1))")
    fams["cheb2"] = (cheap.cheb2_core, (0.3771, 0.4580, 0.1145), "Chebyshev quadratic in t")
    fams["two_cubics"] = (cheap.two_cubics_core, (1.2, 4.5), "two Hermite cubics joined at u1")
    return fams


#: the families of a quick search (the same n-range and scoring, fewer candidates)
QUICK_FAMILIES = ("powlin_m8", "rational_m2", "sg_scaled", "expser_d2", "powpoly_m128_d2", "powpoly_m256_d3")
