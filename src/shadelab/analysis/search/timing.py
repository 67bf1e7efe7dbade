"""Measured throughput: a power form alone, and a model's complete compiled BRDF."""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Callable

import numpy as np


def throughput(fn: Callable, *, n: float = 100.0, size: int = 1 << 18, repeats: int = 5) -> float:
    """Nanoseconds per evaluation of ``fn(x, n)`` compiled with Numba, in a loop over ``size``
    cosines (best of ``repeats``; compilation excluded). The fused shading kernels of
    :mod:`shadelab.kernels` are not used: this measures the power term alone."""
    from numba import njit

    @njit(cache=False, fastmath=False)
    def loop(xs, n):
        acc = 0.0
        for i in range(xs.size):
            acc += fn(xs[i], n)
        return acc

    # Work on n alone (a form's per-material setup) is loop-invariant here; whether LLVM hoists it out
    # of the loop depends on the form (pure arithmetic: yes; libm pow calls: not always), so a form
    # with pow calls in its setup may measure slower than its op count says.
    xs = np.cos(np.linspace(0.0, np.pi / 2, size))
    loop(xs[:8], n)  # compile
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        loop(xs, n)
        best = min(best, time.perf_counter() - t)
    return best / size * 1e9



def fcos_throughput(model, *, size: int = 1 << 16, repeats: int = 5, seed: int = 7) -> float:
    """The best of :func:`fcos_timings`: nanoseconds per evaluation of a model's complete BRDF."""
    return float(fcos_timings(model, size=size, repeats=repeats, seed=seed).min())


def fcos_timings(model, *, size: int = 1 << 16, repeats: int = 5, seed: int = 7) -> np.ndarray:
    """Nanoseconds per evaluation of a model's complete cosine-weighted BRDF (geometry, half vector
    or reflection, power, normalisation, one channel), compiled with Numba in a loop over ``size``
    random unit directions (fixed seed; one entry per repeat, after a warm-up call; compilation
    excluded: :func:`timing_loop`).

    This is the shading cost of one light at one pixel. The fused kernels of :mod:`shadelab.kernels`
    cache generated modules per *registered* option, so search candidates (temporary powers) are
    timed in this in-process loop instead; exact and cheap forms are timed the same way."""
    loop = timing_loop(model)
    p = np.ascontiguousarray(model.param_matrix()[1])
    rng = np.random.default_rng(seed)
    D = np.empty((size, 9))
    D[:, 0:3] = (0.0, 0.0, 1.0)
    for j in (3, 6):
        v = rng.normal(size=(size, 3))
        v[:, 2] = np.abs(v[:, 2])
        D[:, j : j + 3] = v / np.linalg.norm(v, axis=1, keepdims=True)
    loop(D, p)  # warm-up: caches and clocks
    out = np.empty(int(repeats))
    for i in range(int(repeats)):
        t = time.perf_counter()
        loop(D, p)
        out[i] = (time.perf_counter() - t) / size * 1e9
    return out


#: the compiled loops of :func:`timing_loop`, by formula
_LOOPS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def timing_loop(model):
    """The compiled loop :func:`fcos_timings` times for ``model``'s formula, compiled on the first call
    for that formula object (0.3–0.6 s; a program can compile its loops while it waits for other work and
    time them later)."""
    from numba import njit

    f = model.formula
    loop = _LOOPS.get(f)
    if loop is None:
        @njit(cache=False)
        def loop(D, p):
            acc = 0.0
            for i in range(D.shape[0]):
                acc += f(D[i, 0], D[i, 1], D[i, 2], D[i, 3], D[i, 4], D[i, 5], D[i, 6], D[i, 7], D[i, 8], p)
            return acc

        D = np.zeros((4, 9))
        D[:, 2] = D[:, 5] = D[:, 8] = 1.0
        loop(D, np.ascontiguousarray(model.param_matrix()[1]))  # compiles
        _LOOPS[f] = loop
    return loop
