"""Microfacet models: Torrance–Sparrow 1967, Cook–Torrance 1982, Walter et al. 2007 (GGX, Beckmann).

All share one form (Walter et al. 2007, eq. 20), with a Lambertian part,

    f(L, V) = kd/π + ks · F(V·H) · D(H) · G(L, V) / (c · (N·L)(N·V)),   c = 4 (see ``normalization``),

zero unless ``N·L > 0`` and ``N·V > 0``. The terms are chosen by options, not by classes:
``fresnel`` ∈ {none, schlick, dielectric, conductor} (parameters ``f0``/``f90``, ``ior``, ``eta``/``k``
per colour channel), ``masking`` (Smith separable / height-correlated / V-groove / Kelemen / Schlick),
``anisotropy`` for GGX and Beckmann. Parameters the chosen options do not use are ignored.

Anisotropic roughness ``alpha_x``/``alpha_y`` is measured along the tangent ``T`` and bitangent ``B``
of :func:`shadelab.geometry.frame3` (Duff et al. 2017) built from N alone: for N = +z, T = +x and
B = +y. That frame has a seam where ``N·z`` changes sign (see ``frame3``).

Regression: ``tests/test_mitsuba_reference.py`` compares ``ggx`` and ``beckmann`` with Mitsuba 3.9.1
``roughconductor`` to 1e-5 relative (``masking="smith_separable"``, Beckmann ``g1="walter"``).
"""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3, frame3, half3
from shadelab.mathops import TINY, formula, select
from shadelab.models._params import param_index
from shadelab.models.base import ModelFamily, Option, Param
from shadelab.models.conversions import k_schlick_beckmann1994, k_schlick_ggx_karis2013
from shadelab.models.registry import register
from shadelab.terms.angles import cos_theta_d
from shadelab.terms.diffuse import fd_lambert
from shadelab.terms.fresnel import f_conductor, f_dielectric, f_schlick
from shadelab.terms.microfacet import (
    d_beckmann,
    d_beckmann_aniso,
    d_ggx,
    d_ggx_aniso,
    d_torrance_sparrow,
    g_kelemen,
    g_schlick_ggx,
    g_smith_correlated,
    g_smith_separable,
    g_v_groove,
    gv_smith_correlated_beckmann_walter,
    gv_smith_correlated_ggx,
    gv_smith_separable_beckmann_walter,
    gv_smith_separable_ggx,
    lambda_beckmann,
    lambda_beckmann_walter,
    lambda_ggx,
    smith_t2,
    smith_t2_iso,
)

# --- parameters ------------------------------------------------------------------------------------

KD0 = Param("kd", 0.0, 0.0, 1.0, "diffuse albedo (Lambertian kd/π part)", color=True)
KD5 = Param("kd", 0.5, 0.0, 1.0, "diffuse albedo (Lambertian kd/π part)", color=True)
KS1 = Param("ks", 1.0, 0.0, 10.0, "specular scale (1 = physical; fits may use other values)", color=True)
KS5 = Param("ks", 0.5, 0.0, 10.0, "specular scale (1 = physical; fits may use other values)", color=True)
ALPHA = Param("alpha", 0.3, 1e-3, 2.0, "roughness α (GGX width / Beckmann RMS slope)", scale="log")
ALPHA_X = Param("alpha_x", 0.3, 1e-3, 2.0, "roughness along the tangent T (anisotropic)", scale="log")
ALPHA_Y = Param("alpha_y", 0.1, 1e-3, 2.0, "roughness along the bitangent B (anisotropic)", scale="log")
M_CT = Param("m", 0.3, 1e-3, 3.0, "Beckmann RMS facet slope m", scale="log")
M_TS = Param("m", 0.2, 1e-3, 0.5, "RMS facet angle m of the Gaussian (radians)", scale="log")
F0 = Param("f0", 0.04, 0.0, 1.0, "Schlick: reflectance at normal incidence", color=True)
F90 = Param("f90", 1.0, 0.0, 1.0, "Schlick: reflectance at grazing incidence", color=True)
IOR = Param("ior", 1.5, 0.1, 20.0, "dielectric: relative index of refraction η", color=True, scale="log")
# gold, as Mitsuba 3.9.1 scalar_rgb derives it from its spectral data (material="Au")
ETA = Param("eta", (0.143, 0.375, 1.442), 0.0, 20.0, "conductor: real part η of the complex index", color=True)
K_EXT = Param("k", (3.983, 2.386, 1.603), 0.0, 20.0, "conductor: extinction k (imaginary part)", color=True)

