"""Microfacet terms: normal distributions D, Smith Λ, masking–shadowing G1/G.

Conventions (Walter et al. 2007, "Microfacet models for refraction through rough surfaces", EGSR;
Heitz 2014, "Understanding the masking-shadowing function in microfacet-based BRDFs", JCGT 3(2)):

- ``D(h)`` is normalised over the projected hemisphere: ``∫ D(h) cosθh dωh = 1`` (tested by
  quadrature for Beckmann, GGX and the Torrance–Sparrow Gaussian).
- Smith masking is written through ``Λ``: ``G1(v) = 1 / (1 + Λ(v))``; the separable form is
  ``G = G1(L) G1(V)``, the height-correlated one ``G = 1 / (1 + Λ(L) + Λ(V))``. ``Λ`` depends on the
  direction only through ``t2 = (α tanθ)²`` — for anisotropic roughness
  ``t2 = (αx² vx² + αy² vy²) / vz²`` in the tangent frame — which is what :func:`smith_t2` computes.
- The positivity factors ``χ⁺(v·h)`` are omitted: for reflection with both directions above the
  horizon ``v·h > 0`` always, and the models gate ``N·L > 0``, ``N·V > 0`` themselves.

Every function is a :func:`~shadelab.mathops.formula`: arrays, Numba kernels, op counter.
"""

from __future__ import annotations

import numpy as np

from shadelab.mathops import TINY, erf, exp, formula, select

_INV_SQRT_PI = 1.0 / np.sqrt(np.pi)

# --- distributions D ---------------------------------------------------------------------------------


@formula
def d_beckmann(cos_h, alpha):
    """Beckmann–Spizzichino distribution (Beckmann & Spizzichino 1963; Walter et al. 2007 eq. 25).

    ``D = exp(−tan²θh / α²) / (π α² cos⁴θh)``, ``α`` the RMS slope. 0 for ``cosθh ≤ 0``.

    Written with one division, ``1/c²`` (``1/α²`` is a constant of a loop where α is the same for every
    pair): ``D = exp((1 − 1/c²)/α²) · (1/c²)² / (π α²)``.

    Guard: ``tan²θh = (1 − c²)/c²`` and ``1/c⁴`` blow up at ``c = 0``; ``c²`` is floored at TINY, where
    ``exp(−1/(TINY α²))`` is exactly 0, and the product is formed from the left (``0 · 1/c² · 1/c²`` …),
    so it is 0, not ``0·inf``.
    """
    c2 = np.maximum(cos_h * cos_h, TINY)
    inv_c2 = 1.0 / c2
    inv_a2 = 1.0 / (alpha * alpha)
    d = exp((1.0 - inv_c2) * inv_a2) * inv_c2 * inv_c2 * (inv_a2 * (1.0 / np.pi))
    return select(cos_h > 0.0, d, 0.0)


@formula
def d_beckmann_aniso(hx, hy, hz, alpha_x, alpha_y):
    """Anisotropic Beckmann: ``exp(−((hx/αx)² + (hy/αy)²)/hz²) / (π αx αy hz⁴)`` (tangent frame).

    Guard: ``hz²`` floored at TINY as in :func:`d_beckmann` (the exponent then underflows to 0).
    """
    c2 = np.maximum(hz * hz, TINY)
    e = ((hx / alpha_x) ** 2 + (hy / alpha_y) ** 2) / c2
    d = exp(-e) / (np.pi * alpha_x * alpha_y * c2 * c2)
    return select(hz > 0.0, d, 0.0)


@formula
def d_ggx(cos_h, alpha):
    """GGX / Trowbridge–Reitz (Trowbridge & Reitz 1975, JOSA 65(5); Walter et al. 2007 eq. 33).

    ``D = α² / (π (cos²θh (α² − 1) + 1)²)``; 0 for ``cosθh ≤ 0``. The denominator is ≥ ``π min(α², 1)²``
    for ``α > 0``: no guard needed.
    """
    a2 = alpha * alpha
    t = cos_h * cos_h * (a2 - 1.0) + 1.0
    return select(cos_h > 0.0, a2 / (np.pi * t * t), 0.0)


