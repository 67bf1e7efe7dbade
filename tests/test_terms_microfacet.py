"""Microfacet terms: normalisation of D, Smith Λ/G1 against the projected-area identity, the stated
error of Walter's rational G1, and hand-computed values.

Independent checks used here (none re-uses the code under test as its reference):
- ∫ D(h) cosθh dωh = 1 (Walter et al. 2007, eq. 4) by Gauss–Legendre quadrature;
- the "weak white furnace" identity of Smith masking, ∫ G1(v) ⟨v·h⟩ D(h) dωh = cosθv (Heitz 2014,
  eq. 18), which holds only if Λ is the exact Smith Λ of that D;
- the exact erf form of Beckmann's G1 as the reference for Walter's approximation.
"""

from __future__ import annotations

import numpy as np
import pytest

from shadelab.terms import microfacet as mf

# quadrature over the hemisphere in (θ, φ): Gauss–Legendre in θ on [0, π/2], midpoint in φ
_X, _W = np.polynomial.legendre.leggauss(400)
_TH = 0.25 * np.pi * (_X + 1.0)
_WTH = 0.25 * np.pi * _W


def _hemi_integral(fn, n_phi=96):
    """∫ fn(hx, hy, hz) dω over the upper hemisphere."""
    ph = (np.arange(n_phi) + 0.5) * 2.0 * np.pi / n_phi
    T, P = np.meshgrid(_TH, ph, indexing="ij")
    hx, hy, hz = np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)
    w = (_WTH * np.sin(_TH))[:, None] * (2.0 * np.pi / n_phi)
    return float(np.sum(w * fn(hx, hy, hz)))


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.5, 1.0])
def test_beckmann_and_ggx_d_integrate_to_one(alpha):
    for d in (mf.d_beckmann, mf.d_ggx):
        total = _hemi_integral(lambda hx, hy, hz, d=d: d(hz, alpha) * hz)
        assert total == pytest.approx(1.0, abs=1e-4), (d.__name__, alpha, total)


@pytest.mark.parametrize("ax, ay", [(0.1, 0.4), (0.5, 0.05), (0.8, 0.3)])
def test_anisotropic_d_integrate_to_one(ax, ay):
    for d in (mf.d_beckmann_aniso, mf.d_ggx_aniso):
        total = _hemi_integral(lambda hx, hy, hz, d=d: d(hx, hy, hz, ax, ay) * hz, n_phi=512)
        assert total == pytest.approx(1.0, abs=1e-4), (d.__name__, ax, ay, total)


@pytest.mark.parametrize("m", [0.05, 0.2, 0.5])
def test_torrance_sparrow_gaussian_integrates_to_one(m):
    total = _hemi_integral(lambda hx, hy, hz: mf.d_torrance_sparrow(hz, m) * hz)
    assert total == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("n", [1.0, 10.0, 100.0])
def test_blinn_phong_and_gtr1_integrate_to_one(n):
    from shadelab.terms.approx import d_blinn_phong  # the Blinn–Phong D of the whole-BRDF catalogue

    assert _hemi_integral(lambda hx, hy, hz: d_blinn_phong(hz, n) * hz) == pytest.approx(1.0, abs=1e-4)
    a = 0.3 / n**0.5
    assert _hemi_integral(lambda hx, hy, hz: mf.d_gtr1(hz, a) * hz) == pytest.approx(1.0, abs=1e-4)


def test_d_hand_values():
    # at θh = 0 both are 1/(π α²); at tan²θh = α² Beckmann is e^-1/(π α² cos⁴)
    a = 0.3
    assert mf.d_ggx(1.0, a) == pytest.approx(1.0 / (np.pi * a * a), rel=1e-14)
    assert mf.d_beckmann(1.0, a) == pytest.approx(1.0 / (np.pi * a * a), rel=1e-14)
    c = 1.0 / np.sqrt(1.0 + a * a)
    assert mf.d_beckmann(c, a) == pytest.approx(np.exp(-1.0) / (np.pi * a * a * c**4), rel=1e-13)
    # GGX at cos²θh = 1/2: α²/(π ((α² − 1)/2 + 1)²)
    assert mf.d_ggx(np.sqrt(0.5), a) == pytest.approx(a * a / (np.pi * ((a * a - 1) / 2 + 1) ** 2), rel=1e-14)
    # below the horizon and at grazing: exactly 0, finite
    for d in (mf.d_ggx, mf.d_beckmann, mf.d_torrance_sparrow):
        assert d(-0.3, a) == 0.0 and d(0.0, a) == 0.0


