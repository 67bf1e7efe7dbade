"""The paper's models: Lambert (1), Phong (2), Blinn (3) and their many-light sums (4), (5), in the
paper's intensity form and in energy-normalised form.

Intensity form (``lambert``, ``phong``, ``blinn``): the paper's numbers are kept, i.e. for one light

    Il · fcos = Il · (kd · max(N·L, 0) + ks · x**n · gate),   x = max(R·V, 0) or max(N·H, 0),

so ``f = kd + ks · x**n / (N·L)``: *not* energy conserving, not reciprocal (the 1/(N·L) factor), and
with the paper's ``ka`` for the ambient term ``Ia · ka``.

Normalised form (``*_normalized``): ``f = kd/π + ks · C(n) · x**n`` with the normalisations of
:mod:`shadelab.terms.normalization`; energy conserving for ``kd + ks ≤ 1``.

The specular gate
-----------------
Formulas (2)–(5) as printed do not gate the specular term where ``N·L ≤ 0``: a light behind the
surface still produces a highlight wherever ``R·V > 0`` or ``N·H > 0``. shadelab supports both through
the option ``specular_gate``: ``"nl"`` (default) multiplies the specular term by ``[N·L > 0]``,
``"none"`` follows the printed formulas. The default is gated because the ungated form lights the
unlit side of objects (a Blinn highlight appears up to 90° past the terminator for grazing lights),
which no physical surface does and which makes the models incomparable with the BRDF-based ones.
"""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3, half3
from shadelab.mathops import formula, select
from shadelab.models._params import param_positions
from shadelab.models.base import ModelFamily, Option, Param
from shadelab.models.registry import register
from shadelab.terms.normalization import (
    norm_blinn_phong_approx,
    norm_blinn_phong_exact,
    norm_lambert,
    norm_phong,
)
from shadelab.terms.power import SPEC_POWERS

# --- parameters ------------------------------------------------------------------------------------

KA = Param("ka", 0.1, 0.0, 1.0, "ambient reflection coefficient (Ia·ka)", color=True, in_formula=False)
KD = Param("kd", 0.6, 0.0, 1.0, "diffuse reflection coefficient", color=True)
KS = Param("ks", 0.4, 0.0, 1.0, "specular reflection coefficient", color=True)
N_RV = Param("n", 100.0, 1.0, 1e6, "Phong exponent of R·V (1 = broad, 1000 = mirror-like)", scale="log",
             width="exponent_rv")
N_NH = Param("n", 100.0, 1.0, 1e6, "Blinn exponent of N·H (1 = broad, 1000 = mirror-like)", scale="log")
LAMBERT_PARAMS = (KA, KD)
PHONG_PARAMS = (KA, KD, KS, N_RV)
BLINN_PARAMS = (KA, KD, KS, N_NH)

GATE = Option(
    "specular_gate",
    ("nl", "none"),
    "nl",
    "'nl' zeroes the specular term where N·L ≤ 0; 'none' follows the printed formulas (ungated)",
)
POWER = Option(
    "power",
    tuple(SPEC_POWERS),
    "pow",
    "how x**n is computed: " + "; ".join(f"{k}: {v.summary}" for k, v in SPEC_POWERS.items()),
)
BLINN_NORM = Option(
    "normalization",
    ("exact", "approx"),
    "exact",
    "'exact' = (n+2)(n+4)/(8π(2^(−n/2)+n)) (Giesen 2009); 'approx' = (n+8)/(8π) (RTR 2008)",
)

# --- formulas --------------------------------------------------------------------------------------


def _build_lambert(normalized: bool):
    k = norm_lambert() if normalized else 1.0
    (i_kd,) = param_positions(LAMBERT_PARAMS, "kd")

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd = p[i_kd]
        return k * kd * np.maximum(dot3(nx, ny, nz, lx, ly, lz), 0.0)

    return fcos


def _build_phong(normalized: bool, power: str, specular_gate: str):
    spow = SPEC_POWERS[power].fn
    gated = specular_gate == "nl"
    kdiff = norm_lambert() if normalized else 1.0
    i_kd, i_ks, i_n = param_positions(PHONG_PARAMS, "kd", "ks", "n")

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, ks, n = p[i_kd], p[i_ks], p[i_n]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        # R·V = (2(N·L)N − L)·V = 2(N·L)(N·V) − L·V: the same value without forming R, and symmetric
        # in L and V to the last bit (forming R first breaks reciprocity by ~1e-12 once x**n
        # amplifies the rounding at n ≈ 10⁴)
        rv = 2.0 * nl * dot3(nx, ny, nz, vx, vy, vz) - dot3(lx, ly, lz, vx, vy, vz)
        # (R·V)^n with R·V < 0 is NaN for fractional n and a spurious lobe for even n: clamp at 0
        spec = ks * spow(np.maximum(rv, 0.0), n)
        if normalized:
            spec = spec * norm_phong(n) * np.maximum(nl, 0.0)
        if gated:
            spec = select(nl > 0.0, spec, 0.0)
        return kdiff * kd * np.maximum(nl, 0.0) + spec

    return fcos