@formula
def d_ggx_aniso(hx, hy, hz, alpha_x, alpha_y):
    """Anisotropic GGX (Heitz 2014 eq. 85): ``1 / (π αx αy ((hx/αx)² + (hy/αy)² + hz²)²)``.

    Guard: for a unit ``h`` the bracket is ≥ ``min(1, 1/αx², 1/αy²)``, but the half vector of
    ``L = −V`` (or of vectors so short that ``|L + V|²`` underflows) is ≈ 0; the bracket is floored
    at TINY so that D stays finite there.
    """
    s = np.maximum((hx / alpha_x) ** 2 + (hy / alpha_y) ** 2 + hz * hz, TINY)
    return select(hz > 0.0, 1.0 / (np.pi * alpha_x * alpha_y * s * s), 0.0)


@formula
def _ts_norm_series(m):
    """``1/∫ exp(−θ²/m²) cosθ dω`` over θ ∈ [0, ∞): ``1 / (π m² · F(m)/m)``, with Dawson's
    ``F(m)/m = Σ (−2m²)^k / (2k + 1)!!`` summed to k = 9 (truncation < 1e-12 relative for m ≤ 0.5)."""
    x = m * m
    s = 1.0 + x * (-2.0 / 3.0 + x * (4.0 / 15.0 + x * (-8.0 / 105.0 + x * (16.0 / 945.0 + x * (
        -32.0 / 10395.0 + x * (64.0 / 135135.0 + x * (-128.0 / 2027025.0 + x * (256.0 / 34459425.0 + x * (
            -512.0 / 654729075.0)))))))))
    return 1.0 / (np.pi * x * s)


@formula
def d_torrance_sparrow(cos_h, m):
    """Torrance–Sparrow's Gaussian distribution of facet angles, normalised as a D.

    Torrance & Sparrow 1967 ("Theory for off-specular reflection from roughened surfaces", JOSA 57(9))
    take the facet slope angle ``θh`` Gaussian: ``P ∝ exp(−θh² / m²)`` (their ``c = 1/m``). Here

        D = exp(−θh²/m²) / (π m² · F(m)/m),    θh = arccos(cosθh),

    the factor (Dawson's integral ``F``) makes ``∫ D cosθh dωh = 1`` up to the tail beyond θh = π/2,
    which is measured by quadrature as 2.7e-6 of the total at ``m = 0.5`` (the top of the parameter
    range) and below 1e-10 for ``m ≤ 0.35``.
    For small ``m`` it coincides with Beckmann of RMS slope ``m``. 0 for ``cosθh ≤ 0``.

    Guard: ``arccos`` of a cosine that rounding pushed past 1 is NaN; the argument is clamped.
    """
    c = np.minimum(np.maximum(cos_h, 0.0), 1.0)
    th = np.arccos(c)
    d = exp(-(th * th) / (m * m)) * _ts_norm_series(m)
    return select(cos_h > 0.0, d, 0.0)


@formula
def d_gtr1(cos_h, alpha):
    """Berry / GTR γ = 1 distribution used by Disney's clear coat (Burley 2012, eq. 4 and App. B).

    ``D = (α² − 1) / (π ln α² (1 + (α² − 1) cos²θh))``, normalised for ``0 < α < 1``.

    Guard: ``(α² − 1)/ln α²`` is 0/0 at ``α = 1`` (the limit is 1, the uniform distribution 1/π); α is
    capped at 0.999 (the Disney clear coat uses α ≤ 0.1).
    """
    a = np.minimum(alpha, 0.999)
    a2 = a * a
    t = 1.0 + (a2 - 1.0) * cos_h * cos_h
    return select(cos_h > 0.0, (a2 - 1.0) / (np.pi * np.log(a2) * t), 0.0)