FRESNEL_CHOICES = ("none", "schlick", "dielectric", "conductor")


def _fresnel_option(default):
    return Option(
        "fresnel", FRESNEL_CHOICES, default,
        "none: F = 1; schlick: f0 + (f90 − f0)(1 − V·H)⁵ (Schlick 1994); dielectric: exact, index ior; "
        "conductor: exact, complex index eta + i·k",
    )


ANISO = Option("anisotropy", ("isotropic", "anisotropic"), "isotropic",
               "isotropic: one alpha; anisotropic: alpha_x along T, alpha_y along B (frame3 of N)")
NORMALIZATION = Option(
    "normalization", ("walter2007", "ngan2005", "cook1982"), "walter2007",
    "walter2007: D·G·F/(4 cosθi cosθo) (physical); ngan2005: D·G·F/(π cosθi cosθo) with normalised D "
    "(Ngan et al. 2005 fits); cook1982: as printed, F/π · D'G/(cosθi cosθo) with D' = πD (D without 1/π)",
)

# --- the shared formula ----------------------------------------------------------------------------


def build_microfacet(dist, idx, *, fresnel, masking, g1, anisotropy, normalization):
    """The fcos formula of a microfacet model with the chosen terms.

    ``dist`` ∈ {"ggx", "beckmann", "torrance_sparrow"}; ``idx`` maps parameter names to positions in
    ``p`` (:func:`shadelab.models._params.param_index`); roughness is ``p[idx['alpha']]`` (or
    ``alpha_x``/``alpha_y``, or ``m``). ``g1`` matters for the Beckmann Smith forms only.
    """
    aniso = anisotropy == "anisotropic"
    i_kd, i_ks = idx["kd"], idx["ks"]
    i_f0, i_f90, i_ior, i_eta, i_k = idx["f0"], idx["f90"], idx["ior"], idx["eta"], idx["k"]
    if "m" in idx:
        i_ax = i_ay = idx["m"]
    elif aniso:
        i_ax, i_ay = idx["alpha_x"], idx["alpha_y"]
    else:
        i_ax = i_ay = idx["alpha"]
    if normalization == "walter2007":
        scale = 0.25
    elif normalization == "ngan2005":
        scale = 1.0 / np.pi
    else:  # cook1982: (1/π) · (π D) = D
        scale = 1.0
    smith = masking in ("smith_separable", "smith_correlated")
    # isotropic GGX with Smith masking: G/(N·V) in closed form (terms.microfacet.gv_smith_*_ggx), one
    # division instead of four, the same values to 4e-16 (measured 2026-12-21: the float32 evaluation
    # 24 % faster on 2 threads, AMD EPYC Zen 5; op count 83 → 71)
    closed_gv = smith and dist == "ggx" and not aniso
    # isotropic Beckmann with Walter et al.'s rational G1 (Mitsuba's form): G/(N·V) as one fraction
    # (terms.microfacet.gv_smith_*_beckmann_walter), one division instead of seven
    closed_bw = smith and dist == "beckmann" and g1 == "walter" and not aniso
    if dist == "ggx":
        lam = lambda_ggx
    elif g1 == "walter":
        lam = lambda_beckmann_walter
    else:
        lam = lambda_beckmann

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, ks, ax, ay = p[i_kd], p[i_ks], p[i_ax], p[i_ay]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
        nh = dot3(nx, ny, nz, hx, hy, hz)
        vh = cos_theta_d(lx, ly, lz, vx, vy, vz, hx, hy, hz)  # ½(L·H + V·H): symmetric to the bit
        if aniso:
            (tx, ty, tz), (bx, by, bz) = frame3(nx, ny, nz)
        # distribution D
        if dist == "torrance_sparrow":
            d = d_torrance_sparrow(nh, ax)
        elif aniso:
            ht = dot3(tx, ty, tz, hx, hy, hz)
            hb = dot3(bx, by, bz, hx, hy, hz)
            d = d_ggx_aniso(ht, hb, nh, ax, ay) if dist == "ggx" else d_beckmann_aniso(ht, hb, nh, ax, ay)
        else:
            d = d_ggx(nh, ax) if dist == "ggx" else d_beckmann(nh, ax)
        # masking–shadowing G (or G/(N·V), where a closed form has it)
        if closed_gv:
            if masking == "smith_separable":
                gv = gv_smith_separable_ggx(nl, nv, ax)
            else:
                gv = gv_smith_correlated_ggx(nl, nv, ax)
        elif closed_bw:
            if masking == "smith_separable":
                gv = gv_smith_separable_beckmann_walter(nl, nv, ax)
            else:
                gv = gv_smith_correlated_beckmann_walter(nl, nv, ax)
        elif smith:
            if aniso:
                lam_l = lam(smith_t2(dot3(tx, ty, tz, lx, ly, lz), dot3(bx, by, bz, lx, ly, lz), nl, ax, ay))
                lam_v = lam(smith_t2(dot3(tx, ty, tz, vx, vy, vz), dot3(bx, by, bz, vx, vy, vz), nv, ax, ay))
            else:
                # isotropic: t2 = α² tan²θ from the cosine alone, (1 − c²)/c² (for unit L, V the same
                # value as the tangent-frame form, (T·L)² + (B·L)² = 1 − (N·L)², without the frame)
                lam_l = lam(smith_t2_iso(nl, ax))
                lam_v = lam(smith_t2_iso(nv, ax))
            if masking == "smith_separable":
                g = g_smith_separable(lam_l, lam_v)
            else:
                g = g_smith_correlated(lam_l, lam_v)
        elif masking == "v_groove":
            g = g_v_groove(nh, nl, nv, vh)
        elif masking == "kelemen":
            g = g_kelemen(nl, nv, vh)
        elif masking == "schlick_ggx":
            g = g_schlick_ggx(nl, nv, k_schlick_ggx_karis2013(np.sqrt(ax * ay)))
        else:  # schlick_beckmann
            g = g_schlick_ggx(nl, nv, k_schlick_beckmann1994(np.sqrt(ax * ay)))
        # Fresnel F
        if fresnel == "none":
            f = 1.0
        elif fresnel == "schlick":
            f = f_schlick(vh, p[i_f0], p[i_f90])
        elif fresnel == "dielectric":
            f = f_dielectric(vh, p[i_ior])
        else:
            f = f_conductor(vh, p[i_eta], p[i_k])
        # fcos = f·(N·L): the N·L of the denominator cancels. Guard: N·V → 0 is floored at TINY; every
        # masking term above vanishes at least like N·V there, so G/(N·V) stays bounded.
        if closed_gv or closed_bw:
            spec = ks * f * d * gv * scale
        else:
            spec = ks * f * d * g * scale / np.maximum(nv, TINY)
        out = fd_lambert(kd) * nl + spec
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    return fcos