def _weak_furnace(lam, d, theta_v, alpha):
    """∫ G1(v) ⟨v·h⟩ D(h) dωh / cosθv, which is 1 for the exact Smith Λ of D."""
    v = np.array([np.sin(theta_v), 0.0, np.cos(theta_v)])
    g1 = 1.0 / (1.0 + lam(mf.smith_t2_iso(v[2], alpha)))
    total = _hemi_integral(lambda hx, hy, hz: g1 * np.maximum(hx * v[0] + hz * v[2], 0.0) * d(hz, alpha))
    return total / v[2]


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 60.0, 80.0])
@pytest.mark.parametrize("alpha", [0.2, 0.6])
def test_smith_lambda_is_exact_for_its_distribution(theta_deg, alpha):
    t = np.radians(theta_deg)
    assert _weak_furnace(mf.lambda_ggx, mf.d_ggx, t, alpha) == pytest.approx(1.0, abs=2e-4)
    assert _weak_furnace(mf.lambda_beckmann, mf.d_beckmann, t, alpha) == pytest.approx(1.0, abs=2e-4)
    # Walter's rational Λ is off by its approximation error only (< 0.35 %)
    assert _weak_furnace(mf.lambda_beckmann_walter, mf.d_beckmann, t, alpha) == pytest.approx(1.0, abs=3.5e-3)
    # and the wrong Λ fails the identity: the test can fail
    if theta_deg >= 60.0:
        assert abs(_weak_furnace(mf.lambda_ggx, mf.d_beckmann, t, alpha) - 1.0) > 1e-3


def test_walter_rational_g1_stated_error():
    """Max relative error of Walter's G1 against the exact erf form: 0.313 % (stated in its docstring)."""
    a = np.geomspace(1e-4, 50.0, 400_001)
    t2 = 1.0 / a**2
    exact = mf.g1_from_lambda(mf.lambda_beckmann(t2))
    approx = mf.g1_from_lambda(mf.lambda_beckmann_walter(t2))
    rel = np.abs(approx - exact) / exact
    assert 3.1e-3 < rel.max() < 3.2e-3
    assert a[np.argmax(rel)] == pytest.approx(1.336, abs=0.01)
    # switch at a = 1.6: approximation exactly 1 beyond
    assert np.all(approx[a >= 1.6] == 1.0)


def test_g1_closed_forms():
    a = 0.4
    c = np.cos(np.radians(50.0))
    tan2 = (1 - c * c) / (c * c)
    assert mf.g1_ggx(c, a) == pytest.approx(2.0 / (1.0 + np.sqrt(1.0 + a * a * tan2)), rel=1e-14)
    # Beckmann exact: Λ(a=1) = (erf(1) − 1)/2 + e^-1/(2√π) = 0.0566…; hand value from tables of erf
    lam1 = (0.8427007929497149 - 1.0) / 2.0 + np.exp(-1.0) / (2.0 * np.sqrt(np.pi))
    assert mf.lambda_beckmann(1.0) == pytest.approx(lam1, rel=1e-13)
    # normal incidence: G1 = 1; grazing: G1 → 0, finite
    for g1 in (mf.g1_ggx, mf.g1_beckmann, mf.g1_beckmann_walter):
        assert g1(1.0, a) == pytest.approx(1.0, abs=1e-15)
        assert 0.0 <= g1(0.0, a) < 1e-5
    # anisotropic t2 reduces to isotropic
    assert mf.smith_t2(0.3, 0.4, c, a, a) == pytest.approx(a * a * 0.25 / (c * c), rel=1e-14)


def test_masking_forms():
    # separable vs correlated: G_corr ≥ G_sep, equal when one Λ is 0
    ll, lv = 0.3, 0.7
    assert mf.g_smith_separable(ll, lv) == pytest.approx(1 / (1.3 * 1.7))
    assert mf.g_smith_correlated(ll, lv) == pytest.approx(1 / 2.0)
    assert mf.g_smith_correlated(0.0, lv) == mf.g_smith_separable(0.0, lv)
    # V-groove: min(1, 2(N·H)(N·V)/(V·H), 2(N·H)(N·L)/(V·H))
    assert mf.g_v_groove(0.9, 0.2, 0.8, 0.6) == pytest.approx(2 * 0.9 * 0.2 / 0.6)
    assert mf.g_v_groove(1.0, 1.0, 1.0, 1.0) == 1.0
    # Kelemen (N·L)(N·V)/(V·H)², Schlick G1 c/(c(1−k)+k)
    assert mf.g_kelemen(0.5, 0.8, 0.9) == pytest.approx(0.4 / 0.81)
    k = 0.15
    assert mf.g_schlick_ggx(0.5, 0.8, k) == pytest.approx(0.5 / (0.5 * 0.85 + k) * 0.8 / (0.8 * 0.85 + k))
    # finite at the degenerate L = −V (V·H = 0) and at grazing
    assert np.isfinite(mf.g_v_groove(0.0, 0.0, 0.0, 0.0)) and np.isfinite(mf.g_kelemen(0.0, 0.0, 0.0))
    assert np.isfinite(mf.g_schlick_ggx(0.0, 0.0, 0.0))


