"""The compiled kernels against the NumPy reference, for every registered model.

Reference values: :func:`shadelab.illumination.shading.shade_numpy`, ``Model.fcos`` and ``Model.f``
(the same formula functions evaluated by NumPy in float64) — an independent evaluation path: NumPy
ufuncs on whole arrays versus LLVM-compiled scalar code with FMA contraction and vector ``pow``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

import shadelab
from shadelab.errors import ShadelabError
from shadelab.illumination.lights import light_arrays
from shadelab.illumination.shading import shade, shade_numpy
from shadelab.kernels import TILE, TILE_F32, eval_f, eval_fcos, kernels_for, shade_points
from shadelab.kernels._f32 import float32_variant
from shadelab.models.registry import REGISTRY, get_model
from shadelab.terms.power import SPEC_POWERS

MODELS = list(REGISTRY)


def _coloured(name: str):
    """The model with its colour parameters set to distinct values per channel (non-grey path)."""
    family = REGISTRY[name]
    kwargs = {}
    for p in family.params:
        if p.color:
            lo, hi = p.low, min(p.high, p.low + 1.0) if np.isfinite(p.high) else p.low + 1.0
            kwargs[p.name] = tuple(lo + (hi - lo) * f for f in (0.35, 0.5, 0.65))
    return get_model(name, **kwargs)


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(7)
    n = 2 * max(TILE, TILE_F32) + 37  # several tiles of either precision and a partial one
    P = rng.normal(size=(n, 3))
    N = rng.normal(size=(n, 3))  # not unit length: normalised by both paths
    lights = [
        shadelab.PointLight((0.5, 4.0, 3.0), (1.0, 0.9, 0.8)),
        shadelab.DirectionalLight((0.2, 1.0, 0.6), 0.4),
        shadelab.PointLight((-3.0, 1.0, 2.0), 2.0, falloff=True),
    ]
    vis = (rng.random((n, len(lights))) > 0.3).astype(float)
    return dict(P=P, N=N, eye=np.array([0.3, 0.5, 6.0]), lights=lights, vis=vis)


def _rel(a, ref) -> float:
    """Max |a − ref| relative to max |ref| (the scale of the image)."""
    scale = max(float(np.abs(ref).max()), 1e-300)
    return float(np.abs(np.asarray(a, dtype=float) - ref).max()) / scale


@pytest.mark.parametrize("name", MODELS)
def test_shade_kernel_equals_numpy_float64(name, scene):
    m = _coloured(name)
    args = (m, scene["P"], scene["N"], scene["eye"], scene["lights"])
    ref = shade_numpy(*args, ambient=0.3, ka=(0.1, 0.2, 0.3), visibility=scene["vis"])
    out = shade(*args, ambient=0.3, ka=(0.1, 0.2, 0.3), visibility=scene["vis"], backend="kernel")
    assert out.dtype == np.float64 and out.shape == ref.shape
    assert np.all(np.isfinite(out))
    assert np.abs(ref).max() > 0  # the scene lights every model
    assert _rel(out, ref) <= 1e-12


@pytest.mark.parametrize("light", [0, 1, 2], ids=["point", "directional", "point-falloff"])
@pytest.mark.parametrize("name", ["blinn", "ggx"])
def test_one_light_and_paired_kernels_equal_numpy(name, light, scene):
    """float32 has two light passes: ``pass1_f32`` (one light per pass over a tile, for one light) and
    ``pass2_f32`` (two per pass, an odd last light beside itself at intensity 0); float64 shades one
    light per pass. Each against the NumPy reference, with shadows, for each kind of light; and the
    same light twice, the second at intensity 0, gives the one-light image."""
    m = _coloured(name)
    lights = [scene["lights"][light]]
    vis = scene["vis"][:, light:light + 1]
    args = (m, scene["P"], scene["N"], scene["eye"], lights)
    ref = shade_numpy(*args, ambient=0.3, visibility=vis)
    assert np.abs(ref).max() > 0
    assert _rel(shade(*args, ambient=0.3, visibility=vis, backend="kernel"), ref) <= 1e-12
    la = light_arrays(lights)
    two = (np.concatenate([la[0], la[0]]), np.concatenate([la[1], la[1]]), np.concatenate([la[2], 0 * la[2]]))
    kw = dict(eye=scene["eye"], ambient_term=(0.3, 0.2, 0.1))
    # float32: the one- and two-light passes are compiled apart, so LLVM may round a few operations
    # differently in each (measured: GGX 2.5e-6 apart, each within 3.4e-6 of float64)
    f64 = shade_points(m, scene["P"], scene["N"], lights=la, visibility=vis, **kw)
    for dtype, tol in ((np.float64, 1e-15), (np.float32, 1e-5)):
        single = shade_points(m, scene["P"], scene["N"], lights=la, visibility=vis, dtype=dtype, **kw)
        paired = shade_points(m, scene["P"], scene["N"], lights=two, visibility=np.repeat(vis, 2, axis=1),
                              dtype=dtype, **kw)
        assert single.dtype == paired.dtype == dtype
        assert _rel(paired, single) <= tol
        assert max(_rel(single, f64), _rel(paired, f64)) <= tol
    ref32 = shade_numpy(*args, ambient=0.3, visibility=vis)
    assert _rel(shade(*args, ambient=0.3, visibility=vis, backend="kernel", dtype=np.float32), ref32) <= 1e-4


@pytest.mark.parametrize("name", MODELS)
def test_eval_kernels_equal_model_float64(name, scene):
    m = _coloured(name)
    rng = np.random.default_rng(3)
    n = 1000
    N = rng.normal(size=(n, 3))
    L = rng.normal(size=(n, 3))
    V = rng.normal(size=(n, 3))
    # degenerate rows: zero vectors, L = −V, grazing
    L[0] = 0.0
    V[1] = -L[1]
    N[2] = (0.0, 0.0, 1.0)
    L[2] = (1.0, 0.0, 1e-9)
    fc = eval_fcos(m, N, L, V)
    f = eval_f(m, N, L, V)
    ref_fc = m.fcos(N, L, V)
    ref_f = m.f(N, L, V)
    assert np.all(np.isfinite(fc)) and np.all(np.isfinite(f))
    assert _rel(fc, ref_fc) <= 1e-12
    assert _rel(f, ref_f) <= 1e-12


@pytest.mark.parametrize("name", ["blinn", "phong_normalized", "ggx", "disney"])
def test_shade_kernel_float32_within_1e4(name, scene):
    m = _coloured(name)
    args = (m, scene["P"], scene["N"], scene["eye"], scene["lights"])
    ref = shade_numpy(*args, ambient=0.3, visibility=scene["vis"])
    out = shade(*args, ambient=0.3, visibility=scene["vis"], backend="kernel", dtype=np.float32)
    assert out.dtype == np.float32
    assert _rel(out, ref) <= 1e-4
    assert _rel(out, ref) > 0  # it really ran in float32


def test_view_directions_and_broadcasting(scene):
    """Orthographic view directions and a single broadcast normal, as the renderer passes them."""
    m = get_model("blinn", kd=(0.5, 0.4, 0.3), n=40.0)
    P = scene["P"][:TILE * 20]
    V = np.broadcast_to([0.1, 0.2, 1.0], P.shape)
    N = np.array([0.0, 0.3, 1.0])
    ref = shade_numpy(m, P, N, None, scene["lights"], 0.2, view=V)
    out = shade(m, P, N, None, scene["lights"], 0.2, view=V)  # auto: above AUTO_MIN_POINTS
    assert _rel(out, ref) <= 1e-12


def test_thread_count_does_not_change_bits(scene):
    m = _coloured("ggx")
    rng = np.random.default_rng(11)
    P = rng.normal(size=(5 * TILE + 3, 3))
    N = rng.normal(size=P.shape)
    V = rng.normal(size=P.shape)
    la = light_arrays(scene["lights"])
    before = numba.get_num_threads()
    try:
        results = []
        for t in (1, 2):
            numba.set_num_threads(min(t, numba.config.NUMBA_NUM_THREADS))
            results.append(shade_points(m, P, N, eye=scene["eye"], lights=la, ambient_term=(0.1, 0.1, 0.1)))
            results.append(eval_fcos(m, N, P, V))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(results[0], results[2])
    assert np.array_equal(results[1], results[3])


def test_evaluation_on_numba_threads_equals_the_pool_bit_for_bit(monkeypatch):
    """Large evaluations run on Numba's threading layer (``prange`` over whole chunks, from
    ``PAR_MIN_CHUNKS`` chunks on), smaller ones on the pool: the same bits either way and with one
    thread, float32 component arrays and float64 rows alike."""
    import shadelab.kernels as kernels

    m = _coloured("ggx")
    n = kernels.PAR_MIN_CHUNKS * kernels.CHUNK + 77
    L, V = _pairs(n, 9)
    N = np.array([0.1, 0.2, 1.0])
    before = numba.get_num_threads()
    for dt, layout in ((np.float32, np.asfortranarray), (np.float64, np.ascontiguousarray)):
        Lk, Vk = layout(L.astype(dt)), layout(V.astype(dt))
        spans = []
        real = kernels._run
        monkeypatch.setattr(kernels, "_run", lambda fn, k, *a, spans=spans, real=real: (spans.append(k),
                                                                                        real(fn, k, *a)))
        on_threads = eval_fcos(m, N.astype(dt), Lk, Vk, dtype=dt)
        assert spans == [] and numba.threading_layer() in ("omp", "tbb", "workqueue")  # not the pool
        monkeypatch.setattr(kernels, "PAR_MIN_CHUNKS", 10**9)
        pool = eval_fcos(m, N.astype(dt), Lk, Vk, dtype=dt)
        try:
            numba.set_num_threads(1)
            one = eval_fcos(m, N.astype(dt), Lk, Vk, dtype=dt)
        finally:
            numba.set_num_threads(before)
        monkeypatch.undo()
        assert spans and np.array_equal(on_threads, pool) and np.array_equal(on_threads, one)


@pytest.mark.parametrize("dt", [np.float32, np.float64])
def test_evaluation_bits_do_not_depend_on_alignment_range_or_streaming_stores(monkeypatch, dt):
    """Every pair goes through the kernels' one block loop (:mod:`shadelab.kernels._stream`): a result
    written at any alignment, a slice of the pairs, and a result written with streaming stores
    (forced by ``STREAM_MIN_BYTES = 0``) have the bits of the whole plain evaluation — for rows and
    component arrays, one and three channels, one normal and a normal a pair; nothing outside the
    result is written."""
    import shadelab.kernels as kernels

    grey = get_model("ggx", kd=0.2, ks=0.9, alpha=0.35)
    n = 3 * 37 + 5
    L, V = _pairs(n, 21)
    Ns = np.random.default_rng(5).normal(size=(n, 3)) * (0.1, 0.1, 1.0) + (0.0, 0.0, 2.0)
    for soa in (False, True):
        lay = np.asfortranarray if soa else np.ascontiguousarray
        for N in (np.array([0.1, 0.2, 1.0]), Ns):
            Nk, Lk, Vk = lay(N.astype(dt)) if N.ndim == 2 else N.astype(dt), lay(L.astype(dt)), lay(V.astype(dt))
            for channels in (1, 3):
                monkeypatch.setattr(kernels, "STREAM_MIN_BYTES", 1 << 62)
                ref = eval_fcos(grey, Nk, Lk, Vk, dtype=dt, channels=channels)
                for a, b in ((0, n), (1, n - 2), (7, 40), (3, 4)):
                    part = eval_fcos(grey, lay(Nk[a:b]) if N.ndim == 2 else Nk, lay(Lk[a:b]), lay(Vk[a:b]),
                                     dtype=dt, channels=channels)
                    assert np.array_equal(part, ref[a:b]), (soa, N.ndim, channels, a, b)
                monkeypatch.setattr(kernels, "STREAM_MIN_BYTES", 0)
                per = channels
                for off in range(0, 64 // np.dtype(dt).itemsize, 3):
                    raw = np.full(n * per + 80, -7.0, dtype=dt)
                    flat = raw[off:off + n * per]
                    out = flat if channels == 1 else (flat.reshape(3, n).T if soa else flat.reshape(n, 3))
                    got = eval_fcos(grey, Nk, Lk, Vk, dtype=dt, channels=channels, out=out)
                    assert got is out and np.array_equal(out, ref), (soa, N.ndim, channels, off)
                    assert np.all(raw[:off] == -7.0) and np.all(raw[off + n * per:] == -7.0)


def test_no_pairs_give_an_empty_result():
    """Zero direction pairs: an empty result of the reference's shape (it raised an IndexError)."""
    m = get_model("ggx")
    z = np.zeros((0, 3))
    for f in (eval_fcos, eval_f):
        for dt in (np.float32, np.float64):
            assert f(m, z, z, z, dtype=dt).shape == m.fcos(z, z, z).shape == (0, 3)
            assert f(m, np.array([0.0, 0.0, 1.0]), z, z, dtype=dt, channels=1).shape == (0,)
            out = np.empty((0, 3), dtype=dt)
            assert f(m, z, z, z, dtype=dt, out=out) is out