# --- Smith Λ and G1 ----------------------------------------------------------------------------------


@formula
def smith_t2(vx, vy, vz, alpha_x, alpha_y):
    """``t2 = (αx² vx² + αy² vy²) / vz²``, the squared "roughness-scaled tangent" of ``v`` (tangent frame).

    Guard: ``vz²`` floored at TINY (grazing directions give a large, finite t2).
    """
    return (alpha_x * alpha_x * vx * vx + alpha_y * alpha_y * vy * vy) / np.maximum(vz * vz, TINY)


@formula
def smith_t2_iso(cos_v, alpha):
    """Isotropic ``t2 = α² tan²θ = α² (1 − c²)/c²`` (guard: ``c²`` floored at TINY)."""
    c2 = np.maximum(cos_v * cos_v, TINY)
    return alpha * alpha * np.maximum(1.0 - c2, 0.0) / c2


@formula
def lambda_ggx(t2):
    """Smith Λ of GGX, exact: ``Λ = (−1 + sqrt(1 + t2)) / 2`` (Heitz 2014 eq. 86)."""
    return 0.5 * (np.sqrt(1.0 + t2) - 1.0)


@formula
def lambda_beckmann(t2):
    """Smith Λ of Beckmann, exact: with ``a = 1/sqrt(t2)``,
    ``Λ = (erf(a) − 1)/2 + exp(−a²) / (2 a √π)`` (Walter et al. 2007 eq. 27; Heitz 2014 eq. 80).

    Guard: ``a = 1/sqrt(0)`` at normal incidence is inf; t2 is floored at TINY² so ``a ≤ 1e12``,
    where ``Λ`` is 0 to double precision (erf(a) = 1, exp(−a²) = 0).
    """
    a = 1.0 / np.sqrt(np.maximum(t2, TINY * TINY))
    return 0.5 * (erf(a) - 1.0) + exp(-a * a) * (0.5 * _INV_SQRT_PI) / a


@formula
def lambda_beckmann_walter(t2):
    """Smith Λ of Beckmann from Walter et al.'s rational G1 (2007, eq. 27):
    ``G1 = (3.535 a + 2.181 a²)/(1 + 2.276 a + 2.577 a²)`` for ``a < 1.6``, else 1, ``a = 1/sqrt(t2)``;
    here ``Λ = 1/G1 − 1 = (1 − 1.259 a + 0.396 a²)/(3.535 a + 2.181 a²)``.

    Measured error of this G1 against the exact erf form over a ∈ [1e-4, 50] (2·10⁶ log-spaced
    points): max 0.313 % relative, at a ≈ 1.34 (local maxima 0.307 % at a ≈ 0.13, 0.295 % at
    a ≈ 0.56; the paper states "< 0.35 %"); ``tests/test_terms_microfacet.py`` holds it to 0.32 %.
    This is the form Mitsuba 3 uses.

    Guard: ``a`` is floored at TINY (Λ ~ 1/(3.535 a) is large but finite at grazing incidence) and
    t2 at TINY² (a ≤ 1e12 at normal incidence, where the switch gives Λ = 0).
    """
    a = 1.0 / np.sqrt(np.maximum(t2, TINY * TINY))
    a = np.maximum(a, TINY)
    lam = (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a)
    return select(a < 1.6, lam, 0.0)