def _builder(dist, params, **fixed):
    """A family's ``build``: its options (ModelFamily.formula passes every one) and the term choices
    ``fixed`` for the family."""
    idx = param_index(params)

    def build(**options):
        return build_microfacet(dist, idx, **fixed, **options)

    return build


#: the Fresnel parameters each ``fresnel`` option reads
_FRESNEL_READS = {"none": (), "schlick": ("f0", "f90"), "dielectric": ("ior",), "conductor": ("eta", "k")}


def _unread(options: dict) -> tuple[str, ...]:
    """The parameters a microfacet formula does not read with ``options`` (``ModelFamily.unread``): the
    other Fresnel forms' parameters, and the isotropic or the anisotropic roughness."""
    fresnel = _FRESNEL_READS[options.get("fresnel", "none")]
    out = [name for names in _FRESNEL_READS.values() for name in names if name not in fresnel]
    out += ["alpha"] if options.get("anisotropy") == "anisotropic" else ["alpha_x", "alpha_y"]
    return tuple(out)


def _sampler(kind, rough):
    """Importance-sampling hint: the lobe ``kind`` with the roughness parameters named in ``rough``."""

    def sampler(options, values):
        if options.get("anisotropy") == "anisotropic":
            ax, ay = values["alpha_x"], values["alpha_y"]
        else:
            ax = ay = values[rough]
        kd, ks = np.mean(values["kd"]), np.mean(values["ks"])
        w = ks / (kd + ks) if kd + ks > 0 else 1.0
        return kind, float(np.mean(ax)), float(np.mean(ay)), float(w)

    return sampler


