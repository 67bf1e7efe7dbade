"""Löw, Kronander, Ynnerman & Unger 2012 ("BRDF models for accurate and efficient rendering of glossy
surfaces", ACM TOG 31(1)): the smooth-surface model and the microfacet model with the ABC distribution.

Both have a Lambertian ``kd/π`` beside them (as the fit tables do) and are zero unless ``N·L > 0``
and ``N·V > 0``. Fresnel is the exact dielectric one of ``ior`` (Cook & Torrance's), at
``cos θd = L·H`` computed symmetrically (:func:`shadelab.terms.angles.cos_theta_d`).

The projected vectors
---------------------
Löw's smooth model is written ``S = A (1 + B ‖ip − op‖²)^(−C)`` with ``ip``, ``op`` the projections
on the tangent plane of the incident and outgoing directions, the incident one taken as the direction
of propagation of the light (towards the surface, as in the Rayleigh–Rice theory the model comes
from: the lobe peaks where the spatial frequency ``op − ip`` is 0, i.e. at the mirror direction).
In shadelab every direction points away from the surface (L = −i), so ``ip = −L_xy`` and the same
quantity is ``‖L_xy + V_xy‖²``. The fits README's ``‖ip + op‖`` is this form written with both
vectors pointing away; ``‖L_xy − V_xy‖`` would peak at retro-reflection and is wrong.
"""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3, half3
from shadelab.mathops import TINY, formula, select
from shadelab.models.base import ModelFamily, Option, Param
from shadelab.models.registry import register
from shadelab.terms.angles import cos_theta_d
from shadelab.terms.diffuse import fd_lambert
from shadelab.terms.fresnel import f_dielectric
from shadelab.terms.microfacet import g_v_groove, norm_abc, s_abc

KD = Param("kd", 0.5, 0.0, 1.0, "diffuse albedo (Lambertian kd/π part)", color=True)
A = Param("a", 10.0, 0.0, 1e5, "scale A of the specular lobe (Löw's A)", color=True, scale="log")
B = Param("b", 1000.0, 1e-3, 1e8, "lobe sharpness B", scale="log", width="lobe")
C = Param("c", 1.0, 1e-3, 10.0, "lobe fall-off exponent C")
IOR = Param("ior", 1.5, 1.0, 100.0, "index of refraction of the Fresnel term (Löw's eta)", color=True, scale="log")
PARAMS = (KD, A, B, C, IOR)


def _index(params):
    return {p.name: i for i, p in enumerate(params)}


_IX = _index(PARAMS)
_I_KD, _I_A, _I_B, _I_C, _I_IOR = (_IX[k] for k in ("kd", "a", "b", "c", "ior"))


@formula
def _smooth_fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
    kd, a, b, c, ior = p[_I_KD], p[_I_A], p[_I_B], p[_I_C], p[_I_IOR]
    nl = dot3(nx, ny, nz, lx, ly, lz)
    nv = dot3(nx, ny, nz, vx, vy, vz)
    lv = dot3(lx, ly, lz, vx, vy, vz)
    # ‖ip − op‖² = ‖L_xy + V_xy‖² = |L + V|² − (N·(L + V))² (see the module docstring)
    dp2 = np.maximum(2.0 * (1.0 + lv) - (nl + nv) * (nl + nv), 0.0)
    hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
    spec = a * (1.0 + b * dp2) ** (-c) * f_dielectric(cos_theta_d(lx, ly, lz, vx, vy, vz, hx, hy, hz), ior)
    out = (fd_lambert(kd) + spec) * nl
    return select(np.minimum(nl, nv) > 0.0, out, 0.0)


