"""He, Torrance, Sillion & Greenberg 1991: the directional-diffuse lobe of a physical-optics model.

The seventh model of Ngan et al. 2005 (``ngan_he`` fits). Only the directional-diffuse part
``ρ_dd`` is implemented, with a Lambertian ``kd/π`` beside it (as every fit table has); the ideal
specular spike (a delta, eq. 16) has no BRDF value and is left out, as in Ngan et al.'s fits.
"""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3
from shadelab.mathops import TINY, formula, select
from shadelab.models.base import ModelFamily, Param
from shadelab.models.registry import register
from shadelab.terms.diffuse import fd_lambert
from shadelab.terms.fresnel import f_dielectric
from shadelab.terms.physical_optics import (
    he_distribution,
    he_effective_roughness,
    he_geometry,
    he_shadowing1,
)

PARAMS = (
    Param("kd", 0.5, 0.0, 1.0, "diffuse albedo (Lambertian kd/π part)", color=True),
    Param("ks", 1.0, 0.0, 1e10, "specular scale (Ngan 2005 'albedo'; 1 = the physical model)", color=True,
          scale="log"),
    Param("tau", 3.0, 0.1, 1000.0, "autocorrelation length τ of the surface heights (µm)", scale="log"),
    Param("sigma0", 0.18, 1e-3, 100.0, "RMS surface height σ0 (µm)", scale="log", width="lobe"),
    Param("ior", 1.5, 1.0, 100.0, "real index of refraction (Ngan 'eta')", color=True, scale="log"),
    Param("wavelength", 0.55, 0.3, 1.0, "wavelength λ (µm), the same for every colour channel (as Ngan's fits)",
          color=True, fitted=False),
)


def _index(params):
    return {p.name: i for i, p in enumerate(params)}


def build_he():
    ix = _index(PARAMS)
    i_kd, i_ks, i_tau, i_s0, i_ior, i_lam = (ix[k] for k in ("kd", "ks", "tau", "sigma0", "ior", "wavelength"))

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        kd, ks, tau, sigma0, ior, lam = p[i_kd], p[i_ks], p[i_tau], p[i_s0], p[i_ior], p[i_lam]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        lv = dot3(lx, ly, lz, vx, vy, vz)
        # cos θd = |L + V|/2 = sqrt((1 + L·V)/2): symmetric in L and V (clamped: rounding)
        cd = np.sqrt(np.maximum(0.5 * (1.0 + lv), 0.0))
        sig = he_effective_roughness(nl, nv, tau, sigma0)
        k = 2.0 * np.pi * sig * (nl + nv) / lam
        g = k * k
        # |(L + V)_xy|² = |L + V|² − (N·(L + V))²
        vxy2 = np.maximum(2.0 * (1.0 + lv) - (nl + nv) * (nl + nv), 0.0)
        d = he_distribution(g, vxy2, tau, lam)
        s = he_shadowing1(nl, tau, sigma0) * he_shadowing1(nv, tau, sigma0)
        spec = ks * f_dielectric(cd, ior) * s * he_geometry(lv, nl, nv) * d / (np.pi * np.maximum(nv, TINY))
        out = fd_lambert(kd) * nl + spec
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    return fcos


_DOC = """He, Torrance, Sillion & Greenberg 1991 ("A comprehensive physical model for light reflection",
SIGGRAPH '91), directional-diffuse term, as fitted by Ngan et al. 2005:

f = kd/π + ks · F(θd) · S(θi) S(θo) · G · D / (π cosθi cosθo),

F the exact dielectric Fresnel of ``ior`` at cosθd = |L + V|/2; S Smith's shadowing of a Gaussian
surface (eqs. 24–25 with the errata's exponential); G = (2(1 + L·V)/(cosθi + cosθo))² (eq. 76 for
unpolarised light); D the series of eq. 78,

D = π²τ²/(4λ²) Σ_{m≥1} g^m e^{−g}/(m! m) exp(−τ² k² v_xy²/(4m)),  g = (2π σ (cosθi + cosθo)/λ)²,

σ the effective roughness of eq. 80 (Newton–Raphson, 6 steps, residual < 1e-12).

Simplification (see :func:`shadelab.terms.physical_optics.he_distribution`): the series is summed
to m = 48 for g ≤ 18 (truncation < 1e-9 relative) and replaced by its rough-surface limit
exp(−τ²k²v_xy²/(4g))/g above g = 19, blended in between (Westin et al.'s choice); one fixed
wavelength for all colour channels (default 0.55 µm). The tables do not state Ngan's wavelength;
that it is one for all channels is measured: with one λ the R:G:B ratios of the He highlights of the
three acrylics equal those of their Cook–Torrance, Ward and Ashikhmin–Shirley fits (1 : 0.68 : 0.42
violet, 1 : 0.66 : 0.40 blue, 1 : 0.81 : 0.49 green), while per-channel λ = 0.65/0.55/0.45 µm gives
1 : 1.21 : 1.41 for violet. Its absolute value is not recoverable from the tables: the He peak values
of these fits exceed the Cook–Torrance ones by 1.5–50× at every λ in 0.4–0.7 µm, so the fitted
lobes are narrower than the other models' (a known weakness of the Ngan He fits, not resolved here).

Parameters: kd (RGB, 0–1); ks (RGB, Ngan 'albedo', up to 2e9 in the fits); tau (µm, 0.1–1000;
Ngan 'autocorrelation'); sigma0 (µm, 1e-3–100; Ngan 'roughness'); ior (RGB, 1–100; Ngan 'eta');
wavelength (µm, 0.3–1). Claims: reciprocal (every factor is symmetric in L and V). Not energy
conserving as fitted (ks ≠ 1). Known flaws: the ideal specular spike and the uniform diffuse term of
the paper are not part of it; the polarisation of the paper is averaged (unpolarised light); the
cost is ~64 exponentials per evaluation.
"""

register(
    ModelFamily(
        name="he",
        build=build_he,
        params=PARAMS,
        affine=("kd",),
        category="physical",
        summary="He et al. 1991: physical-optics directional-diffuse lobe (τ, σ0, η, λ)",
        citation="X. D. He, K. E. Torrance, F. X. Sillion, D. P. Greenberg, 'A comprehensive physical model for "
        "light reflection', SIGGRAPH 1991; A. Ngan, F. Durand, W. Matusik, EGSR 2005",
        doc=_DOC,
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "fitted specular scales ks ≠ 1, and the truncated series is not normalised"},
    )
)