def _energy(options) -> bool:
    masking = options.get("masking")
    if masking in ("schlick_ggx", "schlick_beckmann"):  # an isotropic k cannot follow anisotropic masking
        bounded = options.get("anisotropy", "isotropic") == "isotropic"
    else:
        bounded = masking in ("smith_separable", "smith_correlated", "v_groove")
    return options.get("normalization", "walter2007") == "walter2007" and bounded


_COMMON_CAVEATS = {
    "energy": "claimed (albedo ≤ kd + ks ≤ 1) only with normalization='walter2007' and a bounded masking term; "
    "masking='kelemen' is not a masking function (G = (N·L)(N·V)/(V·H)² exceeds 1 where (V·H)² < (N·L)(N·V)), "
    "the Schlick forms use one isotropic k = f(sqrt(αx αy)), which under-masks anisotropic lobes (albedo 1.4 "
    "measured for αx = 0.3, αy = 0.1), and the ngan2005 (×4/π) and cook1982 (×4) normalisations reflect more "
    "than they receive",
}

_MANUAL_TAIL = """
Parameters: kd (RGB, 0–1) diffuse albedo; ks (RGB, 0–10) specular scale; f0, f90 (RGB, 0–1) Schlick
Fresnel; ior (RGB, 0.1–20) dielectric index; eta, k (RGB, 0–20) conductor complex index (default gold
as Mitsuba 3 scalar_rgb derives it). Only the parameters of the chosen fresnel option are used.
Claims: reciprocal (f(L, V) = f(V, L): every term depends on L and V symmetrically, F on V·H = L·H);
energy conserving for kd + ks ≤ 1 with F ≤ 1 when normalization = walter2007 and masking is a Smith or
V-groove form, or a Schlick form with isotropic roughness (measured: ``shadelab validate``).
"""

_GGX_DOC = """Walter et al. 2007 microfacet BRDF with the GGX / Trowbridge–Reitz distribution.

f = kd/π + ks · F(V·H) D(H) G(L, V) / (4 (N·L)(N·V)),
D = α² / (π ((N·H)² (α² − 1) + 1)²)  (anisotropic: 1/(π αx αy ((H·T/αx)² + (H·B/αy)² + (N·H)²)²)),
Smith Λ = (−1 + sqrt(1 + α² tan²θ))/2 (exact for GGX).

Options: masking = smith_correlated (default; G = 1/(1 + Λ(L) + Λ(V)), Heitz 2014) | smith_separable
(G1(L)·G1(V), Walter 2007; Mitsuba's) | v_groove | kelemen | schlick_ggx (k = α/2, Karis 2013);
fresnel = none (default, F = 1: Mitsuba's default perfect-reflector roughconductor) | schlick |
dielectric | conductor; anisotropy = isotropic (alpha, 1e-3–2) | anisotropic (alpha_x, alpha_y).
""" + _MANUAL_TAIL

