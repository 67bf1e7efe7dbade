"""Fused, compiled fast paths (Numba), built from the same formula functions as the NumPy reference.

Two kernels per model formula:

``shade_points``
    the integral formula ``I = Ia·ka + Σⱼ Ilⱼ·attⱼ·visⱼ·fcos(N, Lⱼ, V)`` at G-buffer points, per tile
    of points held in an L1 tile buffer (structure of arrays): first each light's unit direction
    and weight (:func:`shadelab.illumination.lights.light_vector`, one loop per light kind,
    :mod:`shadelab.kernels._tiles`), then the model's own ``Model.formula`` for the three channels in
    a unit-stride loop over the tile's points that LLVM vectorises (the model's *light pass*). The
    loops around the formula are the same for every model: they are compiled once per machine and
    precision (the *frame*, :func:`shadelab.kernels._codegen.frame_module`) and call the light pass, a
    C callback, once per tile and light, so a model compiles only its formula's loop. float32 (frame
    ``shade_f32``, pass ``pass2_f32``) shades two lights per pass (the point's loads and the sums are
    shared, the two evaluations overlap; an odd last light is shaded beside itself at intensity 0), or
    one for a single light (``shade1_f32``, ``pass1_f32``); float64 (``shade``, ``pass1``) one light per
    pass, which compiles faster. Memory is the output plus 10 KiB per thread: no
    ``(points × lights × 3)`` temporaries.
``eval_fcos`` / ``eval_f``
    the model on arrays of direction pairs (fitting, search, BRDF benchmarks).

Guarantees
----------
- float64: equal to the NumPy reference (:func:`shadelab.illumination.shading.shade_numpy`,
  ``Model.fcos``) to 1e-12 relative (tests/test_kernels.py, every registered model). The
  differences come from FMA contraction (``contract``) and the order of a few roundings.
- float32: float32 arithmetic throughout (each formula's float32 variant,
  :mod:`shadelab.kernels._f32`), as in C or Mitsuba: ≤ 1e-4 relative against float64 for every
  registered model at its defaults (5e-6 at n = 100 and 5e-5 at n = 1000 on the benchmark
  G-buffer, docs/benchmarks.md); sharp lobes amplify it (≈ 2n·2⁻²⁴ for xⁿ, ≈ 2⁻²¹/α² for GGX).
  Use float64, the default, where that matters.
- Bit-identical whatever the thread count: the work is split into contiguous ranges of tiles (or of
  8,192-pair chunks) run by ``numba.get_num_threads()`` threads: serial compiled kernels that release
  the GIL, on a thread pool (:func:`_run`), or, for evaluations of at least :data:`PAR_MIN_CHUNKS`
  chunks, a ``prange`` wrapper of the same kernel over whole chunks on Numba's threading layer
  (:func:`_on_threads`); every output value is computed by one thread the same way, lights in a fixed
  order, and the vectorised loops have no cross-point reduction. (Serial kernels rather than
  ``parallel=True`` throughout: they compile in about half the time; the shade frames' ``prange``
  wrappers cost 1.9–3.1 s more compilation each.)
- Compiled once per machine: see :mod:`shadelab.kernels._codegen` (a generated module per formula,
  Numba ``cache=True``). The first call of a new formula compiles (a few seconds); a new process loads
  the machine code from the cache (``cache_dir()``).

Fast math: only the ``contract`` and ``afn`` LLVM flags (see ``_codegen.FASTMATH`` for why the others
are left off: the guards rely on NaN/inf/±0 semantics); the float32 kernels add ``arcp``
(``_codegen.FASTMATH_F32``: reciprocal square roots and reciprocals by the hardware estimate and one
Newton step, as the C reference's ``-ffast-math``).

Vector math: Numba's LLVM has no vector math library (the PyPI llvmlite 0.50 build has no SVML,
``llvmlite.binding.config.has_svml`` is False, so ``intel-cmplr-lib-rt`` cannot help; LLVM 22 ignores
``-vector-library=LIBMVEC`` set through ``llvmlite.binding.set_option``). ``x ** n`` in a formula is
therefore a scalar libm call inside an otherwise vectorised loop. :func:`shadelab.vecmath.power`
is a ``pow`` that LLVM vectorises with glibc's libmvec (2.2× faster shading at n = 100,
docs/benchmarks.md); formulas get it once ``spec_pow_libm`` uses it.
"""