@formula
def _walter_g1_parts(c, alpha):
    """Numerator and denominator of Walter et al.'s rational G1 of Beckmann (2007, eq. 27) at the cosine
    ``c``: ``a = c / (α sqrt(1 − c²))`` (``1/sqrt(t2)`` without forming ``t2``), ``G1 = (3.535 a + 2.181 a²) /
    (1 + 2.276 a + 2.577 a²)`` for ``a < 1.6``, else both parts 1 (G1 = 1). Guard: as in
    :func:`lambda_beckmann_walter`, ``a`` is floored at TINY and ``sin²θ`` at TINY² (``a ≥ 1e12 c/α`` at
    ``c = 1``, where the switch gives 1)."""
    # written c · (1/α) · (1/sqrt(·)): a constant reciprocal and a reciprocal square root (float32: the
    # hardware estimate with a Newton step), no division per pair
    a = np.maximum(c * (1.0 / alpha) * (1.0 / np.sqrt(np.maximum(1.0 - c * c, TINY * TINY))), TINY)
    small = a < 1.6
    num = select(small, 3.535 * a + 2.181 * a * a, 1.0)
    den = select(small, 1.0 + 2.276 * a + 2.577 * a * a, 1.0)
    return num, den


@formula
def gv_smith_separable_beckmann_walter(nl, nv, alpha):
    """``G / (N·V)`` of isotropic Beckmann with separable Smith masking and Walter et al.'s rational G1,
    as one fraction: ``G = (numL numV) / (denL denV)`` (:func:`_walter_g1_parts`), one division instead of
    seven (two per ``t2``, per Λ, per G and the one by N·V). Equal to the Λ composition
    (``lambda_beckmann_walter``) divided by N·V (tested to 1e-13). Guard: the denominator is floored at TINY."""
    num_l, den_l = _walter_g1_parts(nl, alpha)
    num_v, den_v = _walter_g1_parts(nv, alpha)
    return num_l * num_v / np.maximum(den_l * den_v * nv, TINY)


@formula
def gv_smith_correlated_beckmann_walter(nl, nv, alpha):
    """``G / (N·V)`` of isotropic Beckmann with height-correlated Smith masking and Walter et al.'s rational
    G1: with ``Λ = den/num − 1``, ``G = numL numV / (denL numV + denV numL − numL numV)``, one division
    (tested against the Λ composition to 1e-13). Guard: the denominator is floored at TINY."""
    num_l, den_l = _walter_g1_parts(nl, alpha)
    num_v, den_v = _walter_g1_parts(nv, alpha)
    return num_l * num_v / np.maximum((den_l * num_v + den_v * num_l - num_l * num_v) * nv, TINY)


@formula
def g1_from_lambda(lam):
    """``G1 = 1 / (1 + Λ)`` (Smith 1967)."""
    return 1.0 / (1.0 + lam)


@formula
def g_smith_separable(lam_l, lam_v):
    """Separable (uncorrelated) Smith masking–shadowing ``G = G1(L) · G1(V)``."""
    return 1.0 / ((1.0 + lam_l) * (1.0 + lam_v))


@formula
def g_smith_correlated(lam_l, lam_v):
    """Height-correlated Smith masking–shadowing ``G = 1 / (1 + Λ(L) + Λ(V))`` (Heitz 2014 eq. 99)."""
    return 1.0 / (1.0 + lam_l + lam_v)


@formula
def _ggx_s(c, a2):
    """``sqrt(c² (1 − α²) + α²) = c · sqrt(1 + α² tan²θ)``: GGX's Smith Λ is ``(s/c − 1)/2``; s ≥ min(1, α)
    for 0 ≤ c ≤ 1."""
    return np.sqrt(c * c * (1.0 - a2) + a2)


@formula
def gv_smith_separable_ggx(nl, nv, alpha):
    """``G / (N·V)`` of isotropic GGX with separable Smith masking, in closed form:
    ``G1(c) = 2c / (c + s(c))`` (:func:`_ggx_s`), so ``G/(N·V) = 4 (N·L) / ((N·L + sL)(N·V + sV))``.

    The same value as ``g_smith_separable(lambda_ggx(smith_t2_iso(N·L, α)), …) / (N·V)`` for
    N·L, N·V > 0 (tested to 1e-13), with one division instead of four: the division by N·V of the
    microfacet denominator cancels. Guard: ``c + s(c) ≥ min(1, α)`` for c ≥ 0, but 0 at c = −1, where a
    model gates the value off; the product is floored at TINY so it stays finite there."""
    a2 = alpha * alpha
    return 4.0 * nl / np.maximum((nl + _ggx_s(nl, a2)) * (nv + _ggx_s(nv, a2)), TINY)