_BECKMANN_DOC = """Walter et al. 2007 microfacet BRDF with the Beckmann distribution.

f = kd/π + ks · F(V·H) D(H) G(L, V) / (4 (N·L)(N·V)),
D = exp(−tan²θh/α²) / (π α² cos⁴θh)  (α = RMS slope, 1e-3–2; anisotropic with alpha_x, alpha_y),
Smith Λ = (erf(a) − 1)/2 + exp(−a²)/(2a√π), a = 1/(α tanθ).

Options: masking = smith_correlated (default) | smith_separable | v_groove | kelemen | schlick_beckmann
(k = α·sqrt(2/π), Schlick 1994); g1 = exact (erf, default) | walter (Walter 2007's rational G1, max
0.313 % relative error; what Mitsuba 3 uses); fresnel = none (default) | schlick | dielectric |
conductor; anisotropy = isotropic | anisotropic.
""" + _MANUAL_TAIL

_CT_DOC = """Cook & Torrance 1982 ("A reflectance model for computer graphics", ACM TOG 1(1)).

f = kd/π + ks · F D G / (c (N·L)(N·V)) with the Beckmann distribution of RMS slope m (1e-3–3),
D = exp(−tan²θh/m²)/(π m² cos⁴θh), V-groove masking G = min(1, 2(N·H)(N·V)/(V·H), 2(N·H)(N·L)/(V·H)).

Options: fresnel = schlick (default, f0/f90) | dielectric (ior; Cook–Torrance's own choice, with the
index fitted from f0) | conductor (eta, k) | none; normalization = walter2007 (c = 4, physical,
default) | ngan2005 (c = π with the normalised D: the form of Ngan et al. 2005's MERL fits, whose
"eta" is f0 and "albedo" ks) | cook1982 (as printed: F/π · D'G/((N·L)(N·V)), D' = πD, i.e. c = 1).
""" + _MANUAL_TAIL

_TS_DOC = """Torrance & Sparrow 1967 ("Theory for off-specular reflection from roughened surfaces",
JOSA 57(9)), the physically based model the paper names, with a Lambertian part as in the original.

f = kd/π + ks · F(V·H) D(H) G / (4 (N·L)(N·V)),
D = exp(−θh²/m²) / (π m² · F(m)/m) — Gaussian in the facet angle θh = arccos(N·H), m the RMS facet
angle in radians (1e-3–0.5; normalised with Dawson's integral F, see
:func:`shadelab.terms.microfacet.d_torrance_sparrow`), V-groove masking G (as derived in the paper).

Options: fresnel = dielectric (default, ior 1.5: Torrance–Sparrow's exact dielectric Fresnel) | schlick
| conductor | none.
""" + _MANUAL_TAIL

_GGX_PARAMS = (KD0, KS1, ALPHA, ALPHA_X, ALPHA_Y, F0, F90, IOR, ETA, K_EXT)
_CT_PARAMS = (KD5, KS5, M_CT, F0, F90, IOR, ETA, K_EXT)
_TS_PARAMS = (KD5, KS5, M_TS, F0, F90, IOR, ETA, K_EXT)

register(
    ModelFamily(
        name="torrance_sparrow",
        build=_builder("torrance_sparrow", _TS_PARAMS, masking="v_groove", g1="exact", anisotropy="isotropic",
                       normalization="walter2007"),
        params=_TS_PARAMS,
        affine=("kd",),
        unread=_unread,
        options=(_fresnel_option("dielectric"),),
        category="physical",
        summary="Torrance–Sparrow 1967: Gaussian facet angles, V-groove masking, Fresnel, + Lambert",
        citation="K. E. Torrance, E. M. Sparrow, 'Theory for off-specular reflection from roughened surfaces', "
        "JOSA 57(9), 1967",
        doc=_TS_DOC,
        energy_conserving=True,
        reciprocal=True,
        sampler=_sampler("beckmann", "m"),
    )
)