def test_a_child_forked_after_numba_threads_evaluates_on_the_pool():
    """GNU OpenMP does not survive a fork: a child forked from a process whose Numba threads had run
    takes the pool (and a pool of its own), with the same result, instead of being ended."""
    code = textwrap.dedent("""
        import os, sys
        import numpy as np
        import shadelab
        import shadelab.kernels as kernels
        from shadelab.kernels import eval_fcos
        rng = np.random.default_rng(0)
        n = kernels.PAR_MIN_CHUNKS * kernels.CHUNK
        L = rng.normal(size=(n, 3)); V = rng.normal(size=(n, 3))
        m = shadelab.get_model("blinn", n=30.0)
        ref = eval_fcos(m, np.array([0.0, 0.0, 1.0]), L, V)  # on Numba's threads
        small = eval_fcos(m, np.array([0.0, 0.0, 1.0]), L[:20000], V[:20000])  # on the pool: it has threads now
        pid = os.fork()
        if pid == 0:
            ok = kernels._forked_after_threads and np.array_equal(
                eval_fcos(m, np.array([0.0, 0.0, 1.0]), L, V), ref) and np.array_equal(
                eval_fcos(m, np.array([0.0, 0.0, 1.0]), L[:20000], V[:20000]), small)
            os._exit(0 if ok else 3)
        status = os.waitpid(pid, 0)[1]
        sys.exit(os.waitstatus_to_exitcode(status))
    """)
    if not hasattr(os, "fork"):
        pytest.skip("no fork on this platform")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]