@formula
def gv_smith_correlated_ggx(nl, nv, alpha):
    """``G / (N·V)`` of isotropic GGX with height-correlated Smith masking (Heitz 2014 eq. 99), in
    closed form: ``1 + Λ(L) + Λ(V) = (sL N·V + sV N·L) / (2 (N·L)(N·V))`` (:func:`_ggx_s`), so
    ``G/(N·V) = 2 (N·L) / (sL N·V + sV N·L)`` — the form real-time engines use for the visibility term
    (Heitz 2014 §5.3). Equal to the Λ composition divided by N·V (tested to 1e-13). Guard: the
    denominator is 0 where N·L = N·V = 0 (and may be ≤ 0 below the horizon, where a model gates the
    value off): floored at TINY."""
    a2 = alpha * alpha
    return 2.0 * nl / np.maximum(_ggx_s(nl, a2) * nv + _ggx_s(nv, a2) * nl, TINY)


@formula
def g1_ggx(cos_v, alpha):
    """Exact Smith G1 of isotropic GGX: ``2 / (1 + sqrt(1 + α² tan²θ))`` (Walter et al. 2007 eq. 34)."""
    return 2.0 / (1.0 + np.sqrt(1.0 + smith_t2_iso(cos_v, alpha)))


@formula
def g1_beckmann(cos_v, alpha):
    """Exact Smith G1 of isotropic Beckmann (erf form)."""
    return g1_from_lambda(lambda_beckmann(smith_t2_iso(cos_v, alpha)))


@formula
def g1_beckmann_walter(cos_v, alpha):
    """Walter et al. 2007's rational G1 of Beckmann (max 0.313 % relative error, see
    :func:`lambda_beckmann_walter`)."""
    return g1_from_lambda(lambda_beckmann_walter(smith_t2_iso(cos_v, alpha)))


# --- other masking–shadowing forms -------------------------------------------------------------------


@formula
def g_v_groove(nh, nl, nv, vh):
    """V-groove masking–shadowing (Torrance & Sparrow 1967; Blinn 1977; Cook & Torrance 1982):

        G = min(1, 2 (N·H)(N·V)/(V·H), 2 (N·H)(N·L)/(V·H))        (L·H = V·H for reflection).

    Guard: ``V·H = 0`` only at ``L = −V``; floored at TINY (the min with 1 keeps G bounded).
    """
    inv = 2.0 * nh / np.maximum(vh, TINY)
    return np.minimum(1.0, np.minimum(inv * nv, inv * nl))


@formula
def g_kelemen(nl, nv, vh):
    """Kelemen & Szirmay-Kalos 2001 ("A microfacet based coupled specular-matte BRDF model with
    importance sampling", Eurographics short papers): ``G / ((N·L)(N·V)) ≈ 1/(V·H)²``, i.e.
    ``G = (N·L)(N·V)/(V·H)²``. A cheap form; it exceeds 1 where ``V·H`` is small (not a true
    masking function, and not bounded by the V-groove), which is its known flaw.

    Guard: ``(V·H)²`` floored at TINY (``V·H = 0`` only at ``L = −V``).
    """
    return nl * nv / np.maximum(vh * vh, TINY)


@formula
def g_schlick_ggx(nl, nv, k):
    """Schlick's approximation of Smith, with ``k`` chosen for GGX (Schlick 1994; Karis 2013,
    "Real shading in Unreal Engine 4", SIGGRAPH course: ``k = α/2``, or ``(r + 1)²/8`` for
    analytic lights): ``G = G1(L) G1(V)``, ``G1(c) = c / (c (1 − k) + k)``.

    Guard: ``c(1 − k) + k`` is 0 only at ``c = 0, k = 0``; floored at TINY.
    """
    gl = nl / np.maximum(nl * (1.0 - k) + k, TINY)
    gv = nv / np.maximum(nv * (1.0 - k) + k, TINY)
    return gl * gv