register(
    ModelFamily(
        name="cook_torrance",
        build=_builder("beckmann", _CT_PARAMS, masking="v_groove", g1="exact", anisotropy="isotropic"),
        params=_CT_PARAMS,
        affine=("kd",),
        unread=_unread,
        options=(_fresnel_option("schlick"), NORMALIZATION),
        category="physical",
        summary="Cook–Torrance 1982: Beckmann D, V-groove G, Fresnel, + Lambert",
        citation="R. L. Cook, K. E. Torrance, 'A reflectance model for computer graphics', ACM TOG 1(1), 1982; "
        "A. Ngan, F. Durand, W. Matusik, 'Experimental analysis of BRDF models', EGSR 2005",
        doc=_CT_DOC,
        energy_conserving=lambda o: _energy({**o, "masking": "v_groove"}),
        reciprocal=True,
        caveats=_COMMON_CAVEATS,
        sampler=_sampler("beckmann", "m"),
    )
)

_GGX_MASKING = Option(
    "masking", ("smith_correlated", "smith_separable", "v_groove", "kelemen", "schlick_ggx"), "smith_correlated",
    "smith_correlated: 1/(1+Λ(L)+Λ(V)); smith_separable: G1(L)G1(V); v_groove; kelemen: (N·L)(N·V)/(V·H)²; "
    "schlick_ggx: Schlick's G1 with k = α/2",
)
_BECKMANN_MASKING = Option(
    "masking", ("smith_correlated", "smith_separable", "v_groove", "kelemen", "schlick_beckmann"),
    "smith_correlated",
    "smith_correlated: 1/(1+Λ(L)+Λ(V)); smith_separable: G1(L)G1(V); v_groove; kelemen: (N·L)(N·V)/(V·H)²; "
    "schlick_beckmann: Schlick's G1 with k = α·sqrt(2/π)",
)
_G1 = Option("g1", ("exact", "walter"), "exact",
             "Beckmann Smith Λ: exact (erf) or Walter 2007's rational approximation (max 0.313 % error in G1)")

register(
    ModelFamily(
        name="ggx",
        build=_builder("ggx", _GGX_PARAMS, g1="exact", normalization="walter2007"),
        params=_GGX_PARAMS,
        affine=("kd",),
        unread=_unread,
        options=(_fresnel_option("none"), _GGX_MASKING, ANISO),
        category="physical",
        summary="Walter et al. 2007 microfacet BRDF, GGX/Trowbridge–Reitz D, Smith G",
        citation="B. Walter, S. R. Marschner, H. Li, K. E. Torrance, 'Microfacet models for refraction through "
        "rough surfaces', EGSR 2007; T. S. Trowbridge, K. P. Reitz, JOSA 65(5), 1975; E. Heitz, "
        "'Understanding the masking-shadowing function in microfacet-based BRDFs', JCGT 3(2), 2014",
        doc=_GGX_DOC,
        energy_conserving=_energy,
        reciprocal=True,
        caveats=_COMMON_CAVEATS,
        sampler=_sampler("ggx", "alpha"),
    )
)

register(
    ModelFamily(
        name="beckmann",
        build=_builder("beckmann", _GGX_PARAMS, normalization="walter2007"),
        params=_GGX_PARAMS,
        affine=("kd",),
        unread=_unread,
        options=(_fresnel_option("none"), _BECKMANN_MASKING, _G1, ANISO),
        category="physical",
        summary="Walter et al. 2007 microfacet BRDF, Beckmann D, Smith G (exact or rational Λ)",
        citation="B. Walter, S. R. Marschner, H. Li, K. E. Torrance, 'Microfacet models for refraction through "
        "rough surfaces', EGSR 2007; P. Beckmann, A. Spizzichino, 1963",
        doc=_BECKMANN_DOC,
        energy_conserving=_energy,
        reciprocal=True,
        caveats=_COMMON_CAVEATS,
        sampler=_sampler("beckmann", "alpha"),
    )
)
