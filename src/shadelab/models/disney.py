"""Disney principled BRDF (Burley 2012), following the reference shader ``disney.brdf`` of Disney's
BRDF Explorer.

What is left out: the 2015 BSDF extensions (transmission, thin surfaces); the course notes' remapping
of the specular G roughness to ``(0.5 + r/2)²`` (the reference shader uses the D roughness, as here);
and the luminance-normalised tint is a parameter (``tint``), because shadelab formulas see one colour
channel at a time — pass :func:`disney_tint` of the base colour to reproduce Burley's ``Ctint``.
"""

from __future__ import annotations

import numpy as np

from shadelab.geometry import dot3, frame3, half3
from shadelab.mathops import TINY, formula, select
from shadelab.models._params import param_positions
from shadelab.models.base import ModelFamily, Param
from shadelab.models.conversions import alpha_clearcoat_burley2012, alpha_from_roughness_burley2012
from shadelab.models.registry import register
from shadelab.terms.angles import cos_theta_d
from shadelab.terms.diffuse import fd_burley_factor, fd_disney_subsurface_factor, fd_lambert
from shadelab.terms.fresnel import f_schlick
from shadelab.terms.microfacet import (
    d_ggx_aniso,
    d_gtr1,
    g_smith_separable,
    lambda_ggx,
    smith_t2,
    smith_t2_iso,
)

_PARAMS = (
    Param("kd", (0.8, 0.4, 0.2), 0.0, 1.0, "base colour (Burley's baseColor; diffuse albedo, metal colour)",
          color=True),
    Param("metallic", 0.0, 0.0, 1.0, "0 dielectric, 1 metal (lerp)"),
    Param("subsurface", 0.0, 0.0, 1.0, "lerp from Burley diffuse to the subsurface approximation"),
    Param("specular", 0.5, 0.0, 1.0, "dielectric specular amount: f0 = 0.08·specular (0.5 → f0 = 0.04)"),
    Param("specular_tint", 0.0, 0.0, 1.0, "tints the dielectric f0 towards `tint`"),
    Param("roughness", 0.5, 0.0, 1.0, "perceptual roughness r, α = r² (alpha_from_roughness_burley2012)"),
    Param("anisotropic", 0.0, 0.0, 1.0, "aspect: αx = α/sqrt(1 − 0.9a), αy = α·sqrt(1 − 0.9a) (T, B of frame3)"),
    Param("sheen", 0.0, 0.0, 1.0, "grazing sheen lobe amount"),
    Param("sheen_tint", 0.5, 0.0, 1.0, "tints the sheen towards `tint`"),
    Param("clearcoat", 0.0, 0.0, 1.0, "clear-coat lobe amount (f0 = 0.04, GTR1, fixed G roughness 0.25)"),
    Param("clearcoat_gloss", 1.0, 0.0, 1.0, "clear-coat gloss: GTR1 α from 0.1 (0) to 0.001 (1)"),
    Param("tint", 1.0, 0.0, 10.0, "Burley's Ctint = baseColor / luminance(baseColor); see disney_tint", color=True),
)


def disney_tint(base_color):
    """Burley's tint colour ``C / lum(C)``, ``lum = 0.3 R + 0.6 G + 0.1 B`` (white where lum = 0)."""
    c = np.asarray(base_color, dtype=float) * np.ones(3)
    lum = 0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2]
    return tuple(c / lum) if lum > 0 else (1.0, 1.0, 1.0)


@formula
def _mix(a, b, t):
    return a * (1.0 - t) + b * t