def test_render_takes_the_kernel_path(monkeypatch):
    import shadelab.kernels as kernels

    calls = []
    real = kernels.shade_points

    def spy(*args, **kwargs):
        calls.append(np.asarray(args[1]).shape[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(kernels, "shade_points", spy)
    scene = shadelab.default_scene()
    fast = shadelab.render(scene, width=160, height=64, shadows=False)
    assert calls and sum(calls) > 0.2 * 160 * 64  # the objects' pixels went through the kernel
    reference = shadelab.render(scene, width=160, height=64, shadows=False, backend="numpy")
    assert np.abs(fast - reference).max() <= 1e-6 * max(1.0, float(np.abs(reference).max()))


def test_bad_backend_and_dtype(scene):
    m = get_model("blinn")
    with pytest.raises(ShadelabError, match="backend"):
        shade(m, scene["P"], scene["N"], scene["eye"], scene["lights"], backend="gpu")
    with pytest.raises(ShadelabError, match="dtype"):
        shade(m, scene["P"], scene["N"], scene["eye"], scene["lights"], dtype=np.int32)


def test_grey_parameters_are_part_of_the_key():
    grey = get_model("blinn", kd=0.5)
    colour = get_model("blinn", kd=(0.5, 0.4, 0.3))
    assert kernels_for(grey) is not kernels_for(colour)
    assert kernels_for(grey) is kernels_for(get_model("blinn", kd=0.7))  # values are inputs, not keys


def test_second_process_loads_compiled_code(tmp_path):
    """cache=True works for the generated modules: a new process finds the machine code on disk."""
    code = textwrap.dedent(
        """
        import numpy as np, shadelab
        from shadelab.kernels import eval_fcos, kernels_for
        m = shadelab.get_model("lambert")
        eval_fcos(m, np.ones((4, 3)), np.ones((4, 3)), np.ones((4, 3)))
        eval_fcos(m, np.ones((4, 3)), np.ones((4, 3)), np.ones((4, 3)), dtype=np.float32)
        st = [kernels_for(m).eval_fcos.stats, kernels_for(m).eval_fcos_f32.stats]
        print(sum(sum(s.cache_hits.values()) for s in st), sum(sum(s.cache_misses.values()) for s in st),
              kernels_for(m).__name__)
        """
    )
    env = dict(os.environ, SHADELAB_KERNEL_CACHE=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            for _ in range(2)]
    first, second = (r.stdout.split() for r in runs)
    if first[2] != second[2]:
        pytest.skip("the formula sources changed between the two runs (new kernel module)")
    assert first[:2] == ["0", "2"]  # the first process compiles (float64 and float32 kernels)
    assert second[:2] == ["2", "0"]  # the second one loads the machine code
    assert list(tmp_path.glob("shadelab_kernel_lambert_*.py"))


def test_vector_pow_matches_numpy():
    """vecmath.power in a vectorisable loop equals np.power (libmvec: ≤ 4 ulp, glibc's stated bound),
    except results below 2**-500 (float32: 2**-100), which it returns as 0."""
    from shadelab.vecmath import power

    @numba.njit
    def powers(x, n, out):
        for i in range(x.shape[0]):
            out[i] = power(x[i], n)

    x = np.linspace(0.0, 1.0, 1001)
    for dt, tol, flush in ((np.float64, 1e-15, 2.0**-500), (np.float32, 1e-6, 2.0**-100)):
        xs = x.astype(dt)
        out = np.empty_like(xs)
        powers(xs, dt(37.5), out)
        ref = np.power(xs.astype(np.float64), 37.5)
        assert out.dtype == dt
        assert np.all(np.abs(out - ref) <= tol * ref + flush)
        assert np.all(out[ref < 0.5 * flush] == 0.0) and np.all(out[ref > 2 * flush] > 0.0)
        assert out[0] == 0.0 and out[-1] == 1.0



@pytest.mark.parametrize("name, ref_fn, lo64, lo32, hi32", [("exp", np.exp, -700.0, -80.0, 88.7229),
                                                             ("exp2", np.exp2, -1000.0, -115.0, 128.0)])
def test_vector_exp_matches_numpy_and_vectorises(name, ref_fn, lo64, lo32, hi32):
    """vecmath.exp/exp2 in a loop equal np.exp/np.exp2 except below their flush thresholds, where they
    return 0: float64 through libmvec's vector version (≤ 4 ulp; its name in the code), float32 inline
    (no call; ≤ 2 ulp where 2**k is within float32's exponents, ≤ 1e-6 up to overflow, then inf)."""
    from shadelab import vecmath

    fn = getattr(vecmath, name)

    @numba.njit
    def run(x, out):
        for i in range(x.shape[0]):
            out[i] = fn(x[i])

    x = np.linspace(-1100.0, 5.0, 4001)
    xs = x.astype(np.float64)
    out = np.empty_like(xs)
    run(xs, out)
    ref = ref_fn(xs)
    keep = xs >= lo64
    assert np.all(np.abs(out[keep] - ref[keep]) <= 1e-15 * ref[keep]) and np.all(out[~keep] == 0.0)
    asm = run.inspect_asm(run.signatures[0])
    if vecmath.LIBMVEC is not None and vecmath._VARIANTS[f"shadelab_{name}"]:
        # a call (or an address load for one) of a vector variant, not the keep-alive table entry
        assert re.search(rf"^\s*(call\w*|movabsq)\s.*_ZGV\w*_{name}\b", asm, re.M)

    xs = np.concatenate([np.linspace(-130.0, 130.0, 2_000_001), np.arange(-130.0, 130.0)]).astype(np.float32)
    out = np.empty_like(xs)
    run(xs, out)
    ref = ref_fn(xs.astype(np.float64))
    assert out.dtype == np.float32
    inner = (xs >= lo32) & (xs <= (88.0 if name == "exp" else 127.0))
    assert np.all(np.abs(out[inner] - ref[inner]) <= 2 * 2.0**-24 * ref[inner])
    upper = (xs >= lo32) & (xs < hi32) & (ref < np.finfo(np.float32).max)
    assert np.all(np.abs(out[upper] - ref[upper]) <= 1e-6 * ref[upper])
    assert np.all(out[xs < lo32] == 0.0) and np.all(np.isinf(out[xs > hi32]))
    asm = run.inspect_asm(run.signatures[1])
    assert not re.search(rf"_ZGV\w*_{name}f\b|\b{name}f\b", asm)  # inline: no libm or libmvec call
    # NaN propagates as in NumPy (the flush selects 0 only below the threshold)
    nan = np.array([np.nan, -np.inf, np.inf])
    for dt in (np.float64, np.float32):
        out = np.empty(3, dtype=dt)
        run(nan.astype(dt), out)
        assert np.isnan(out[0]) and out[1] == 0.0 and out[2] == np.inf


def test_compiled_maximum_minimum_equal_numpy_and_are_one_instruction_with_a_constant():
    """vecmath.maximum/minimum compiled equal np.maximum/np.minimum on every pair of special and ordinary
    values but the sign of a zero tie (NaN propagates from either side); with a constant operand the
    vectorised float32 loop is vmaxps/vminps with no NaN test (x86-64 with AVX-512 or AVX), and the
    float32 variant of a formula calls them for its np.maximum."""
    from shadelab import vecmath

    @numba.njit
    def run(x, y, hi, lo):
        for i in range(x.shape[0]):
            hi[i] = vecmath.maximum(x[i], y[i])
            lo[i] = vecmath.minimum(x[i], y[i])

    vals = np.array([np.nan, -np.inf, -1.5, -0.0, 0.0, 1e-30, 2.0, np.inf])
    x, y = (a.ravel() for a in np.meshgrid(vals, vals))
    for dt in (np.float64, np.float32):
        xs, ys = x.astype(dt), y.astype(dt)
        hi, lo = np.empty_like(xs), np.empty_like(xs)
        run(xs, ys, hi, lo)
        for got, ref in ((hi, np.maximum(xs, ys)), (lo, np.minimum(xs, ys))):
            assert got.dtype == dt and np.array_equal(got, ref, equal_nan=True)

    @numba.njit(fastmath={"contract", "afn", "arcp"})
    def floor(x, out):
        for i in range(x.shape[0]):
            out[i] = vecmath.maximum(x[i], np.float32(1e-12)) + vecmath.minimum(x[i], np.float32(2.0))

    xs = np.array([np.nan, -1.0, 0.5, 3.0] * 64, dtype=np.float32)
    out = np.empty_like(xs)
    floor(xs, out)
    assert np.array_equal(out, np.maximum(xs, np.float32(1e-12)) + np.minimum(xs, np.float32(2.0)), equal_nan=True)
    asm = floor.inspect_asm(floor.signatures[0])
    if "ymm" in asm or "zmm" in asm:  # a vector loop (an AVX target)
        assert re.search(r"\bvmaxps\b", asm) and re.search(r"\bvminps\b", asm)
        assert not re.search(r"\bvcmpunordps\b", asm)
    from shadelab.terms.microfacet import d_beckmann

    assert float32_variant(d_beckmann).__globals__["np"].maximum is vecmath.maximum
    assert d_beckmann.__globals__["np"] is np  # the float64 formula is numpy's own


# --- float32 variants and unit-direction evaluation ------------------------------------------------

_DOUBLE_ARITH = re.compile(r"= f(?:add|sub|mul|div|neg)(?: [a-z]+)* (?:<\d+ x )?double")


def _pairs(n, seed):
    """Unit directions above the horizon of N = +z (and a few grazing ones)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(2, n, 3))
    d[..., 2] = np.abs(d[..., 2]) + 0.05
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return d[0], d[1]


@pytest.mark.parametrize("name", MODELS)
def test_float32_variant_is_float32_throughout(name):
    """The derived float32 formula has no float64 arithmetic (LLVM IR) and matches float64 to 2e-5."""
    m = _coloured(name)
    f32 = numba.njit(float32_variant(m.formula))
    f64 = numba.njit(m.formula)
    L, V = _pairs(40, 5)
    N = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    p64 = tuple(float(x) for x in m.param_matrix(np.float64)[0])
    p32 = tuple(np.float32(x) for x in p64)
    r32, r64 = [], []
    for lv, vv in zip(L, V, strict=True):
        a = (*N, *lv, *vv)
        r32.append(f32(*(np.float32(x) for x in a), p32))
        r64.append(f64(*a, p64))
    ir = "".join(f32.inspect_llvm().values())
    assert f32.nopython_signatures[0].return_type == numba.float32
    assert not _DOUBLE_ARITH.findall(ir), _DOUBLE_ARITH.findall(ir)[:3]
    r32, r64 = np.array(r32, dtype=np.float64), np.array(r64)
    # the inputs are rounded to float32 first: the error below is the formula's float32 arithmetic
    # plus the conditioning of the model (exponents amplify a relative input error ε to n·ε)
    assert _rel(r32, r64) <= 2e-5
    assert _rel(r32, r64) > 0


def test_float32_variant_keeps_the_original_and_rejects_lost_guards():
    from shadelab.geometry import normalize3

    v = float32_variant(normalize3)
    assert v is float32_variant(normalize3)  # memoised
    assert any(type(c) is np.float32 and c == np.float32(1e-30) for c in v.__code__.co_consts)
    # the original is untouched (same constants, same globals)
    assert 1e-30 in normalize3.__code__.co_consts
    assert not any(isinstance(c, np.float32) for c in normalize3.__code__.co_consts)
    assert normalize3.__globals__["np"] is np and v.__globals__["np"] is not np

    def guarded(x):
        return x / np.maximum(x, 1e-300)  # 1e-300 is 0 in float32: the guard would be lost

    guarded.__module__ = "shadelab.test_only"
    with pytest.raises(ValueError, match="1e-300"):
        float32_variant(guarded)

    floor = 1e-300

    def guarded_global(x):  # the lost guard is a closure value this time: still refused, every time
        return x / np.maximum(x, floor)

    guarded_global.__module__ = "shadelab.test_only"
    for _ in range(2):
        with pytest.raises(ValueError, match="1e-300"):
            float32_variant(guarded_global)

    def countdown(x, k):  # refers to itself: the variant must terminate and call its own variant
        return x if k <= 0 else 0.5 * countdown(x, k - 1)

    countdown.__module__ = "shadelab.test_only"
    v = float32_variant(countdown)
    assert v.__closure__[0].cell_contents is v
    assert v(np.float32(8.0), 2) == 2.0 and type(v(np.float32(8.0), 2)) is np.float32


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-12), (np.float32, 1e-4)])
def test_assume_unit_equals_normalising_path(dtype, tol):
    m = _coloured("ggx")
    L, V = _pairs(700, 9)
    N1 = np.array([0.0, 0.0, 1.0])
    Nk = np.broadcast_to(N1, L.shape)
    rng = np.random.default_rng(2)
    Nv = N1 + 0.1 * rng.normal(size=L.shape)
    Nv /= np.linalg.norm(Nv, axis=-1, keepdims=True)
    # one broadcast normal, and one normal per pair (float32: the broadcast normal only, the evaluation
    # kernels are compiled one per variant)
    for N in (Nk, Nv) if dtype == np.float64 else (Nk,):
        ref = m.fcos(N, L, V)
        a = eval_fcos(m, N, L, V, dtype=dtype)
        b = eval_fcos(m, N, L, V, dtype=dtype, assume_unit=True)
        assert a.dtype == b.dtype == dtype
        assert _rel(a, ref) <= tol and _rel(b, ref) <= tol
        fb = eval_f(m, N, L, V, dtype=dtype, assume_unit=True)
        assert _rel(fb, m.f(N, L, V)) <= tol
    # non-unit input with assume_unit is the caller's error: the result is then not the model's
    assert _rel(eval_fcos(m, Nk, 2.0 * L, V, assume_unit=True), m.fcos(Nk, L, V)) > 0.1


def test_column_major_directions_are_read_as_they_lie():
    """Directions in column-major (n, 3) arrays (component arrays, as an SoA renderer keeps them) go
    to kernels that read them without deinterleaving; the values are the row-major ones and the
    result is column-major too. A row-major N with column-major L, V takes the row-major path.
    (float64 over the variants; float32 in the benchmark's case: one normal, unit directions.)"""
    m = _coloured("ggx")
    L, V = _pairs(700, 9)
    rng = np.random.default_rng(4)
    Nv = np.array([0.0, 0.0, 1.0]) + 0.1 * rng.normal(size=L.shape)
    Lf, Vf, Nf = (np.asfortranarray(a) for a in (L, V, Nv))
    N1 = np.array([0.0, 0.0, 1.0])
    cases = [(N1, N1, True, np.float64), (Nv, Nf, False, np.float64), (N1, N1, True, np.float32)]
    for N, Nf_, unit, dtype in cases:
        ref = eval_fcos(m, N, L, V, dtype=dtype, assume_unit=unit)
        got = eval_fcos(m, Nf_, Lf, Vf, dtype=dtype, assume_unit=unit)
        assert got.flags.f_contiguous and not got.flags.c_contiguous and got.dtype == dtype
        # float64: the same arithmetic, other loads. float32: the reciprocal square roots are hardware
        # estimates refined once (arcp), and LLVM may pick another estimate instruction for the other
        # loop (its vector width, its scalar remainder): a few float32 ulp apart (AVX-512: 1e-8)
        assert _rel(got, ref) <= (1e-14 if dtype == np.float64 else 2.0**-21)
    f = eval_f(m, Nf, Lf, Vf)
    assert f.flags.f_contiguous and _rel(f, m.f(Nv, L, V)) <= 1e-12
    mixed = eval_fcos(m, Nv, Lf, Vf)
    assert mixed.flags.c_contiguous and _rel(mixed, eval_fcos(m, Nv, L, V)) <= 1e-15
    assert _rel(eval_fcos(m, N1, Lf, Vf, assume_unit=True), m.fcos(N1, L, V)) <= 1e-12


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
def test_isotropic_smith_equals_tangent_frame_form(name):
    """The isotropic Smith Λ from cosines equals the tangent-frame form on unit vectors."""
    from shadelab.terms.microfacet import smith_t2, smith_t2_iso

    L, _ = _pairs(500, 4)
    alpha = 0.37
    t2_frame = smith_t2(L[:, 0], L[:, 1], L[:, 2], alpha, alpha)
    t2_iso = smith_t2_iso(L[:, 2], alpha)
    assert np.allclose(t2_iso, t2_frame, rtol=1e-12, atol=0)
    m = get_model(name, alpha=alpha, masking="smith_correlated")
    ma = get_model(name, alpha_x=alpha, alpha_y=alpha, anisotropy="anisotropic", masking="smith_correlated")
    N = np.array([0.3, -0.1, 0.9])
    Lw, Vw = _pairs(500, 6)
    assert _rel(m.fcos(N, Lw, Vw), ma.fcos(N, Lw, Vw)) <= 1e-12  # anisotropic path, αx = αy


@pytest.mark.parametrize("power", list(SPEC_POWERS))
def test_float32_variant_of_every_power(power):
    """Every registered way of computing xⁿ (exact and cheap) has a float32 variant that compiles and
    agrees with its float64 form (absolute error, xⁿ ∈ [0, 1]; n = 1000 amplifies the input rounding)."""
    fn = SPEC_POWERS[power].fn
    f32 = numba.njit(float32_variant(fn))
    for n in (1.0, 10.0, 100.0, 1000.0):
        # the whole range and, densely, the lobe (1 − x ≲ 8/n), where float32 arithmetic errs most
        xs = np.concatenate([np.linspace(0.0, 1.0, 101), 1.0 - np.linspace(0.0, min(8.0 / n, 1.0), 400)])
        got = np.array([f32(np.float32(x), np.float32(n)) for x in xs])
        ref = np.array([fn(float(np.float32(x)), n) for x in xs])  # the same float32-rounded inputs
        assert np.all(np.isfinite(got))
        assert np.max(np.abs(got - ref)) <= 1e-4, (power, n)



@pytest.mark.parametrize("name, kw, bound", [
    # x**n near x = 1: relative error ≈ 2n·2⁻²⁴ (a float32 cosine's rounding, amplified n times)
    ("blinn", dict(n=1e3), 4e3 * 2.0**-24),
    ("blinn", dict(n=1e4), 4e4 * 2.0**-24),
    ("blinn", dict(n=1e5), 4e5 * 2.0**-24),
    # GGX's 1 + cos²θh(α² − 1) near the peak: relative error ≈ 2⁻²¹/α²
    ("ggx", dict(alpha=0.1), 16 * 2.0**-24 / 0.1**2),
    ("ggx", dict(alpha=0.03), 16 * 2.0**-24 / 0.03**2),
    ("ggx", dict(alpha=0.01), 16 * 2.0**-24 / 0.01**2),
])
def test_float32_error_of_sharp_lobes_is_bounded(name, kw, bound):
    """The float32 kernels' error near the peak of sharp lobes stays within the documented growth
    (≈ 2n·2⁻²⁴ for xⁿ, ≈ 2⁻²¹/α² for GGX), against float64 on the same float32-rounded directions."""
    m = get_model(name, kd=0.0, ks=1.0, **kw)
    rng = np.random.default_rng(3)
    V = np.array([0.4, 0.1, 0.9]) / np.linalg.norm([0.4, 0.1, 0.9])
    R = np.array([-V[0], -V[1], V[2]])
    L = R + 3e-3 * rng.normal(size=(4000, 3))  # around the mirror direction: the lobe's peak
    L /= np.linalg.norm(L, axis=1, keepdims=True)
    N = np.array([0.0, 0.0, 1.0])
    L32 = L.astype(np.float32)
    V32 = np.broadcast_to(V, L.shape).astype(np.float32)
    ref = eval_fcos(m, N, L32.astype(np.float64), V32.astype(np.float64))
    got = eval_fcos(m, N.astype(np.float32), L32, V32, dtype=np.float32).astype(np.float64)
    err = np.abs(got - ref).max() / np.abs(ref).max()
    assert err <= bound, err


def _cold_cache(path, monkeypatch) -> None:
    """An empty kernel cache at ``path`` for this test, and no kernel module loaded from another cache
    (a module loaded by an earlier test would keep compiling into its own folder)."""
    from shadelab.kernels import _codegen

    monkeypatch.setenv("SHADELAB_KERNEL_CACHE", str(path))
    monkeypatch.setattr(_codegen, "_modules", {})


def test_precompile_compiles_in_worker_processes_what_the_cache_lacks(tmp_path, monkeypatch):
    from shadelab.kernels import _is_compiled, precompile

    _cold_cache(tmp_path, monkeypatch)  # the workers inherit it
    a = shadelab.get_model("lambert", kd=(0.2, 0.4, 0.6))
    b = shadelab.get_model("lambert_normalized", kd=0.5)
    same_kernel = shadelab.get_model("lambert", kd=(0.3, 0.1, 0.6))  # same options and grey mask as a
    assert not _is_compiled(a, "pass1") and not _is_compiled(b, "pass1")
    assert precompile([a, b, same_kernel], lights=3, workers=2) == 2
    assert _is_compiled(a, "pass1") and _is_compiled(b, "pass1")
    assert precompile([a, b], lights=3) == 0  # nothing left to compile
    # what the workers compiled is what shade() uses: the same signature, no second compilation
    rng = np.random.default_rng(1)
    P, N = rng.normal(size=(5000, 3)), rng.normal(size=(5000, 3))
    lights = [shadelab.PointLight((0, 1, 2)), shadelab.PointLight((1, 1, 2)), shadelab.DirectionalLight((0, 0, 1))]
    shadelab.shade(a, P, N, eye=(0, 0, 3), lights=lights, backend="kernel")
    caches = sorted(p.name for p in (tmp_path / "__pycache__").glob("*.nbc"))
    # a's and b's light passes, and one shade frame that both use
    assert sum(c.startswith("shadelab_kernel_") for c in caches) == 2, caches
    assert sum(c.startswith("shadelab_frame_") for c in caches) == 1, caches
    assert precompile([a], lights=1) == 0  # float64 shades any number of lights with one kernel
    # float32: one light has a kernel of its own (two per pass would shade it twice)
    assert not _is_compiled(a, "pass1_f32") and not _is_compiled(a, "pass2_f32")
    assert precompile([a], np.float32, lights=1) == 1 and _is_compiled(a, "pass1_f32")
    assert not _is_compiled(a, "pass2_f32")


def test_precompile_without_worker_processes_leaves_the_kernels_to_first_use(tmp_path, monkeypatch):
    import subprocess

    from shadelab.kernels import _is_compiled, precompile

    _cold_cache(tmp_path, monkeypatch)

    def no_process(*args, **kwargs):
        raise OSError("no processes here")

    monkeypatch.setattr(subprocess, "Popen", no_process)
    models = [shadelab.get_model("lambert", kd=0.3), shadelab.get_model("lambert_normalized", kd=(0.1, 0.2, 0.3))]
    assert precompile(models, workers=2) == 2  # no error: the report goes on
    assert not any(_is_compiled(m, "pass1") for m in models)


def test_precompile_start_returns_while_the_workers_compile_and_close_stops_them(tmp_path, monkeypatch):
    from shadelab.kernels import _is_compiled, precompile_start

    _cold_cache(tmp_path, monkeypatch)
    models = [shadelab.get_model("lambert", kd=(0.2, 0.4, 0.6)), shadelab.get_model("lambert_normalized", kd=0.5)]
    started = precompile_start(models, lights=2, workers=2)
    # the workers import shadelab and Numba first: none of them can have finished yet
    assert started.count == 2 and any(p.poll() is None for p in started._procs)
    started.close()
    assert all(p.poll() is not None for p in started._procs)
    assert started.wait() == 2  # nothing left to wait for; the kernels compile on first use
    again = precompile_start(models, lights=2, workers=2)
    assert again.wait() == 2 and all(_is_compiled(m, "pass1") for m in models)
    assert precompile_start(models, lights=2).wait() == 0


def test_precompile_start_in_the_background_uses_a_worker_even_for_one_model(tmp_path, monkeypatch):
    # a server's compilation must not run in its own process (Numba holds the GIL while it compiles):
    # with background=True one model on one worker is compiled by a worker process too
    from shadelab.kernels import _is_compiled, precompile_start

    _cold_cache(tmp_path, monkeypatch)
    model = shadelab.get_model("lambert", kd=(0.3, 0.2, 0.1))
    started = precompile_start([model], lights=1, workers=1, background=True)
    assert started.count == 1 and len(started._procs) == 1 and not _is_compiled(model, "pass1")
    assert started.wait() == 1 and _is_compiled(model, "pass1")
    assert precompile_start([model], lights=1, workers=1, background=True).wait() == 0  # cached: no worker


def _random_values(family, rng) -> dict:
    """Grey values of every parameter of ``family``, drawn in its range (log ranges for exponents)."""
    out = {}
    for p in family.params:
        hi = p.high if np.isfinite(p.high) else p.low + 10.0
        if p.scale == "log":
            out[p.name] = float(np.exp(rng.uniform(np.log(max(p.low, 1e-3)), np.log(min(hi, 1e3)))))
        else:
            out[p.name] = float(rng.uniform(p.low, min(hi, p.low + 10.0)))
    return out


def test_affine_and_unread_declarations_hold_over_the_registry():
    """``ModelFamily.affine``: fcos(v) = fcos(0) + v·(fcos(1) − fcos(0)) in each declared parameter, for every
    option and random values of the others; ``unread_params``: another value of such a parameter changes no
    bit of fcos. (The kernels evaluate coloured models by these declarations.)"""
    from shadelab.analysis.validation import option_combinations

    rng = np.random.default_rng(11)
    L, V = _pairs(400, 21)
    N = np.array([0.0, 0.0, 1.0])
    checked = 0
    for name, fam in REGISTRY.items():
        for opts in option_combinations(fam):
            values = _random_values(fam, rng)

            def fcos(name=name, opts=opts, values=values, **change):
                return get_model(name, **opts, **{**values, **change}).fcos(N, L, V)

            base = fcos()
            for k in fam.affine:
                f0, f1, v = fcos(**{k: 0.0}), fcos(**{k: 1.0}), values[k]
                assert _rel(f0 + v * (f1 - f0), base) <= 1e-12, (name, opts, k)
                checked += 1
            for k in fam.unread_params(get_model(name, **opts).options):
                p = fam.param(k)
                other = p.low + 0.37 * (min(p.high, p.low + 5.0) - p.low)
                np.testing.assert_array_equal(fcos(**{k: other}), base, err_msg=f"{name} {opts} reads {k}")
                checked += 1
    assert checked > 200
    assert "kd" not in REGISTRY["oren_nayar"].affine  # its full form has a kd² term


@pytest.mark.parametrize("name", ["blinn", "ggx", "cook_torrance", "disney"])
def test_a_coloured_kd_beside_grey_lobes_takes_two_evaluations_and_equals_the_reference(name, scene):
    """A coloured kd (and a coloured ka, which no formula reads, and coloured conductor indices, which the
    default Fresnel forms do not read): the kernels form the channels from two evaluations."""
    from shadelab.kernels import _grey
    from shadelab.kernels._codegen import affine_channel

    fam = REGISTRY[name]
    kwargs = {"kd": (0.7, 0.35, 0.1)}
    kwargs.update({k: (0.1, 0.2, 0.3) for k in ("ka",) if k in fam.param_names})
    kwargs.update({k: (0.2, 0.9, 1.7) for k in ("eta", "k") if k in fam.param_names})
    m = get_model(name, **kwargs)
    assert affine_channel(fam, _grey(m)) == fam.param_names.index("kd")
    args = (m, scene["P"], scene["N"], scene["eye"], scene["lights"])
    ref = shade_numpy(*args, ambient=0.3, ka=(0.1, 0.2, 0.3), visibility=scene["vis"])
    out = shade(*args, ambient=0.3, ka=(0.1, 0.2, 0.3), visibility=scene["vis"], backend="kernel")
    assert np.abs(ref).max() > 0 and _rel(out, ref) <= 1e-12
    L, V = _pairs(3000, 5)
    Nn = np.array([0.0, 0.0, 1.0])
    assert _rel(eval_fcos(m, Nn, L, V), m.fcos(Nn, L, V)) <= 1e-12
    if name in ("blinn", "ggx"):
        got = eval_fcos(m, Nn.astype(np.float32), L.astype(np.float32), V.astype(np.float32), dtype=np.float32)
        assert _rel(got, m.fcos(Nn, L, V)) <= 1e-4


def test_the_tile_size_is_10_kib_of_buffers_within_the_l1_data_cache():
    """20 tile buffers in 10 KiB and at most 85 % of the L1 data cache, 32 points at least; float32 tiles
    hold twice the points of float64 ones (the kernels' values at every tile size: the scene fixture spans
    several tiles and a partial one of either precision)."""
    from shadelab.kernels._codegen import tile_points

    assert (tile_points(4, 48 * 1024), tile_points(8, 48 * 1024)) == (128, 64)  # 20 × 4 × 128 = 10 KiB
    assert (tile_points(4, 32 * 1024), tile_points(8, 32 * 1024)) == (128, 64)
    assert (tile_points(4, 8 * 1024), tile_points(8, 8 * 1024)) == (64, 32)  # 85 % of 8 KiB: 6,963 bytes
    assert tile_points(8, 1024) == 32  # never below 32 points
    assert TILE in (32, 64, 128, 256, 512, 1024, 2048, 4096) and TILE_F32 == 2 * TILE


def test_a_changed_parameter_value_is_used_by_the_next_call():
    """The kernels keep a model's parameter matrix and grey mask between calls (with the values' bytes):
    a value changed in place, or replaced, is read by the next call, grey or coloured."""
    m = shadelab.get_model("blinn", kd=0.4, ks=0.5, n=20.0)
    L, V = _pairs(300, 5)
    N = np.array([0.0, 0.0, 1.0])
    assert _rel(eval_fcos(m, N, L, V), m.fcos(N, L, V)) <= 1e-12
    m.values["n"][:] = 80.0  # in place
    m.values["kd"] = np.array([0.1, 0.2, 0.3])  # replaced, now coloured
    got = eval_fcos(m, N, L, V)
    ref = shadelab.get_model("blinn", kd=[0.1, 0.2, 0.3], ks=0.5, n=80.0).fcos(N, L, V)
    assert _rel(got, ref) <= 1e-12 and _rel(got, m.fcos(N, L, V)) <= 1e-12


def test_eval_into_a_given_result_array():
    """``out=``: the result is written into the array given (row-major or, for component arrays,
    column-major), with the values of a new result; a wrong shape, dtype or layout is one ValueError."""
    m = _coloured("ggx")
    L, V = _pairs(500, 3)
    N = np.array([0.0, 0.0, 1.0])
    ref = eval_fcos(m, N, L, V)
    buf = np.full((500, 3), np.nan)
    assert eval_fcos(m, N, L, V, out=buf) is buf and np.array_equal(buf, ref)
    Lf, Vf = np.asfortranarray(L), np.asfortranarray(V)
    col = np.asfortranarray(np.full((500, 3), np.nan, np.float32))
    got = eval_f(m, N, Lf, Vf, dtype=np.float32, out=col)
    assert got is col and np.array_equal(col, eval_f(m, N, Lf, Vf, dtype=np.float32))
    for bad in (np.empty((500, 3), np.float32), np.empty((499, 3)), np.empty((3, 500)).T):
        with pytest.raises(ValueError, match="out must be"):
            eval_fcos(m, N, L, V, out=bad)


@pytest.mark.parametrize("name, kw", [("ggx", dict(alpha=0.3)), ("beckmann", dict(alpha=0.2, g1="walter")),
                                      ("blinn", dict(n=40.0))])
def test_one_channel_of_a_grey_model_is_channel_0_bit_for_bit(name, kw):
    """``channels=1``: a grey model's one value a pair, shape (...,), equal to channel 0 (and so to every
    channel) of the three-channel result bit for bit, in each layout and precision; a model with colour
    parameters, or a wrong ``out``, is a ValueError."""
    m = get_model(name, kd=0.3, ks=0.7, **kw)
    L, V = _pairs(700, 5)
    N = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
    for dt, layout, fn, unit in ((np.float32, np.asfortranarray, eval_fcos, True),
                                 (np.float32, np.ascontiguousarray, eval_fcos, False),
                                 (np.float64, np.ascontiguousarray, eval_f, True)):
        Lk, Vk = (layout(a.astype(dt)) for a in (L, V))
        three = fn(m, N.astype(dt), Lk, Vk, dtype=dt, assume_unit=unit)
        one = fn(m, N.astype(dt), Lk, Vk, dtype=dt, assume_unit=unit, channels=1)
        assert one.shape == (700,) and one.dtype == dt
        assert np.array_equal(one, three[:, 0]) and np.array_equal(one, three[:, 2])
    # one normal per pair, into a given result
    buf = np.empty(700, np.float32)
    Nk = np.broadcast_to(N, L.shape).astype(np.float32)
    got = eval_fcos(m, Nk, L.astype(np.float32), V.astype(np.float32), dtype=np.float32, out=buf, channels=1)
    assert got is buf and np.array_equal(buf, eval_fcos(m, Nk, L.astype(np.float32), V.astype(np.float32),
                                                        dtype=np.float32)[:, 1])
    with pytest.raises(ValueError, match="out must be"):
        eval_fcos(m, Nk, L, V, out=np.empty((700, 1)), channels=1)
    with pytest.raises(ValueError, match="grey model"):
        eval_fcos(_coloured(name), N, L, V, channels=1)
    with pytest.raises(ValueError, match="channels must be"):
        eval_fcos(m, N, L, V, channels=2)


def test_one_shade_frame_serves_every_model(tmp_path, monkeypatch, scene):
    """The shade loops are compiled once per precision (``kernels._codegen.frame_module``) and call each
    model's formula loop as a C callback (``light_pass``): after shading with three models the frame has
    one compiled signature per precision, and each result equals the NumPy reference."""
    from shadelab.kernels._codegen import frame_module

    _cold_cache(tmp_path, monkeypatch)
    for name in ("lambert", "blinn", "ggx"):
        m = _coloured(name)
        args = (m, scene["P"], scene["N"], scene["eye"], scene["lights"])
        ref = shade_numpy(*args, ambient=0.3, visibility=scene["vis"])
        assert _rel(shade(*args, ambient=0.3, visibility=scene["vis"], backend="kernel"), ref) <= 1e-12
        got32 = shade(*args, ambient=0.3, visibility=scene["vis"], backend="kernel", dtype=np.float32)
        assert got32.dtype == np.float32 and _rel(got32, ref) <= 1e-4
    frames = frame_module()
    assert len(frames.shade.signatures) == 1 and len(frames.shade_f32.signatures) == 1
