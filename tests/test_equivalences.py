"""Equivalences derived from fits: Phong n ↔ Blinn n′ ↔ Beckmann α against the folk rules."""

import numpy as np
import pytest

from shadelab.analysis.equivalences import default_exponents, equivalence_table, plot_equivalences, rule_alpha


@pytest.fixture(scope="module")
def rows():
    return equivalence_table([1.0, 10.0, 100.0, 1000.0])  # default lobe grid (12 × 12), two starts


def test_blinn_exponent_is_about_four_times_phong(rows):
    # measured: n′/n = 4.30 (n = 1), 4.04 (10), 3.954 (100), 3.942 (1000)
    ratios = [r["blinn_ratio"] for r in rows]
    assert all(3.9 < q < 4.35 for q in ratios), ratios
    assert ratios == sorted(ratios, reverse=True)  # the ratio drifts from above 4 to below 4 as n grows


def test_beckmann_alpha_against_walter_rule(rows):
    # measured α_fit / sqrt(2/(n+2)) = 0.871, 0.987, 0.940, 0.995 (n = 1, 10, 100, 1000): the rule
    # holds best for narrow lobes, where both distributions are Gaussian in θh; against Phong n the
    # composed rule sqrt(2/(4n+2)) holds to 14 % (0.950, 1.077, 1.111, 1.136)
    for r in rows:
        assert r["alpha_rule"] == pytest.approx(rule_alpha(r["n"]))
        assert 0.86 < r["alpha_fit"] / r["alpha_rule"] < 1.0, r
        assert 0.88 < r["alpha_phong_fit"] / r["alpha_phong_rule"] < 1.16, r
    assert rows[-1]["alpha_fit"] / rows[-1]["alpha_rule"] > 0.98  # n = 1000
    # Blinn fits Phong far better than Beckmann fits either: Beckmann's 1/(4 cosθi cosθo) and masking
    assert all(r["blinn_residual"] < r["alpha_residual"] for r in rows)


def test_table_and_plot(rows, tmp_path):
    assert len(default_exponents()) == 16
    np.testing.assert_allclose(default_exponents()[[0, -1]], [1.0, 1000.0])
    fig = plot_equivalences(rows, tmp_path / "eq.png")
    assert (tmp_path / "eq.png").stat().st_size > 1000
    a, b = fig.axes[:2]
    assert a.get_xlabel() == "Phong exponent n" and "Blinn" in a.get_ylabel()
    assert "Beckmann" in b.get_ylabel() and len(b.get_legend().get_texts()) == 4


@pytest.fixture(scope="module")
def spread_rows():
    # 3 starts on 2 grids (8² and 6²), as the report does it at a smaller size
    return equivalence_table([10.0, 300.0], starts=3, n_radial=8, n_azimuth=8, grids=[(6, 6)])


def test_spread_contains_the_value_and_is_narrow(spread_rows):
    for r in spread_rows:
        for key in ("blinn", "alpha", "alpha_phong"):
            lo, value, hi = r[f"{key}_lo"], r[f"{key}_fit"], r[f"{key}_hi"]
            assert 0.0 < lo <= value <= hi, (key, r)
            used, total = (int(v) for v in r[f"{key}_starts"].split("/"))
            assert total == 6 and 2 <= used <= total  # at least the best start of each grid counts
            # measured: the spread is ≤ 6.4 % of the value (α to Phong at n = 10, mostly the grid)
            assert (hi - lo) / value < 0.08, (key, r)
    # the first grid's fit is the reported one: the same as a fit on that grid alone
    alone = equivalence_table([10.0], starts=3, n_radial=8, n_azimuth=8)[0]
    assert alone["blinn_fit"] == spread_rows[0]["blinn_fit"]
    assert alone["alpha_fit"] == spread_rows[0]["alpha_fit"]


def test_one_start_one_grid_has_no_spread():
    r = equivalence_table([30.0], starts=1, n_radial=6, n_azimuth=6)[0]
    assert r["blinn_lo"] == r["blinn_fit"] == r["blinn_hi"] and r["blinn_starts"] == "1/1"
    assert r["alpha_lo"] == r["alpha_fit"] == r["alpha_hi"]


def test_plot_draws_the_spread(spread_rows):
    fig = plot_equivalences(spread_rows)
    a, b, ra, rb = fig.axes[:4]
    # one error-bar container per fitted curve: n′ on the left, both α fits on the right, top and bottom
    assert [len(ax.containers) for ax in (a, b, ra, rb)] == [1, 2, 1, 2]
    segs = a.containers[0].lines[2][0].get_segments()
    np.testing.assert_allclose([s[0][1] for s in segs], [r["blinn_lo"] for r in spread_rows])
    np.testing.assert_allclose([s[1][1] for s in segs], [r["blinn_hi"] for r in spread_rows])
    # the bottom row: the same spread divided by the rule 4n
    segs = ra.containers[0].lines[2][0].get_segments()
    np.testing.assert_allclose([s[1][1] for s in segs], [r["blinn_hi"] / (4 * r["n"]) for r in spread_rows])


def test_log_axes_label_the_same_ticks_as_matplotlib_in_plain_text(rows):
    # the α axis spans < 2 decades: Matplotlib labels minor ticks there (2, 3, 4, 6 × 10^k); the plain
    # labels must be on exactly those ticks, as text without mathtext
    from matplotlib.ticker import LogFormatterSciNotation

    from shadelab.analysis.logaxes import plain

    assert plain(r"$\mathdefault{10^{3}}$") == "10³" and plain(r"$\mathdefault{2\times10^{-2}}$") == "2×10⁻²"
    assert plain(r"$\mathdefault{10^{0}}$") == "10⁰" and plain("0.5") == "0.5" and plain("") == ""
    fig = plot_equivalences(rows)
    fig.canvas.draw()
    alpha = fig.axes[1].yaxis
    for ticks, reference in ((alpha.get_major_ticks(), LogFormatterSciNotation()),
                             (alpha.get_minor_ticks(), LogFormatterSciNotation(labelOnlyBase=False))):
        reference.set_axis(alpha)
        reference.set_locs([t.get_loc() for t in ticks])
        got = [t.label1.get_text() for t in ticks]
        assert got == [plain(reference(t.get_loc())) for t in ticks]
        assert not any("$" in g for g in got)
    assert sum(bool(t.label1.get_text()) for t in alpha.get_minor_ticks()) >= 4  # 2, 3, 4, 6 × 10⁻¹ at least


def test_log_axes_make_only_the_ticks_in_view_and_draw_the_same_pixels(rows):
    from matplotlib.ticker import LogLocator

    def pixels(fig):
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba()).copy()

    fig = plot_equivalences(rows)
    ours = pixels(fig)
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            if axis.get_scale() == "log":
                assert all(lo * (1 - 1e-9) <= t.get_loc() <= hi * (1 + 1e-9) for t in axis.get_minor_ticks())
                axis.set_major_locator(LogLocator())  # Matplotlib's own: a decade more at each end
                axis.set_minor_locator(LogLocator(subs="auto"))
    assert np.array_equal(pixels(fig), ours)