def _build_blinn(normalization: str | None, power: str, specular_gate: str):
    """``normalization``: None for the paper's intensity form, "exact" or "approx" (``blinn_normalized``)."""
    normalized = normalization is not None
    spow = SPEC_POWERS[power].fn
    gated = specular_gate == "nl"
    kdiff = norm_lambert() if normalized else 1.0
    exact = normalization == "exact"
    i_kd, i_ks, i_n = param_positions(BLINN_PARAMS, "kd", "ks", "n")

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, ks, n = p[i_kd], p[i_ks], p[i_n]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
        spec = ks * spow(np.maximum(dot3(nx, ny, nz, hx, hy, hz), 0.0), n)
        if normalized:
            c = norm_blinn_phong_exact(n) if exact else norm_blinn_phong_approx(n)
            spec = spec * c * np.maximum(nl, 0.0)
        if gated:
            spec = select(nl > 0.0, spec, 0.0)
        return kdiff * kd * np.maximum(nl, 0.0) + spec

    return fcos


def _exact_power(options: dict) -> bool:
    """Energy claims hold only with an exact x**n (cheap forms may exceed it)."""
    return SPEC_POWERS[options["power"]].exact


# --- registry entries ------------------------------------------------------------------------------

_PAPER = "Romaniuk & Otryshko, lighting models of computer graphics (Vinnytsia National Technical University)"

register(
    ModelFamily(
        name="lambert",
        build=lambda: _build_lambert(False),
        params=LAMBERT_PARAMS,
        affine=("kd",),
        summary="paper (1): Id = Il·kd·(N·L), intensity form",
        citation=f"Lambert 1760, Photometria; {_PAPER}, formula (1)",
        doc="f = kd (so that Il·f·cosθ = Il·kd·max(N·L, 0)). Not normalised: reflects π·kd.",
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "intensity form: f = kd reflects π·kd, > 1 for kd > 1/π"},
    )
)
register(
    ModelFamily(
        name="phong",
        build=lambda power, specular_gate: _build_phong(False, power, specular_gate),
        params=PHONG_PARAMS,
        affine=("kd",),
        options=(POWER, GATE),
        summary="paper (2)/(4): kd·max(N·L,0) + ks·(R·V)^n, intensity form",
        citation=f"Phong 1975, 'Illumination for computer generated pictures', CACM 18(6); {_PAPER} (2), (4)",
        doc="f = kd + ks·max(R·V,0)^n / (N·L), R = 2(N·L)N − L.",
        energy_conserving=False,
        reciprocal=False,
        caveats={
            "energy": "intensity form: neither term is normalised",
            "reciprocity": "the specular term divided by N·L is not symmetric in L and V",
        },
    )
)
register(
    ModelFamily(
        name="blinn",
        build=lambda power, specular_gate: _build_blinn(None, power, specular_gate),
        params=BLINN_PARAMS,
        affine=("kd",),
        options=(POWER, GATE),
        summary="paper (3)/(5): kd·max(N·L,0) + ks·(N·H)^n, intensity form",
        citation=f"Blinn 1977, 'Models of light reflection for computer synthesized pictures', "
        f"SIGGRAPH; {_PAPER} (3), (5)",
        doc="f = kd + ks·max(N·H,0)^n / (N·L), H = (L+V)/|L+V|.",
        energy_conserving=False,
        reciprocal=False,
        caveats={
            "energy": "intensity form: neither term is normalised",
            "reciprocity": "the specular term divided by N·L is not symmetric in L and V",
        },
    )
)
register(
    ModelFamily(
        name="lambert_normalized",
        build=lambda: _build_lambert(True),
        params=LAMBERT_PARAMS,
        affine=("kd",),
        category="classic",
        summary="energy-normalised Lambert: f = kd/π",
        citation="Lambert 1760, Photometria",
        doc="f = kd/π: reflects exactly the fraction kd at every incidence.",
        energy_conserving=True,
        reciprocal=True,
    )
)
register(
    ModelFamily(
        name="phong_normalized",
        build=lambda power, specular_gate: _build_phong(True, power, specular_gate),
        params=PHONG_PARAMS,
        affine=("kd",),
        options=(POWER, GATE),
        summary="normalised Phong: kd/π + ks·(n+2)/(2π)·(R·V)^n",
        citation="Lewis 1994, 'Making shaders more physically plausible', CGF 13(2); "
        "Lafortune & Willems 1994, 'Using the modified Phong reflectance model for physically based "
        "rendering', KU Leuven CW 197",
        doc="f = kd/π + ks·(n+2)/(2π)·max(R·V,0)^n. Albedo is ≤ kd + ks, equal at normal incidence.",
        energy_conserving=_exact_power,
        caveats={"energy": "cheap approximations of x**n overshoot (Schlick 1994 reaches 1.9)"},
        reciprocal=True,
    )
)
register(
    ModelFamily(
        name="blinn_normalized",
        build=lambda power, specular_gate, normalization: _build_blinn(normalization, power, specular_gate),
        params=BLINN_PARAMS,
        affine=("kd",),
        options=(POWER, GATE, BLINN_NORM),
        summary="normalised Blinn–Phong: kd/π + ks·C(n)·(N·H)^n",
        citation="Giesen 2009, 'Derivation of Phong and Blinn-Phong BRDF normalization factors'; "
        "Akenine-Möller, Haines & Hoffman, Real-Time Rendering 3rd ed. 2008, §7.6",
        doc="f = kd/π + ks·C(n)·max(N·H,0)^n, C exact (Giesen) or (n+8)/(8π). The exact C makes the "
        "specular albedo 1 at normal incidence; at grazing incidence the lobe can reflect slightly "
        "more (up to a few per cent for small n), as Blinn–Phong lacks a masking term.",
        energy_conserving=lambda o: _exact_power(o) and o["normalization"] == "exact",
        caveats={"energy": "cheap approximations of x**n and the (n+8)/(8π) normalisation overshoot "
                           "(1.024 at n = 20)"},
        reciprocal=True,
    )
)