from __future__ import annotations

import itertools
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from shadelab import mathops
from shadelab.kernels._codegen import (
    FASTMATH,
    TILE,
    TILE_F32,
    _module_name,
    cache_bytes,
    cache_dir,
    eval_name,
    frame_module,
    kernel_module,
    light_pass,
)

# formulas and primitives become callable from Numba (and the vector pow symbols are bound) before
# any kernel loads; until this module is imported, shadelab runs without Numba
mathops.jit_ready()

__all__ = ["FASTMATH", "TILE", "TILE_F32", "Compiling", "cache_dir", "eval_f", "eval_fcos", "kernels_for", "precompile",
           "precompile_start", "shade_points", "threads", "uncompiled"]


_DTYPES = (np.float32, np.float64)


def _dtype(dtype) -> type:
    dt = np.dtype(dtype).type
    if dt not in _DTYPES:
        raise ValueError(f"kernels run in float32 or float64, not {np.dtype(dtype)}")
    return dt


#: Direction pairs per work item of the evaluation kernels.
CHUNK = 8192

#: evaluations that touch at least this many bytes (directions and result: half the last-level cache)
#: store their result's whole cache lines with streaming stores (:mod:`shadelab.kernels._stream`): the
#: result of such a call leaves the cache before it is read anyway, and a streaming store does not read
#: the line first. Smaller ones keep their result in the cache for the code that reads it next.
STREAM_MIN_BYTES = cache_bytes(3, 32 << 20) // 2

_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()
#: one call at a time into Numba's threading layer (:func:`_on_threads`)
_par_lock = threading.Lock()
#: evaluations of at least this many chunks of pairs run on Numba's threading layer (``prange``), smaller
#: ones on the pool (:func:`_run`): its wrapper of each kernel compiles once more (≈ 1–2 s) on first use.
#: Measured on a shared 2-core machine, GGX on 10⁶ pairs in alternation with Mitsuba's kernel: the pool
#: 0.56–0.62× Mitsuba (its threads take the GIL for each part, and a pool thread's wake-up took
#: 0.1–0.2 ms), prange 1.21–1.49× with OpenMP, 0.86× with Numba's workqueue
PAR_MIN_CHUNKS = 8
#: set in a child forked from a process whose Numba threads had started: the GNU OpenMP runtime does not
#: survive a fork (Numba ends a child that uses it), so the child takes the pool
_forked_after_threads = False


def _after_fork_in_child() -> None:
    global _pool, _forked_after_threads
    _pool = None  # the parent's pool threads do not exist here: a new pool when one is needed
    mod = sys.modules.get("numba.np.ufunc.parallel")
    if mod is not None and getattr(mod, "_is_initialized", True):
        _forked_after_threads = True


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_after_fork_in_child)


def _on_threads(wrapper, *args) -> None:
    """``wrapper(*args)``, a kernel's ``prange`` wrapper, on Numba's threading layer: one call at a time
    (its workqueue layer, where no OpenMP is installed, is not thread-safe), each thread taking the next
    part when it is done (chunk size 1: the static split waited for a thread slowed by the rest of the
    machine; measured beside Mitsuba's spinning threads, GGX's lower quartile 0.27× → 1.53× Mitsuba)."""
    with _par_lock:
        old = numba.set_parallel_chunksize(1)
        try:
            wrapper(*args)
        finally:
            numba.set_parallel_chunksize(old)


def _prange_ok() -> bool:
    """Whether this process can use Numba's threading layer (not a fork of one that had started it)."""
    return not _forked_after_threads


def _executor() -> ThreadPoolExecutor:
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=numba.config.NUMBA_NUM_THREADS,
                                       thread_name_prefix="shadelab-kernel")
        return _pool


def threads() -> int:
    """Threads the kernels use: ``numba.get_num_threads()`` (set it with ``numba.set_num_threads``)."""
    return numba.get_num_threads()


