"""Bagher, Soler & Holzschuch 2012: the shifted-gamma distribution (SGD) microfacet model."""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3, half3
from shadelab.mathops import TINY, formula, select
from shadelab.models.base import ModelFamily, Param
from shadelab.models.registry import register
from shadelab.terms.angles import cos_theta_d
from shadelab.terms.diffuse import fd_lambert
from shadelab.terms.fresnel import f_schlick_bagher2012
from shadelab.terms.microfacet import d_sgd_bagher2012, g1_sgd_bagher2012

PARAMS = (
    Param("kd", 0.5, 0.0, 1.0, "diffuse albedo (Lambertian kd/π part)", color=True),
    Param("ks", 1.0, 0.0, 100.0, "specular scale (Bagher 'albedo')", color=True),
    Param("alpha", 0.05, 1e-6, 2.0, "SGD width α", color=True, scale="log"),
    Param("p", 0.5, 0.0, 3.0, "SGD shape p (0: Beckmann-like tail; larger: longer tail)", color=True),
    Param("k_norm", 10.0, 1e-3, 1e6, "fitted normalisation K of the distribution", color=True, scale="log"),
    Param("f0", 0.04, -10.0, 10.0, "Fresnel F0 (Bagher's first 'eta' row)", color=True),
    Param("f1", 0.0, -10.0, 10.0, "Fresnel F1 (Bagher's second 'eta' row)", color=True),
    Param("lam", 0.0, 0.0, 1e8, "shadowing Λ", color=True),
    Param("c", 1e-6, 0.0, 1e110, "shadowing c", color=True),
    Param("k", 10.0, 0.0, 1000.0, "shadowing exponent k", color=True),
    Param("theta0", 1.0, -1.0, 1.6, "shadowing onset angle θ0 (radians)", color=True),
)
_IX = {p.name: i for i, p in enumerate(PARAMS)}
_I = tuple(_IX[k] for k in ("kd", "ks", "alpha", "p", "k_norm", "f0", "f1", "lam", "c", "k", "theta0"))
_I_KD, _I_KS, _I_AL, _I_P, _I_K, _I_F0, _I_F1, _I_LAM, _I_C, _I_KK, _I_T0 = _I


@formula
def _sgd_fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
    kd, ks, alpha, shape, k_norm = p[_I_KD], p[_I_KS], p[_I_AL], p[_I_P], p[_I_K]
    f0, f1, lam, c, k, theta0 = p[_I_F0], p[_I_F1], p[_I_LAM], p[_I_C], p[_I_KK], p[_I_T0]
    nl = dot3(nx, ny, nz, lx, ly, lz)
    nv = dot3(nx, ny, nz, vx, vy, vz)
    hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
    nh = dot3(nx, ny, nz, hx, hy, hz)
    cd = cos_theta_d(lx, ly, lz, vx, vy, vz, hx, hy, hz)
    d = d_sgd_bagher2012(nh, alpha, shape, k_norm)
    g = g1_sgd_bagher2012(nl, lam, c, k, theta0) * g1_sgd_bagher2012(nv, lam, c, k, theta0)
    # the fitted Fresnel can turn negative (f1 > 0 large): a reflectance cannot, clamp the lobe at 0
    fr = np.maximum(f_schlick_bagher2012(cd, f0, f1), 0.0)
    # fcos = f·(N·L): the N·L of the denominator cancels. Guard: N·V floored at TINY (finite, large values
    # at grazing view: the fitted G1 does not vanish there).
    spec = ks * d * g * fr / (np.pi * np.maximum(nv, TINY))
    out = fd_lambert(kd) * nl + spec
    return select(np.minimum(nl, nv) > 0.0, out, 0.0)


register(
    ModelFamily(
        name="sgd",
        build=lambda: _sgd_fcos,
        params=PARAMS,
        affine=("kd",),
        category="physical",
        summary="Bagher et al. 2012 shifted-gamma microfacet distribution with fitted shadowing and Fresnel",
        citation="M. M. Bagher, C. Soler, N. Holzschuch, 'Accurate fitting of measured reflectances using a "
        "Shifted Gamma micro-facet distribution', Computer Graphics Forum 31(4) (EGSR 2012)",
        doc="""Bagher, Soler & Holzschuch 2012, shifted-gamma distribution (SGD) microfacet model,
with a Lambertian part, in the form of the published MERL fits:

f = kd/π + ks · D(θh) · G1(θi) G1(θo) · max(F(θd), 0) / (π cosθi cosθo),
D = K · exp(−(α + tan²θh/α)) / ((α + tan²θh/α)^p · π cos⁴θh),
G1(θ) = max(1 + Λ (1 − exp(c (θ − θ0)^k)), 0) for θ > θ0, else 1,
F(θd) = F0 + (1 − F0)(1 − cosθd)⁵ − F1 cosθd,   cosθd = L·H.

All parameters are per channel, as fitted: kd, ks (0–100, 'albedo'), alpha (1e-6–2), p (0–3),
k_norm (1e-3–1e6, 'K'), f0, f1 (−10–10, the two rows of 'eta'), lam (0–1e8, 'Lambda'),
c (0–1e110), k (0–1000), theta0 (−1–1.6 rad). The fitted K replaces the paper's analytic
normalisation α^(p−1)/Γ(1 − p, α), and the fitted G1 its rational shadowing approximation.
Claims: reciprocal (each factor is symmetric in L and V). Not energy conserving (every factor is a
fit). Known flaws: F and G1 are fits that leave [0, 1] for some materials (clamped at 0; F reaches
3.4 for alum-bronze); G1 does not vanish at grazing view, so f grows like 1/cosθo there.""",
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "fitted D, G1 and F (F up to 3.4, G1 not vanishing at grazing)"},
    )
)