# --- Löw et al. 2012 ABC and Bagher et al. 2012 shifted-gamma distributions ------------------------


@formula
def s_abc(cos_h, b, c):
    """Löw et al. 2012's ABC curve in the microfacet form (their eq. 15; "BRDF models for accurate and
    efficient rendering of glossy surfaces", ACM TOG 31(1)): ``S = (1 + B (1 − cosθh))^(−C)``,
    unnormalised (the fits carry the scale A). 0 for ``cosθh ≤ 0``."""
    return select(cos_h > 0.0, (1.0 + b * (1.0 - cos_h)) ** (-c), 0.0)


@formula
def norm_abc(b, c):
    """``1 / ∫ S(h) cosθh dωh`` for :func:`s_abc`, so that ``norm_abc · S`` is a normalised D:

        ∫ = 2π/B² [(1 + B) I(C) − I(C − 1)],   I(x) = ∫₁^{1+B} u^{−x} du = expm1((1 − x) ln(1 + B))/(1 − x),

    (substituting u = 1 + B(1 − μ)). Guard: ``I`` is 0/0 at ``x = 1``, whose limit is ``ln(1 + B)``;
    the limit is used for ``|1 − x| < 1e-9`` (the relative error of either form is then < 1e-8)."""
    lb = np.log1p(b)
    d1 = 1.0 - c
    d2 = 2.0 - c
    i1 = select(np.abs(d1) < 1e-9, lb, np.expm1(d1 * lb) / select(np.abs(d1) < 1e-9, 1.0, d1))
    i2 = select(np.abs(d2) < 1e-9, lb, np.expm1(d2 * lb) / select(np.abs(d2) < 1e-9, 1.0, d2))
    return b * b / (2.0 * np.pi * ((1.0 + b) * i1 - i2))


@formula
def d_sgd_bagher2012(cos_h, alpha, p, k_norm):
    """Bagher et al. 2012's shifted-gamma distribution ("Accurate fitting of measured reflectances using
    a Shifted Gamma micro-facet distribution", CGF 31(4)), with the fitted normalisation ``K``:

        D = K · P22(tan²θh) / (π cos⁴θh),   P22(x) = exp(−(α + x/α)) / (α + x/α)^p

    (the paper's α^(p−1)/Γ(1 − p, α) and its exp/power forms collect into K, as in the published fits).
    Guard: ``cos²θh`` floored at TINY (tan² large, where exp(−x/α) is 0); 0 for ``cosθh ≤ 0``."""
    c2 = np.maximum(cos_h * cos_h, TINY)
    t = alpha + (1.0 - c2) / (c2 * alpha)
    d = k_norm * exp(-t) / (t**p * np.pi * c2 * c2)
    return select(cos_h > 0.0, d, 0.0)


@formula
def g1_sgd_bagher2012(cos_v, lam, c, k, theta0):
    """Bagher et al. 2012's fitted shadowing of one direction:
    ``G1(θ) = 1 + Λ (1 − exp(c (θ − θ0)^k))`` for θ > θ0, 1 otherwise, clamped at 0 (a fit, it
    turns negative towards grazing for some materials; a shadowing fraction cannot).
    Guards: θ = arccos of the clamped cosine; the exponent is capped at 700 (exp stays finite, and
    G1 is then 0 by the clamp)."""
    theta = np.arccos(np.minimum(np.maximum(cos_v, 0.0), 1.0))
    x = np.maximum(theta - theta0, 0.0)
    e = np.minimum(c * x**k, 700.0)
    g = 1.0 + lam * (1.0 - np.exp(e))
    return select(theta > theta0, np.maximum(g, 0.0), 1.0)