#: parts of a parallel call per thread (:func:`_run`): each thread takes the next part when it is done,
#: so a thread slowed by the rest of the machine, or woken late (a pool thread's wake-up took 0.1–0.2 ms
#: on a shared 2-core machine), takes fewer; with one range a thread the call waited for the slowest
#: (measured there: GGX on 10⁶ pairs in alternation with Mitsuba, median ratio 0.70–0.77× → 0.86–0.88×)
PARTS_PER_THREAD = 16


#: points of a shade call per part at least (:func:`_run`'s ``grain``): a part costs ≈ 9 µs of Python
#: and Numba dispatch under the GIL. Measured 2026-12-21 (AMD EPYC, Lyon γ = 16, float32, 4 lights, in
#: alternation with C): at 480×270 32 parts read 0.56× C, 8 parts 0.79×; at 1080p 32 parts are best
SHADE_POINTS_PER_PART = 16384


def _run(fn, n_items: int, *args, grain: int = 1) -> None:
    """Run ``fn(*args, a, b)`` over contiguous ranges of items covering [0, n_items) on ``threads()``
    threads, up to :data:`PARTS_PER_THREAD` ranges a thread and ``grain`` items a range at least (but a
    range a thread), each thread taking the next range when it is done.

    The compiled kernels release the GIL; each item (a tile of points, a direction pair) is computed
    by one thread the same way whatever the split, so results do not depend on the thread count.
    """
    k = max(1, min(threads(), n_items))
    if k == 1:
        fn(*args, 0, n_items)
        return
    parts = max(k, min(n_items, k * PARTS_PER_THREAD, n_items // max(1, grain)))
    bounds = [n_items * i // parts for i in range(parts + 1)]
    taken = itertools.count()  # next() on it is atomic under the GIL

    def work():
        while (i := next(taken)) < parts:
            fn(*args, bounds[i], bounds[i + 1])

    pool = _executor()
    futures = [pool.submit(work) for _ in range(k - 1)]
    work()  # the calling thread takes ranges too
    for f in futures:
        f.result()


def _prepared(model) -> tuple[tuple[bool, ...], dict]:
    """``(grey mask, {dtype: parameter matrix})`` of ``model``, made once for its current parameter
    values: kept on the model with the values' bytes, so a changed value (the model's arrays are the
    user's to change) makes them anew. A 10⁶-pair evaluation spent ≈ 25 µs a call building them (5 %
    of its time on two threads)."""
    key = b"".join(model.values[p.name].tobytes() for p in model.family.params)
    hit = model.__dict__.get("_kernel_prep")
    if hit is None or hit[0] != key:
        unread = model.family.unread_params(dict(model.options))
        P = model.param_matrix()
        same = (P == P[0]).all(axis=0) if P.size else ()
        grey = tuple(p.name in unread or bool(g) for p, g in zip(model.family.params, same, strict=True))
        hit = model._kernel_prep = (key, (grey, {np.dtype(np.float64): P}))
    return hit[1]


def _grey(model) -> tuple[bool, ...]:
    """Per parameter: the same value on the three channels, or not read by the formula with the model's
    options (``ModelFamily.unread_params``): the kernels read it from channel 0."""
    return _prepared(model)[0]


def _param_matrix(model, dt) -> np.ndarray:
    """``model.param_matrix(dt)`` (C-contiguous, the kernels' input), made once (:func:`_prepared`); the
    kernels only read it."""
    matrices = _prepared(model)[1]
    P = matrices.get(np.dtype(dt))
    if P is None:
        P = matrices[np.dtype(dt)] = np.ascontiguousarray(model.param_matrix(dt))
    return P


def kernels_for(model):
    """The compiled kernel module of ``model``'s formula (its ``shade`` and ``eval_fcos`` dispatchers)."""
    return kernel_module(model.family, model.options, _grey(model))


def _compiled_entries() -> set[tuple[str, str]]:
    """``(module, kernel)`` of every kernel whose machine code the disk cache holds (Numba's index files
    ``<module>.<kernel>-<line>.<python>.nbi``), from one listing of the cache."""
    try:
        names = os.listdir(cache_dir() / "__pycache__")
    except OSError:
        return set()
    out = set()
    for f in names:
        if f.endswith(".nbi") and "." in f:
            module, rest = f.split(".", 1)
            out.add((module, rest.split("-", 1)[0]))
    return out


def _is_compiled(model, entry: str, entries: set | None = None) -> bool:
    """Whether the disk cache holds machine code of ``entry`` of ``model``'s kernel module (any signature)."""
    name = _module_name(model.family, model.options, _grey(model))
    return (name, entry) in (_compiled_entries() if entries is None else entries)


def uncompiled(models, dtype=np.float64, *, lights: int = 2) -> list:
    """The models among ``models`` whose light pass for shading with ``lights`` lights in ``dtype`` the disk
    cache does not hold (all of them while the shade frame is missing): what shading them would compile
    first, from one listing of the cache."""
    dt = _dtype(dtype)
    entry, entries = _shade_entry(dt, lights), _compiled_entries()
    if not _frame_compiled(entry, entries):
        return list(models)
    return [m for m in models if not _is_compiled(m, entry, entries)]


def _compile_shade(spec) -> None:
    """Build the model of ``spec`` (name, options, params, dtype, number of lights, whole) from plain data
    and compile its light pass for that many lights into the disk cache; with ``whole``, shade three
    points with it, which compiles the shade frame too (the worker of :func:`precompile`)."""
    import shadelab

    name, options, params, dtype, nlights, whole = spec
    model = shadelab.get_model(name, **options, **params)
    dt = np.dtype(dtype).type
    if not whole:
        light_pass(kernels_for(model), _shade_entry(dt, nlights))
        return
    P = np.zeros((3, 3), dt)
    N = np.tile(np.array([0.0, 0.0, 1.0], dt), (3, 1))
    lights = (np.ones(nlights, np.int64), np.tile([0.0, 1.0, 2.0], (nlights, 1)), np.ones((nlights, 3)))
    shade_points(model, P, N, eye=np.array([0.0, 0.0, 2.0]), lights=lights, dtype=dt)


def _frame_compiled(entry: str, entries: set) -> bool:
    """Whether the disk cache holds the shade frame that calls the light pass ``entry``."""
    from shadelab.kernels._codegen import _frame_name

    return (_frame_name(), _FRAME_OF[entry]) in entries


class Compiling:
    """Kernels being compiled by worker processes (:func:`precompile_start`): ``wait()`` for them, or
    ``close()`` to stop them (what they did not finish compiles on first use)."""

    def __init__(self, procs: list, count: int):
        self._procs = procs
        self.count = count
        self.stopped = False  # whether close() stopped it

    @property
    def running(self) -> bool:
        """Whether a worker is still compiling."""
        return any(p.poll() is None for p in self._procs)

    def wait(self) -> int:
        """Wait until every worker has finished; the number of kernels that were to be compiled."""
        for p in self._procs:
            p.wait()
        return self.count

    def close(self) -> None:
        """Stop the workers that are still compiling."""
        self.stopped = True
        for p in self._procs:
            if p.poll() is None:
                p.kill()
                p.wait()


def precompile_start(models, dtype=np.float64, *, lights: int = 2, workers: int | None = None,
                     background: bool = False) -> Compiling:
    """Start compiling the light passes of ``models`` (``dtype``, for shading with ``lights`` lights:
    one light has a pass of its own in float32) that the disk cache does not hold yet, and the shade frame
    if it is missing (once: it serves every model), in ``workers`` processes at once (default: one per
    CPU), and return at once: the caller goes on with work that needs no kernel and calls ``wait()``
    before its first render.

    A pass compiles in one thread (Numba holds the GIL while it compiles, 0.5–1.6 s a model; the frame
    ≈ 2 s): a program that knows which models it will shade (the report: its gallery) compiles them on
    every core and then loads them from the cache. The models go to the workers as plain data (family, options,
    parameter values) on their standard input, as the model study's tasks do; each worker is a fresh
    ``python -m shadelab.kernels.warm`` (not a multiprocessing child, which would import the caller's
    ``__main__`` again). A worker that fails costs nothing but time: what it did not compile is compiled
    on first use, with the same results. With one model, or one CPU, this process compiles it (before
    returning), unless ``background``: then always in worker processes (a server answering requests
    meanwhile, whose threads would wait for the GIL of a compilation in its own process).
    """
    dt = _dtype(dtype)
    entry = _shade_entry(dt, lights)
    todo, seen, entries = [], set(), _compiled_entries()
    for m in models:
        key = _module_name(m.family, m.options, _grey(m))
        if key in seen or _is_compiled(m, entry, entries):
            continue
        seen.add(key)
        params = {k: (list(v) if isinstance(v, tuple) else v) for k, v in m.params().items()}
        todo.append([m.family.name, dict(m.options), params, np.dtype(dt).name, max(1, int(lights)), False])
    if todo and not _frame_compiled(entry, entries):
        todo[0][5] = True  # the first model compiles the shade frame too, once (it serves every model)
    n_workers = min(workers or os.cpu_count() or 1, len(todo))
    if n_workers == 0 or (n_workers == 1 and not background):
        for spec in todo:
            _compile_shade(spec)
        return Compiling([], len(todo))
    import json
    import subprocess
    import sys

    procs = []
    for i in range(n_workers):  # worker i takes every n-th model, in the order given
        try:
            p = subprocess.Popen([sys.executable, "-m", "shadelab.kernels.warm"], stdin=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs.append(p)
            p.stdin.write(json.dumps(todo[i::n_workers]).encode())
            p.stdin.close()
        except OSError:  # no worker process here (or it died at once): its models compile on first use
            continue
    return Compiling(procs, len(todo))


def precompile(models, dtype=np.float64, *, lights: int = 2, workers: int | None = None) -> int:
    """Compile the light passes of ``models`` that the disk cache does not hold yet, in parallel
    worker processes, and return how many were to be compiled (:func:`precompile_start`, then wait)."""
    return precompile_start(models, dtype, lights=lights, workers=workers).wait()


def _shade_entry(dt, nlights: int) -> str:
    """The light pass for ``nlights`` lights: float32 ``pass2_f32`` shades two lights per pass over a
    tile (an odd last one beside itself at intensity 0), ``pass1_f32`` one (a single light would be
    shaded twice); float64 ``pass1`` shades one light per pass, for any number (it compiles faster)."""
    if dt is not np.float32:
        return "pass1"
    return "pass1_f32" if nlights <= 1 else "pass2_f32"


#: the shade frame (:func:`shadelab.kernels._codegen.frame_module`) that calls each light pass
_FRAME_OF = {"pass1": "shade", "pass1_f32": "shade1_f32", "pass2_f32": "shade_f32"}


def _shade_kernel(mod, dt, nlights: int):
    """The shade frame and the model's light pass for ``nlights`` lights in ``dt``."""
    entry = _shade_entry(dt, nlights)
    return getattr(frame_module(), _FRAME_OF[entry]), light_pass(mod, entry)


def _rows(a, dt) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=dt).reshape(-1, 3))


def shade_points(model, P, N, *, eye=None, V=None, lights=((), (), ()), ambient_term=(0.0, 0.0, 0.0),
                 visibility=None, dtype=np.float64, out=None) -> np.ndarray:
    """Compiled integral formula at ``n`` points; returns ``(n, 3)`` of ``dtype``.

    Parameters
    ----------
    model : Model
    P, N : array_like (n, 3)
        Points and normals (normals are normalised in the kernel, as by the reference).
    eye : array_like (3,), optional
        Viewer position (``V = normalize(eye − P)``); else give ``V`` (n, 3), directions to the viewer.
    lights : (kind (m,), vector (m, 3), intensity (m, 3))
        As returned by :func:`shadelab.illumination.lights.light_arrays`.
    ambient_term : RGB
        ``Ia · ka``.
    visibility : array_like (n, m), optional
        Shadow factors per point and light.
    dtype : float32 | float64
        Precision of inputs, outputs and accumulation.
    """
    dt = _dtype(dtype)
    P = _rows(P, dt)
    N = _rows(N, dt)
    n = P.shape[0]
    if N.shape[0] != n:
        raise ValueError("P and N must have the same number of points")
    kind, vec, inten = lights
    kind = np.ascontiguousarray(np.asarray(kind, dtype=np.int64).reshape(-1))
    m = kind.shape[0]
    vec = np.ascontiguousarray(np.asarray(vec, dtype=dt).reshape(m, 3))
    inten = np.ascontiguousarray(np.asarray(inten, dtype=dt).reshape(m, 3))
    if eye is not None:
        eye_a = np.ascontiguousarray(np.asarray(eye, dtype=dt).reshape(3))
        Va = np.zeros((1, 3), dtype=dt)
    else:
        if V is None:
            raise ValueError("give eye or V")
        Va = _rows(V, dt)
        if Va.shape[0] != n:
            raise ValueError("V must have one direction per point")
        eye_a = np.zeros(3, dtype=dt)
    if visibility is not None:
        vis = np.ascontiguousarray(np.asarray(visibility, dtype=dt).reshape(n, m))
    else:
        vis = np.ones((1, 1), dtype=dt)
    amb = np.array(np.broadcast_to(np.asarray(ambient_term, dtype=dt), (3,)), dtype=dt)
    params = _param_matrix(model, dt)  # the passes take a C-contiguous matrix
    if out is None:
        out = np.empty((n, 3), dtype=dt)
    elif out.shape != (n, 3) or out.dtype != dt or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous ({n}, 3) array of {np.dtype(dt)}")
    tile = TILE_F32 if dt is np.float32 else TILE
    ntiles = (n + tile - 1) // tile
    # flat (3n,) views: unit-stride addressing that LLVM can analyse (2-D indexing hides it)
    frame, lpass = _shade_kernel(kernels_for(model), dt, m)
    args = (P.reshape(-1), N.reshape(-1), Va.reshape(-1), eye_a, eye is not None, kind, vec, inten,
            vis.reshape(-1), visibility is not None, params, amb, out.reshape(-1), lpass)
    _run(frame, ntiles, *args, grain=SHADE_POINTS_PER_PART // tile)
    return out


def _soa(a, shape) -> bool:
    """Whether ``a`` is a column-major ``(n, 3)`` array (the transpose of a C-contiguous ``(3, n)``):
    its components lie one after another, as in an SoA renderer's buffers."""
    return a.shape == shape and len(shape) == 2 and shape[0] > 1 and a.flags.f_contiguous


def _eval(model, N, L, V, dtype, divide: bool, assume_unit: bool, out=None, channels: int = 3) -> np.ndarray:
    dt = _dtype(dtype)
    N, L, V = (np.asarray(a) for a in (N, L, V))
    shape = np.broadcast_shapes(N.shape, L.shape, V.shape)
    if shape[-1:] != (3,):
        raise ValueError(f"directions must have shape (..., 3), got {shape}")
    if channels not in (1, 3):
        raise ValueError(f"channels must be 1 (a grey model's one value) or 3, got {channels!r}")
    mono = channels == 1
    grey = _grey(model)
    if mono and not all(grey):
        raise ValueError("channels=1 needs a grey model (every parameter the formula reads the same on the three "
                         f"channels); {model.family.name} has colour parameters")
    if 0 in shape[:-1]:  # no pairs: an empty result (the kernels' layout tests index a first pair)
        empty = shape[:-1] if mono else shape
        if out is None:
            return np.empty(empty, dtype=dt)
        if out.shape != empty or out.dtype != dt:
            raise ValueError(f"out must be an empty {empty} array of {np.dtype(dt)}")
        return out
    # one normal for every pair (local frame, or a broadcast view): passed as (3,), not materialised
    n_uniform = N.ndim >= 1 and all(st == 0 or d == 1 for st, d in zip(N.strides[:-1], N.shape[:-1], strict=True))
    # column-major directions (component arrays) are read as they lie, and the result is column-major
    soa = _soa(L, shape) and _soa(V, shape) and (n_uniform or _soa(N, shape))
    if n_uniform:
        Nk = np.ascontiguousarray(N[(0,) * (N.ndim - 1)], dtype=dt)
    elif soa:
        Nk = np.ascontiguousarray(N.T, dtype=dt).reshape(-1)
    else:
        Nk = np.ascontiguousarray(np.broadcast_to(N, shape), dtype=dt).reshape(-1)
    if soa:
        Lk, Vk = (np.ascontiguousarray(a.T, dtype=dt).reshape(-1) for a in (L, V))
    else:
        Lk, Vk = (np.ascontiguousarray(np.broadcast_to(a, shape), dtype=dt).reshape(-1) for a in (L, V))
    n = Lk.shape[0] // 3
    if mono:
        if out is None:
            out = np.empty(shape[:-1], dtype=dt)
        elif not (out.shape == shape[:-1] and out.dtype == dt and out.flags.c_contiguous):
            raise ValueError(f"out must be a C-contiguous {shape[:-1]} array of {np.dtype(dt)} (channels=1)")
    elif out is None:
        out = np.empty((3, n), dtype=dt).T if soa else np.empty(shape, dtype=dt)
    elif soa and not (out.shape == (n, 3) and out.dtype == dt and out.flags.f_contiguous):
        raise ValueError(f"out must be a column-major ({n}, 3) array of {np.dtype(dt)} (the inputs are column-major)")
    elif not soa and not (out.shape == shape and out.dtype == dt and out.flags.c_contiguous):
        raise ValueError(f"out must be a C-contiguous {shape} array of {np.dtype(dt)}")
    flat = out.reshape(-1) if mono or not soa else out.T.reshape(-1)
    name = eval_name(n_uniform, bool(assume_unit), divide, soa, mono) + ("_f32" if dt is np.float32 else "")
    mod = kernel_module(model.family, model.options, grey)  # kernels_for, the grey mask computed once
    params = _param_matrix(model, dt)
    n_chunks = (n + CHUNK - 1) // CHUNK
    stream = Nk.nbytes + Lk.nbytes + Vk.nbytes + flat.nbytes >= STREAM_MIN_BYTES
    k = threads()
    if k > 1 and n_chunks >= PAR_MIN_CHUNKS and _prange_ok():
        # Numba's threading layer (prange): its threads wait for work without Python's lock
        _on_threads(getattr(mod, name + "_par"), Nk, Lk, Vk, params, flat, n, CHUNK,
                    min(n_chunks, k * PARTS_PER_THREAD), stream)
        return out
    kern = getattr(mod, name)

    def chunk(a, b):
        kern(Nk, Lk, Vk, params, flat, a * CHUNK, min(n, b * CHUNK), stream)

    _run(chunk, n_chunks)
    return out


def eval_fcos(model, N, L, V, dtype=np.float64, *, assume_unit: bool = False, out=None,
              channels: int = 3) -> np.ndarray:
    """Compiled ``model.fcos(N, L, V)``: the cosine-weighted BRDF on direction arrays ``(..., 3)``.

    ``assume_unit=True``: the caller guarantees that L and V (and N, unless it is one broadcast
    normal) are unit vectors; the kernel then skips their normalisation (three square roots and
    divisions per pair). Results for non-unit input are then wrong, not an error. With unit input
    the result equals ``assume_unit=False`` up to the rounding of the normalisation (tested).

    Layout: column-major ``(n, 3)`` arrays (``np.asfortranarray``, or the transpose of ``(3, n)``
    component arrays, as an SoA renderer keeps them) for L and V (and N, unless it is one normal) are
    read as they lie, without deinterleaving, and the result is column-major too; row-major input gives
    a row-major result. The values are the same.

    ``out``: an array to write the result into and return (the layout above, ``dtype``), instead of a
    new one each call (a new result's first touch of its pages costs ≈ 5 % of a 10⁶-pair evaluation).

    ``channels=1``: for a grey model (every parameter its formula reads the same on the three channels,
    so the three values are equal), the one value per pair, shape ``(...)``: a third of the result's
    memory traffic. The values are channel 0 of the three-channel result, bit for bit; a model with
    colour parameters raises ``ValueError``.
    """
    return _eval(model, N, L, V, dtype, False, assume_unit, out, channels)


def eval_f(model, N, L, V, dtype=np.float64, *, assume_unit: bool = False, out=None,
           channels: int = 3) -> np.ndarray:
    """Compiled ``model.f(N, L, V)``: the BRDF (cosine excluded), 0 at and below the horizon
    (``assume_unit``, ``out`` and ``channels`` as in :func:`eval_fcos`)."""
    return _eval(model, N, L, V, dtype, True, assume_unit, out, channels)
