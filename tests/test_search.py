"""The search for cheap forms (shadelab.analysis.search) and ``shadelab simplify``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numba import njit

from shadelab.analysis import search as S
from shadelab.analysis.opcount import count_ops
from shadelab.analysis.search import engine, families
from shadelab.analysis.search.fitting import fit_grid
from shadelab.surfaces.cli import main
from shadelab.terms import cheap
from shadelab.terms.power import SPEC_POWERS


@pytest.fixture(scope="module")
def quick():
    return S.search(seed=3, quick=True)


# --- metrics ------------------------------------------------------------------------------------


def test_metrics_of_the_exact_power_are_zero():
    m = S.power_metrics(SPEC_POWERS["pow"].fn, 100.0)
    assert m["max_err"] == 0.0 and m["rmse"] == 0.0 and m["hw_err"] == 0.0
    assert m["energy"] == pytest.approx(1.0, abs=1e-12)


def test_metrics_against_closed_forms():
    # f = x**(2n) against x**n: energy ratio (n+1)/(2n+1) exactly; half-max angle ratio
    # acos(0.5**(1/(2n)))/acos(0.5**(1/n)) (→ 1/√2 as n → ∞)
    n = 50.0
    m = S.power_metrics(lambda x, n: x ** (2 * n), n)
    assert m["energy"] == pytest.approx((n + 1) / (2 * n + 1), rel=1e-5)
    ratio = np.arccos(0.5 ** (1 / (2 * n))) / np.arccos(0.5 ** (1 / n))
    assert m["hw_err"] == pytest.approx(ratio - 1.0, abs=2e-4)
    # largest |x**(2n) − x**n| is 1/4, at x**n = 1/2
    assert m["max_err"] == pytest.approx(0.25, abs=1e-6)


def test_catalogue_table_rows():
    rows = {r["name"]: r for r in S.catalogue_table(ns=(10.0, 100.0, 1000.0), names=("schlick1994", "sg", "pow"))}
    assert set(rows) == {"schlick1994", "sg", "pow"}
    assert rows["sg"]["err_n100"] == pytest.approx(0.0027, abs=5e-5)
    assert math.isnan(rows["sg"]["err_n1"])  # n = 1 is outside the ns given
    assert rows["schlick1994"]["ops"] == 4 and rows["schlick1994"]["weight"] == 7.0
    assert rows["pow"]["max_err"] == 0.0 and rows["pow"]["weight"] == 20.0


# --- fitting and generated formulas --------------------------------------------------------------


def test_closed_form_least_squares_recovers_a_known_law():
    ns = (1.0, 2.0, 5.0, 10.0, 100.0)
    params = np.array([[0.5 + 0.25 / n - 0.125 / n**2, 2.0] for n in ns])
    consts = S.fit_closed_form(ns, params)
    np.testing.assert_allclose(consts[0], (0.5, 0.25, -0.125), atol=1e-9)
    np.testing.assert_allclose(consts[1], (2.0, 0.0, 0.0), atol=1e-9)


def test_fit_per_n_finds_lyon_optimum_direction():
    # Lyon (α = 1, β = 0) is not minimax: the fit must do better at every n
    core = cheap.POW_LINEAR_CORES[8]
    ns = (10.0, 100.0, 1000.0)
    params, errs = S.fit_per_n(core, (1.0, 0.0), ns)
    for n, e in zip(ns, errs, strict=True):
        x = fit_grid(n)
        lyon = np.max(np.abs(core(x, n, 1.0, 0.0) - x**n))
        assert e < 0.5 * lyon
    assert np.all(params[:, 0] < 1.0)  # the fitted slope is gentler than Lyon's


def test_tree_codegen_guards_divisions_and_runs_three_ways():
    # the guarded division is generated where the tree has a ÷ node, constants numbered left to right
    assert S.tree_source(("/", ("-", ("c",), ("s",)), ("+", ("s",), ("c",)))) == ("_div((c0 - s), (s + c1))", 2)
    assert S.tree_source(("sq", ("/", ("c",), ("s",)))) == ("_sq(_div(c0, s))", 1)
    assert S.tree_source(("max0", ("-", ("c",), ("s",))))[0] == "np.maximum(0.0, (c0 - s))"
    tree = ("/", ("c",), ("+", ("c",), ("sq", ("s",))))
    assert S.tree_text(tree) == "(c / (c + sq(s)))"
    core, k = S.tree_core(tree)
    assert k == 3
    fn = S.closed_form(core, ((0.5, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)), "t")
    # by hand: s = 0.5·n(1 − x), f = 1/(1 + s²)
    x, n = 0.9, 20.0
    assert float(fn(x, n)) == pytest.approx(1.0 / (1.0 + (0.5 * n * (1 - x)) ** 2), rel=1e-12)
    c = count_ops(fn, [x], [n])
    # 1 − x, (k·n)·(), s², c + s², the guard (cmp, cmp, cmp, select), the division
    assert c["div"] == 1 and c["mul"] == 2 and c["select"] == 1

    @njit(cache=False)
    def run(x, n):
        return fn(x, n)

    assert run(x, n) == pytest.approx(float(fn(x, n)), rel=1e-14)


def test_enumeration_is_deduplicated_and_uses_s():
    trees = [S.tree_text(t) for t in S.enumerate_trees(4)]
    assert len(trees) == len(set(trees))
    assert all("s" in t for t in trees)
    assert {"(c - s)", "max0((c - s))"} <= set(trees)
    # (c − s)² and (s − c)² have the same values: exactly one survives
    assert ("sq((c - s))" in trees) + ("sq((s - c))" in trees) == 1
    assert "(c / (c + s))" in {S.tree_text(t) for t in S.enumerate_trees(5)}  # Schlick's shape, 5 nodes
    # no operation on constants alone
    assert not any("(c + c)" in t or "(c * c)" in t for t in trees)


# --- the search -------------------------------------------------------------------------------------


def test_same_seed_same_front(quick):
    again = S.search(seed=3, quick=True)
    key = lambda r: [(c.name, c.weight, c.max_err, c.rmse) for c in r.front]  # noqa: E731
    assert key(again) == key(quick)
    assert [c.expr for c in again.candidates] == [c.expr for c in quick.candidates]


def test_front_is_pareto_optimal(quick):
    front = quick.front
    assert front, "empty front"
    assert all(a.weight < b.weight and a.max_err > b.max_err for a, b in zip(front, front[1:], strict=False))
    for c in quick.candidates:
        # every candidate is matched or beaten by a front member of no greater cost (errors within
        # 1e-12 are equal for the front: exact binary's rounding, 4e-14, ties with pow's 0)
        assert any(f.weight <= c.weight and f.max_err <= c.max_err + 1e-12 for f in front), c.name


def test_front_beats_published_at_their_cost(quick):
    verdicts = {r["published"]: r["verdict"] for r in quick.comparison}
    assert set(verdicts) == {k for k, v in cheap.CATALOGUE.items() if v[2]}
    for name in ("schlick1994", "lyon1993_k3", "sg", "kuijk_blake1989", "fisher_woo1994"):
        assert verdicts[name] == "dominates", name
    assert "does NOT" in S.format_comparison([{**quick.comparison[0], "verdict": "does NOT match"}])


def test_compare_published_verdicts():
    def cand(name, w, e):
        return S.Candidate(name, None, "x", "", max_err=e, weight=w)

    front = [cand("a", 5, 0.1), cand("b", 10, 0.01)]
    pub = [cand("cheap_bad", 4, 0.2), cand("p1", 6, 0.1), cand("p2", 12, 0.005), cand("p3", 10, 0.5)]
    v = {r["published"]: r["verdict"] for r in S.compare_published(front, pub)}
    assert v["cheap_bad"].startswith("does NOT match (no searched form")
    assert v["p1"] == "matches"
    assert v["p2"] == "does NOT match"
    assert v["p3"] == "dominates"


def test_budget_limits_the_candidates():
    r = S.search(seed=0, quick=True, budget=6.0)
    assert r.candidates and all(c.weight <= 6.0 for c in r.candidates)


def test_n_range_parsing():
    assert S.parse_n_range("10:500") == (10.0, 500.0)
    for bad in ("10", "a:b", "0:10", "100:10", "1:1e6"):
        with pytest.raises(S.ShadelabError):
            S.parse_n_range(bad)


def test_quick_and_full_share_the_n_grid(quick):
    # one n-range everywhere: the default is [10, 1000] and the scoring grid does not depend on the mode
    assert quick.settings["n_range"] == S.DEFAULT_N_RANGE == (10.0, 1000.0)
    assert quick.settings["score_ns"] == engine.ns_in(10.0, 1000.0, 17)
    assert quick.settings["score_ns"][0] == 10.0 and quick.settings["score_ns"][-1] == 1000.0


def test_binary_is_on_the_front_for_integer_n(quick):
    b = next(c for c in quick.front if c.name.startswith("exact:binary"))
    assert b.max_err < 1e-12  # exact up to rounding on the integer scoring grid
    # worst integer n in [10, 1000]: 991 = 0b1111011111, floor(log2) + popcount − 1 = 9 + 9 − 1 = 17 mul
    assert "n = 991" in b.expr and b.weight == 17.0 and b.counts == {"mul": 17}


@pytest.mark.parametrize(("family", "weight", "bound"), [("powpoly_m128_d2", 12.0, 1e-3),
                                                         ("powpoly_m256_d3", 15.0, 1e-4)])
def test_the_goal_forms(family, weight, bound):
    # issue 14's goal: max error ≤ 1e-3 over n ∈ [10, 1000] at weighted cost ≤ 12, ≤ 1e-4 at ≤ 16.
    # The search's own fit; the error is measured again here independently: a uniform grid of 200 001
    # angles plus 20 001 in the lobe, at 40 exponents of the range (integer and not).
    core, p0, desc = families.parametric_families()[family]
    c = engine.score(engine._family_candidate(family, core, p0, desc, engine.ns_in(10.0, 1000.0, 9)),
                     engine.ns_in(10.0, 1000.0, 17))
    assert c.weight == weight and c.max_err <= bound
    worst = 0.0
    for n in np.concatenate([np.geomspace(10.0, 1000.0, 30), [10.5, 17.3, 99.9, 250.0, 256.0, 511.7, 640.0,
                                                               777.7, 900.1, 1000.0]]):
        top = min(np.pi / 2, 8.0 / np.sqrt(n))
        theta = np.concatenate([np.linspace(0.0, np.pi / 2, 200_001), np.linspace(0.0, top, 20_001)])
        x = np.cos(theta)
        worst = max(worst, float(np.max(np.abs(c.fn(x, n) - x**n))))
    assert worst <= bound * 1.02, worst


# --- throughput and images -----------------------------------------------------------------------


def test_throughput_is_measured():
    t = S.throughput(cheap.spec_pow_schlick1994, size=4096, repeats=2)
    assert 0.0 < t < 1e4


def test_speedups_time_the_loops_compiled_ahead_and_equal_forms_alike():
    from numba.core import event

    from shadelab.analysis.search import timing

    cands = [S.Candidate("schlick1994", cheap.spec_pow_schlick1994, "published", "", weight=6.0, max_err=0.2),
             S.Candidate("exact again", SPEC_POWERS["pow"].fn, "exact", "", weight=20.0, max_err=0.0)]
    models = S.speedup_models(cands)
    S.compile_speedups(models)
    compiled = []

    class Count(event.Listener):
        def on_start(self, ev):
            compiled.append(ev.data["dispatcher"])

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", Count()):
        rows = S.speedups(cands, models=models, timing_size=2048, repeats=3)
    assert not compiled  # only timed
    assert [r["name"] for r in rows] == ["exact (pow)", "schlick1994", "exact again"]
    assert rows[1]["weight"] == 6.0 and rows[1]["max_err"] == 0.2
    for r in rows:
        assert 0.0 < r["fcos_ns_min"] <= r["fcos_ns"] <= r["fcos_ns_max"] < 1e4
        assert r["speedup_low"] <= r["speedup"] <= r["speedup_high"]
    # the exact power under a temporary name is the exact form: the same loop's speed, within the noise
    assert 0.5 < rows[2]["speedup"] < 2.0
    assert all(timing._LOOPS.get(m.formula) is not None for m in (models[0], *(m for _, _, m in models[1])))


def test_image_evidence_exact_candidate_is_identical(tmp_path):
    exact = S.Candidate("exact", SPEC_POWERS["pow"].fn, "exact", "")
    sch = S.Candidate("schlick1994", cheap.spec_pow_schlick1994, "published", "")
    rows = S.image_evidence([exact, sch], width=48, height=27, out_dir=tmp_path, timing_size=1024)
    assert [r["name"] for r in rows] == ["exact (pow)", "exact", "schlick1994"]
    assert rows[1]["flip"] == 0.0 and rows[1]["delta_e"] == 0.0
    assert rows[2]["flip"] > 0.0 and rows[2]["delta_e"] > 0.0
    assert (tmp_path / "render_exact.png").is_file() and (tmp_path / "flip_schlick1994.png").is_file()
    assert not [k for k in SPEC_POWERS if k.startswith("_search_")]  # temporary registrations are removed


def test_search_model_recovers_its_own_model():
    rows = S.search_model("blinn_normalized", candidates=("blinn_normalized",), powers=("pow", "schlick1994"),
                          samples=6)
    by = {c.name: c for c in rows}
    assert by["blinn_normalized[power=pow]"].max_err < 1e-3
    assert by["blinn_normalized[power=schlick1994]"].max_err > by["blinn_normalized[power=pow]"].max_err


def test_front_labels_overlap_no_label_and_no_labelled_marker():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.transforms import Bbox

    from shadelab.analysis.labels import LEADER, place_labels

    fig, ax = plt.subplots(figsize=(4, 3), dpi=100)
    # two forms at one point, a cluster, one at the right edge (its first places leave the frame)
    pts = [(12, 0.03), (12, 0.03), (7, 0.035), (7, 0.014), (8, 0.017), (6, 0.028), (25, 0.38)]
    ax.scatter(*zip(*pts, strict=True))
    ax.set(xlim=(3, 26), ylim=(1e-4, 1), yscale="log")
    texts = [ax.annotate(f"label_{i}", p, xytext=(4, 3), textcoords="offset points", fontsize=6.5,
                         arrowprops=LEADER) for i, p in enumerate(pts)]
    place_labels(fig, ax, texts)
    r = fig.canvas.get_renderer()
    boxes = [matplotlib.text.Text.get_window_extent(t, r) for t in texts]
    frame = ax.get_window_extent(r)
    for i, b in enumerate(boxes):
        assert frame.x0 <= b.x0 and b.x1 <= frame.x1, f"label {i} leaves the axes"
        assert not any(b.overlaps(o) for o in boxes[i + 1:]), f"label {i} overlaps another"
        for x, y in (ax.transData.transform(p) for p in pts):
            assert not b.overlaps(Bbox.from_extents(x - 2, y - 2, x + 2, y + 2)), f"label {i} hides a marker"
    plt.close(fig)


# --- the command -------------------------------------------------------------------------------------


def test_cli_simplify_quick(tmp_path, capsys):
    main(["simplify", "--quick", "--seed", "1", "-o", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert "Pareto front" in out and "published form" in out
    assert ("matches or dominates every published form" in out) or ("does NOT" in out)
    for f in ("front.txt", "front.csv", "candidates.csv", "comparison.json", "front.png", "render_exact.png"):
        assert (tmp_path / "out" / f).is_file(), f
    # full precision in the tables: the closed-form constants of every fitted front form, as repr
    text = (tmp_path / "out" / "front.txt").read_text()
    csv_text = (tmp_path / "out" / "front.csv").read_text()
    fam = next(c for c in S.search(seed=1, quick=True).front if c.source == "family")
    for row in fam.fn.consts:
        for v in row:
            assert repr(v) in text and repr(v) in csv_text
    rows = json.loads((tmp_path / "out" / "comparison.json").read_text())
    assert {r["published"] for r in rows} >= {"schlick1994", "sg"}
    # -o implies --images: the masked evidence of every front form on both scenes
    evidence = json.loads((tmp_path / "out" / "lossless.json").read_text())
    front = S.search(seed=1, quick=True).front
    assert sorted((r["form"], r["scene"]) for r in evidence) == sorted(
        (c.name, sc) for c in front for sc in ("default", "measured"))
    assert "recommended (visually lossless)" in out or "no form is visually lossless" in out


def test_cli_simplify_emits_python_that_runs(tmp_path, capsys):
    main(["simplify", "--quick", "--seed", "1", "--emit", "python", "-o", str(tmp_path / "out")])
    code = (tmp_path / "out" / "front.py").read_text()
    assert code in capsys.readouterr().out
    env = {}
    exec(code, env)  # noqa: S102 (the command's own output)
    front = S.search(seed=1, quick=True).front
    for c in front:
        if c.name == "exact:pow":
            continue
        f = env[S.function_name(c.name)]
        for n in (10.0, 100.0, 1000.0):
            for x in (0.5, 0.9, 0.99, 0.999, 1.0):
                assert f(x, n) == pytest.approx(float(c.fn(x, n)), rel=1e-12, abs=1e-15), (c.name, x, n)


@pytest.mark.parametrize(("args", "msg"), [
    (["--n-range", "5"], "--n-range must look like 10:1000"),
    (["--emit", "fortran"], "--emit must be one of c, glsl, python"),
    (["--target", "blin"], "unknown model 'blin'"),
    (["--budget", "-3"], "--budget must be a positive"),
])
def test_cli_simplify_errors(tmp_path, capsys, args, msg):
    with pytest.raises(SystemExit) as exc:
        main(["simplify", "--quick", *args, "-o", str(tmp_path / "o")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and msg in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_cli_simplify_images_names_and_emits_the_visually_lossless_form(capsys):
    from shadelab.analysis.search import lossless

    main(["simplify", "--quick", "--seed", "1", "--images", "--emit", "python"])
    out = capsys.readouterr().out
    front = S.search(seed=1, quick=True).front
    # the evidence table: one row per front form and scene (form, cost, scene, FLIP, p99, ΔE00, p99, worst)
    names = {c.name[:34]: c.name for c in front}
    table = {}
    for line in out.splitlines():
        rest = line[34:].split()
        if line[:34].rstrip() in names and len(rest) >= 7 and rest[1] in lossless.SCENES:
            table[(names[line[:34].rstrip()], rest[1])] = (float(rest[0]), float(rest[3]), float(rest[5]))
    assert set(table) == {(c.name, sc) for c in front for sc in lossless.SCENES}
    name = out.split("recommended (visually lossless): ")[1].split(", weighted cost")[0]
    passes = {c.name: all(table[(c.name, sc)][1] <= lossless.VISIBLE_FLIP and
                          table[(c.name, sc)][2] <= lossless.JND_DELTA_E for sc in lossless.SCENES) for c in front}
    assert passes[name]
    rec = next(c for c in front if c.name == name)
    assert all(not passes[c.name] for c in front if c.weight < rec.weight), "a cheaper form passes the threshold"
    # the emitted recommended form is the form itself, as a function of its own name
    code = out.split("The front as python (one function per form):\n\n")[1]
    env = {}
    exec(code, env)  # noqa: S102 (the command's own output)
    for n in (10.0, 100.0, 1000.0):
        for x in (0.5, 0.9, 0.99, 1.0):
            assert env["spec_pow_visually_lossless"](x, n) == pytest.approx(float(rec.fn(x, n)), rel=1e-12, abs=1e-15)