def _build_disney():
    i_base, i_metallic, i_subsurface, i_specular, i_spec_tint, i_rough = param_positions(
        _PARAMS, "kd", "metallic", "subsurface", "specular", "specular_tint", "roughness")
    i_aniso, i_sheen, i_sheen_tint, i_clearcoat, i_cc_gloss, i_tint = param_positions(
        _PARAMS, "anisotropic", "sheen", "sheen_tint", "clearcoat", "clearcoat_gloss", "tint")

    @formula
    def fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p):
        base, metallic, subsurface = p[i_base], p[i_metallic], p[i_subsurface]
        specular, spec_tint, rough = p[i_specular], p[i_spec_tint], p[i_rough]
        aniso, sheen, sheen_tint = p[i_aniso], p[i_sheen], p[i_sheen_tint]
        clearcoat, cc_gloss, tint = p[i_clearcoat], p[i_cc_gloss], p[i_tint]
        nl = dot3(nx, ny, nz, lx, ly, lz)
        nv = dot3(nx, ny, nz, vx, vy, vz)
        ci = np.minimum(np.maximum(nl, 0.0), 1.0)
        co = np.minimum(np.maximum(nv, 0.0), 1.0)
        hx, hy, hz = half3(lx, ly, lz, vx, vy, vz)
        nh = dot3(nx, ny, nz, hx, hy, hz)
        lh = cos_theta_d(lx, ly, lz, vx, vy, vz, hx, hy, hz)  # ½(L·H + V·H): symmetric to the bit
        (tx, ty, tz), (bx, by, bz) = frame3(nx, ny, nz)
        # diffuse: Burley's retro-reflective lobe mixed with the subsurface approximation
        fd = fd_burley_factor(ci, co, lh, rough)
        ss = fd_disney_subsurface_factor(ci, co, lh, rough)
        diffuse = fd_lambert(base) * _mix(fd, ss, subsurface)
        # sheen
        fh = f_schlick(lh, 0.0, 1.0)
        diffuse = (diffuse + fh * sheen * _mix(1.0, tint, sheen_tint)) * (1.0 - metallic)
        # primary specular: anisotropic GGX (GTR2), Smith separable G with the same α, Schlick F
        aspect = np.sqrt(1.0 - 0.9 * aniso)
        a = alpha_from_roughness_burley2012(rough)
        ax = np.maximum(0.001, a / aspect)
        ay = np.maximum(0.001, a * aspect)
        ds = d_ggx_aniso(dot3(tx, ty, tz, hx, hy, hz), dot3(bx, by, bz, hx, hy, hz), nh, ax, ay)
        cspec0 = _mix(specular * 0.08 * _mix(1.0, tint, spec_tint), base, metallic)
        fs = _mix(cspec0, 1.0, fh)
        lam_l = lambda_ggx(smith_t2(dot3(tx, ty, tz, lx, ly, lz), dot3(bx, by, bz, lx, ly, lz), nl, ax, ay))
        lam_v = lambda_ggx(smith_t2(dot3(tx, ty, tz, vx, vy, vz), dot3(bx, by, bz, vx, vy, vz), nv, ax, ay))
        gs = g_smith_separable(lam_l, lam_v)
        # clear coat: GTR1 with α from the gloss, Smith GGX G with α = 0.25, f0 = 0.04
        dr = d_gtr1(nh, alpha_clearcoat_burley2012(cc_gloss))
        fr = _mix(0.04, 1.0, fh)
        gr = g_smith_separable(lambda_ggx(smith_t2_iso(nl, 0.25)), lambda_ggx(smith_t2_iso(nv, 0.25)))
        # fcos = f·(N·L); the specular 1/(4 (N·L)(N·V)) loses its N·L. Guard: N·V floored at TINY (G ~ N·V).
        spec = (gs * fs * ds + 0.25 * clearcoat * gr * fr * dr) * 0.25 / np.maximum(nv, TINY)
        out = diffuse * nl + spec
        return select(np.minimum(nl, nv) > 0.0, out, 0.0)

    return fcos


register(
    ModelFamily(
        name="disney",
        build=_build_disney,
        params=_PARAMS,
        affine=("kd",),
        category="physical",
        summary="Disney principled BRDF (Burley 2012): Burley diffuse, subsurface, sheen, GGX, clear coat",
        citation="B. Burley, 'Physically based shading at Disney', SIGGRAPH 2012 course: Practical physically "
        "based shading in film and game production; disney.brdf in Disney's BRDF Explorer",
        doc="""Disney principled BRDF (Burley 2012), eleven artist parameters in [0, 1] plus the tint:

f = (1 − metallic) · [kd/π · lerp(FD, SS, subsurface) + F_H · sheen · lerp(1, tint, sheen_tint)]
    + D_s F_s G_s / (4 (N·L)(N·V)) + clearcoat/4 · D_r F_r G_r / (4 (N·L)(N·V)),

FD = Burley's diffuse factor (FD90 = 0.5 + 2 r (L·H)²), SS = 1.25 (F_ss (1/(cosθi + cosθo) − 0.5) + 0.5);
F_H = (1 − L·H)⁵; D_s = anisotropic GGX with αx = max(0.001, r²/aspect), αy = max(0.001, r²·aspect),
aspect = sqrt(1 − 0.9 anisotropic); G_s = separable Smith GGX with the same α; F_s = lerp(C_spec0, 1, F_H),
C_spec0 = lerp(0.08 specular · lerp(1, tint, specular_tint), kd, metallic); D_r = GTR1 with α from
clearcoat_gloss, G_r = Smith GGX α = 0.25, F_r = lerp(0.04, 1, F_H).

Left out: see the module docstring (transmission of the 2015 BSDF; the (0.5 + r/2)² G remap; tint is
a parameter). Claims: reciprocal. Not energy conserving (Burley: the diffuse retro-reflection, the
sheen and the clear coat add energy; measured by ``shadelab validate``).""",
        energy_conserving=False,
        reciprocal=True,
        caveats={"energy": "Burley 2012: retro-reflective diffuse (up to 2.5² at grazing), sheen and "
                 "clear coat are added on top of the specular lobe"},
        sampler=lambda o, v: ("ggx", float(np.mean(v["roughness"])) ** 2 + 1e-3,
                              float(np.mean(v["roughness"])) ** 2 + 1e-3, 0.5),
    )
)