@pytest.mark.parametrize("alpha", [1e-3, 0.05, 0.3, 1.0, 2.0])
def test_ggx_visibility_closed_forms_equal_the_lambda_composition(alpha):
    """``gv_smith_*_ggx`` = G/(N·V) in closed form equals the Λ composition (Heitz 2014 eq. 86 and 99,
    through ``smith_t2_iso`` and ``lambda_ggx``) divided by N·V, from grazing to normal incidence."""
    c = np.concatenate([np.geomspace(1e-6, 1.0, 60), np.linspace(0.01, 0.99, 41)])
    nl, nv = np.meshgrid(c, c)
    lam_l, lam_v = mf.lambda_ggx(mf.smith_t2_iso(nl, alpha)), mf.lambda_ggx(mf.smith_t2_iso(nv, alpha))
    sep = mf.g_smith_separable(lam_l, lam_v) / nv
    cor = mf.g_smith_correlated(lam_l, lam_v) / nv
    assert np.max(np.abs(mf.gv_smith_separable_ggx(nl, nv, alpha) / sep - 1.0)) <= 1e-13
    assert np.max(np.abs(mf.gv_smith_correlated_ggx(nl, nv, alpha) / cor - 1.0)) <= 1e-13
    # normal incidence: G = 1; hand value at N·L = N·V = 0.5, α = 0.3: s = sqrt(0.25·0.91 + 0.09)
    assert mf.gv_smith_separable_ggx(1.0, 1.0, alpha) == pytest.approx(1.0, rel=1e-15)
    s = np.sqrt(0.25 * 0.91 + 0.09)
    assert mf.gv_smith_separable_ggx(0.5, 0.5, 0.3) == pytest.approx(4 * 0.5 / (0.5 + s) ** 2, rel=1e-15)
    assert mf.gv_smith_correlated_ggx(0.5, 0.5, 0.3) == pytest.approx(2 * 0.5 / (2 * s * 0.5), rel=1e-15)
    # finite where a model gates the value off
    assert np.all(np.isfinite(mf.gv_smith_separable_ggx(np.array([-1.0, 0.0]), np.array([0.5, 0.0]), alpha)))
    assert np.all(np.isfinite(mf.gv_smith_correlated_ggx(np.array([-1.0, 0.0]), np.array([0.5, 0.0]), alpha)))


@pytest.mark.parametrize("alpha", [1e-3, 0.05, 0.3, 1.0, 2.0])
def test_beckmann_walter_masking_fractions_equal_the_lambda_composition(alpha):
    """``gv_smith_*_beckmann_walter`` (G/(N·V) as one fraction of Walter et al.'s rational G1) equals the
    Λ composition through ``smith_t2_iso`` and ``lambda_beckmann_walter`` divided by N·V, on both sides
    of the switch at a = 1.6, from grazing to normal incidence."""
    c = np.concatenate([np.geomspace(1e-5, 1.0, 60), np.linspace(0.01, 0.99, 41)])
    nl, nv = np.meshgrid(c, c)
    lam_l = mf.lambda_beckmann_walter(mf.smith_t2_iso(nl, alpha))
    lam_v = mf.lambda_beckmann_walter(mf.smith_t2_iso(nv, alpha))
    sep = mf.g_smith_separable(lam_l, lam_v) / nv
    cor = mf.g_smith_correlated(lam_l, lam_v) / nv
    assert np.max(np.abs(mf.gv_smith_separable_beckmann_walter(nl, nv, alpha) / sep - 1.0)) <= 1e-13
    assert np.max(np.abs(mf.gv_smith_correlated_beckmann_walter(nl, nv, alpha) / cor - 1.0)) <= 1e-13
    # hand value: c = 0.5, α = 0.3: a = 0.5/(0.3·sqrt(0.75)) = 1.9245 ≥ 1.6, so G1 = 1; c = 0.2: a = 0.6804
    a = 0.2 / (0.3 * np.sqrt(0.96))
    g1 = (3.535 * a + 2.181 * a * a) / (1 + 2.276 * a + 2.577 * a * a)
    assert mf.gv_smith_separable_beckmann_walter(0.5, 0.5, 0.3) == pytest.approx(1 / 0.5, rel=1e-15)
    assert mf.gv_smith_separable_beckmann_walter(0.2, 0.5, 0.3) == pytest.approx(g1 / 0.5, rel=1e-14)
    assert mf.gv_smith_correlated_beckmann_walter(0.2, 0.5, 0.3) == pytest.approx(g1 / 0.5, rel=1e-14)