register(
    ModelFamily(
        name="low_smooth",
        build=lambda: _smooth_fcos,
        params=PARAMS,
        affine=("kd",),
        category="empirical",
        summary="Löw et al. 2012 smooth surface: A (1 + B‖ip − op‖²)^(−C) F(θd)",
        citation="J. Löw, J. Kronander, A. Ynnerman, J. Unger, 'BRDF models for accurate and efficient rendering "
        "of glossy surfaces', ACM TOG 31(1), 2012",
        doc="""Löw et al. 2012 smooth-surface model (their eqs. 10–12), with a Lambertian part:

f = kd/π + A · (1 + B ‖ip − op‖²)^(−C) · F(θd),   ‖ip − op‖² = ‖L_xy + V_xy‖² (directions away
from the surface; see the module docstring for the sign), F the exact dielectric Fresnel of ior at
cos θd = L·H.

Parameters: kd (RGB, 0–1); a (RGB, 0–1e5, Löw 'A'); b (1e-3–1e8); c (1e-3–10); ior (RGB, 1–100,
Löw 'eta'). Claims: reciprocal (‖L_xy + V_xy‖ and L·H are symmetric). Not energy conserving (A is a
free scale: the published A reach 2343). Known flaws: no masking or shadowing (G = 1), so f stays
finite but large at grazing mirror configurations; bbm's implementation takes cos θd from projected
vectors (sqrt(1 − ‖L_xy − V_xy‖²/4)), equal to L·H at the mirror direction, not elsewhere.""",
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "A is a fitted, unnormalised scale (up to 2343 in the published fits)"},
    )
)


def build_low_microfacet(normalization):
    scale = {"low2012_fits": 1.0 / np.pi, "paper": 1.0, "walter2007": 0.25}[normalization]
    normalized = normalization == "walter2007"

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, a, b, c, ior = p[_I_KD], p[_I_A], p[_I_B], p[_I_C], p[_I_IOR]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
        nh = dot3(nx, ny, nz, hx, hy, hz)
        cd = cos_theta_d(lx, ly, lz, vx, vy, vz, hx, hy, hz)
        d = s_abc(nh, b, c)
        if normalized:
            d = d * norm_abc(b, c)
        g = g_v_groove(nh, nl, nv, cd)
        # fcos = f·(N·L): the N·L of the denominator cancels. Guard: N·V floored at TINY (G ~ N·V there).
        spec = a * d * g * f_dielectric(cd, ior) * scale / np.maximum(nv, TINY)
        out = fd_lambert(kd) * nl + spec
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    return fcos


register(
    ModelFamily(
        name="low_microfacet",
        build=build_low_microfacet,
        params=PARAMS,
        affine=("kd",),
        options=(Option("normalization", ("low2012_fits", "paper", "walter2007"), "low2012_fits",
                        "low2012_fits: A·S·G·F/(π cosθi cosθo), the form of the published MERL fits; paper: "
                        "A·S·G·F/(cosθi cosθo) (eq. 15); walter2007: A·D·G·F/(4 cosθi cosθo) with the normalised "
                        "D = S/∫S cosθh dω"),),
        category="physical",
        summary="Löw et al. 2012 microfacet model: ABC distribution (1 + B(1 − N·H))^(−C), V-groove G, Fresnel",
        citation="J. Löw, J. Kronander, A. Ynnerman, J. Unger, 'BRDF models for accurate and efficient rendering "
        "of glossy surfaces', ACM TOG 31(1), 2012",
        doc="""Löw et al. 2012 microfacet model (their eq. 15), with a Lambertian part:

f = kd/π + A · S(θh) · G · F(θd) / (c cosθi cosθo),   S = (1 + B (1 − cosθh))^(−C),

G the V-groove masking (Cook & Torrance), F the exact dielectric Fresnel of ior at cos θd = L·H.
normalization: low2012_fits (c = π, default: the published MERL fits carry this factor) | paper
(c = 1, eq. 15 as printed) | walter2007 (c = 4 and S replaced by the normalised D = S·norm_abc(B, C),
∫ D cosθh dω = 1, computed in closed form: see :func:`shadelab.terms.microfacet.norm_abc`; with
A = 1 and F ≤ 1 a physical microfacet BRDF).

Parameters: kd (RGB, 0–1); a (RGB, 0–1e5, Löw 'A'); b (1e-3–1e8); c (1e-3–10); ior (RGB, 1–100).
Claims: reciprocal. Not claimed energy conserving: A is a free scale (up to 5710 in the fits); with
normalization='walter2007', a ≤ 1 and F ≤ 1 the lobe is a bounded microfacet BRDF.""",
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "A is a fitted, unnormalised scale (up to 5710 in the published fits)"},
    )
)
