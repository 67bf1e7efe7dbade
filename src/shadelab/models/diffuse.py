"""Diffuse models: Oren–Nayar 1994 (full and qualitative) and Minnaert 1941.

Both are zero unless ``N·L > 0`` and ``N·V > 0``.
"""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3
from shadelab.mathops import TINY, formula, select
from shadelab.models._params import param_positions
from shadelab.models.base import ModelFamily, Option, Param
from shadelab.models.registry import register
from shadelab.terms.diffuse import cos_azimuth, fd_oren_nayar_full, fd_oren_nayar_qualitative

KD = Param("kd", 0.8, 0.0, 1.0, "diffuse albedo", color=True)
SIGMA = Param("sigma", 0.3, 0.0, 1.5, "RMS facet slope angle σ (radians; 0 = Lambert)")
K_MIN = Param("k", 0.8, 0.0, 2.0, "Minnaert limb-darkening exponent (1 = Lambert)")
_ON_PARAMS = (KD, SIGMA)
_MINNAERT_PARAMS = (KD, K_MIN)


def _build_oren_nayar(form):
    term = fd_oren_nayar_full if form == "full" else fd_oren_nayar_qualitative
    i_kd, i_sigma = param_positions(_ON_PARAMS, "kd", "sigma")

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, sigma = p[i_kd], p[i_sigma]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        ci = np.minimum(np.maximum(nl, 0.0), 1.0)
        co = np.minimum(np.maximum(nv, 0.0), 1.0)
        cphi = cos_azimuth(ci, co, dot3(lx, ly, lz, vx, vy, vz))
        # the full form's C2 tan β term goes negative in grazing forward scattering for σ ≳ 0.7
        # (kd = 0.1, σ = 1, θi = θo = 88°, Δφ = 180°: f = −0.0035 as published): clamped at 0
        out = np.maximum(term(kd, ci, co, cphi, sigma), 0.0) * nl
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    return fcos


register(
    ModelFamily(
        name="oren_nayar",
        build=_build_oren_nayar,
        params=_ON_PARAMS,
        options=(Option("form", ("full", "qualitative"), "full",
                        "full: L1 + L2 of the 1994 paper (eqs. 27–31); "
                        "qualitative: A + B max(0, cos Δφ) sin α tan β"),),
        category="diffuse",
        summary="Oren–Nayar 1994: rough diffuse surface of V-cavities (full or qualitative)",
        citation="M. Oren, S. K. Nayar, 'Generalization of Lambert's reflectance model', SIGGRAPH 1994",
        doc="""Oren & Nayar 1994, a Lambertian surface of V-cavities with Gaussian slopes of RMS angle σ.

form='full': f = kd/π [C1 + cos Δφ C2 tan β + (1 − |cos Δφ|) C3 tan((α + β)/2)]
             + 0.17 kd²/π · σ²/(σ² + 0.13) · [1 − cos Δφ (2β/π)²]  (see terms.diffuse.fd_oren_nayar_full);
form='qualitative': f = kd/π (A + B max(0, cos Δφ) sin α tan β), A = 1 − 0.5σ²/(σ² + 0.33),
             B = 0.45σ²/(σ² + 0.09);  α = max(θi, θo), β = min(θi, θo), Δφ = φi − φo.

Parameters: kd (RGB, 0–1), sigma (0–1.5 rad). σ = 0 is Lambert exactly (kd/π). Claims: reciprocal;
the qualitative form is energy conserving for kd ≤ 1 (it reflects less than Lambert); the full form
is not claimed: its inter-reflection term L2 is a fit and the albedo reaches 1.017 at θ = 89° for
kd = 1, σ = 0.5 (measured by quadrature). Known flaw of the published full form, clamped here: for
σ ≳ 0.7 its C2 term makes f negative in grazing forward scattering (kd = 0.1, σ = 1,
θi = θo = 88°, Δφ = 180°: −0.0035); f is max(·, 0).""",
        energy_conserving=lambda o: o["form"] == "qualitative",
        reciprocal=True,
        caveats={"energy": "form='full': the fitted inter-reflection term L2 lifts the albedo to 1.017 at θ = 89° "
                 "for kd = 1, σ = 0.5"},
    )
)


def _build_minnaert():
    i_kd, i_k = param_positions(_MINNAERT_PARAMS, "kd", "k")

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, k = p[i_kd], p[i_k]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        # Guard: (N·V)^(k−1) is inf at grazing view for k < 1; N·V floored at TINY (finite, large values).
        ci = np.maximum(nl, 0.0)
        co = np.maximum(nv, TINY)
        out = kd * (k + 1.0) * (0.5 / np.pi) * ci**k * co ** (k - 1.0)
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    return fcos


register(
    ModelFamily(
        name="minnaert",
        build=_build_minnaert,
        params=_MINNAERT_PARAMS,
        affine=("kd",),
        category="diffuse",
        summary="Minnaert 1941: kd (k+1)/(2π) (cosθi cosθo)^(k−1)",
        citation="M. Minnaert, 'The reciprocity principle in lunar photometry', Astrophysical Journal 93, 1941",
        doc="""Minnaert 1941 limb-darkening law as a BRDF:

f = kd · (k + 1)/(2π) · ((N·L)(N·V))^(k − 1).

The factor (k + 1)/(2π) makes the albedo kd·(N·V)^(k − 1): exactly kd at normal incidence, ≤ kd for
k ≥ 1 and > kd towards grazing view for k < 1. k = 1 is Lambert. Parameters: kd (RGB, 0–1), k (0–2).
Claims: reciprocal. Not energy conserving for k < 1 (by design: it models limb brightening of
the Moon, k ≈ 0.5–1); f diverges at grazing view for k < 1 (finite, large values at the guard).""",
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "albedo kd·cos^(k−1)θo exceeds kd (and 1) at grazing view for k < 1"},
    )
)
