"""Numeric primitives shared by every formula (DESIGN.md §3, "one formula, three uses").

A term or model in shadelab is a plain Python function of numbers written with NumPy ufuncs
(``np.sqrt``, ``np.exp``, ``np.maximum`` …), arithmetic operators and the few primitives below. The
same function object then runs

1. on NumPy arrays (ufuncs broadcast),
2. inside Numba-compiled kernels (Numba compiles ufuncs on scalars, and the primitives below carry
   Numba overloads), and
3. on the op-counting tracer of :mod:`shadelab.analysis.opcount`, which intercepts ufuncs through
   ``__array_ufunc__`` and ``np.where`` through ``__array_function__``.

:func:`power` and :func:`exp` are ``x**n`` and ``e**x`` that compiled loops can vectorise
(:mod:`shadelab.vecmath`); formulas use them instead of ``**`` and ``np.exp``. :func:`maximum` and
:func:`minimum` are ``np.maximum``/``np.minimum`` compiled to one instruction where an operand is a
constant (the float32 kernels use them for every ``np.maximum`` of a formula,
:mod:`shadelab.kernels._f32`).

Formulas must be branch-free in their varying inputs: a data-dependent choice is a :func:`select`,
never an ``if``. Control flow is allowed on parameters only through :func:`to_int` (for example the
bit loop of binary exponentiation), which is what a shader compiler would specialise on.

:func:`formula` marks a function as such a formula: it stays an ordinary Python function and becomes
callable from Numba-compiled code.

Numba is loaded only when something compiles (a fast start: ``import shadelab``, the NumPy path and
the op counter never import Numba, llvmlite or SciPy). :func:`formula` records the function and
:func:`jit_overload` the Numba overload of a primitive; :func:`jit_ready` registers them all with
Numba (``register_jitable``, ``overload``, which leave the Python function unchanged) and from then
on registers new ones at once. It runs when :mod:`shadelab.kernels` is imported and, through a
one-shot import hook, right after the first ``import numba`` of the process by anyone (a user's own
``@numba.njit`` function that calls ``d_ggx`` keeps working without knowing about it); if Numba was
imported before shadelab, it runs when this module is imported.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import math
import sys
import threading

import numpy as np

from shadelab import vecmath
from shadelab.vecmath import exp, exp2, maximum, minimum, power

__all__ = ["formula", "primitive", "PRIMITIVES", "select", "erf", "to_int", "power", "exp", "exp2", "maximum",
           "minimum", "TINY", "jit_overload", "jit_ready"]

#: Smallest denominator used by guards. Chosen so that ``1 / TINY`` and its square stay finite in
#: float32 (``1e-18`` would overflow float32 when squared), while being far below any meaningful
#: cosine.
TINY = 1e-12


_jit_lock = threading.RLock()
_jit_is_ready = False
_formulas: list = []  # formulas recorded before jit_ready()
_overloads: list = []  # (python function, Numba overload typer) recorded before jit_ready()


def formula(fn):
    """Mark ``fn`` as a formula: unchanged for Python callers, callable from Numba kernels (registered
    with Numba by :func:`jit_ready`, at once if that has run). The mark (``__shadelab_formula__``) is
    how the kernels find formulas defined outside shadelab (a power registered from a notebook): the
    float32 kernels retype their constants and the kernel cache digests their code."""
    fn.__shadelab_formula__ = True
    with _jit_lock:
        if _jit_is_ready:
            from numba.extending import register_jitable

            register_jitable(fn)
        else:
            _formulas.append(fn)
    return fn


def jit_overload(py_fn):
    """Decorator: ``typer`` is the Numba overload of ``py_fn`` (``numba.extending.overload``'s
    signature), installed by :func:`jit_ready` (at once if that has run)."""

    def deco(typer):
        with _jit_lock:
            if _jit_is_ready:
                from numba.extending import overload

                overload(py_fn)(typer)
            else:
                _overloads.append((py_fn, typer))
        return typer

    return deco


def jit_ready() -> None:
    """Make every formula and primitive callable from Numba-compiled code (imports Numba; idempotent,
    thread-safe). Call it before ``numba.njit`` compiles code that calls formulas."""
    global _jit_is_ready
    if _jit_is_ready:
        return
    with _jit_lock:
        if _jit_is_ready:
            return
        from numba.extending import overload, register_jitable

        vecmath.jit_setup()
        for py_fn, typer in _overloads:
            overload(py_fn)(typer)
        for fn in _formulas:
            register_jitable(fn)
        _overloads.clear()
        _formulas.clear()
        _jit_is_ready = True


#: Primitives: functions with one implementation per use (NumPy here, a Numba overload beside it),
#: typed by their arguments in compiled code; :mod:`shadelab.kernels._f32` keeps them as they are.
PRIMITIVES: set = {power, exp, exp2, maximum, minimum}


def primitive(fn):
    """Mark ``fn`` (which has its own ``@overload``) as a primitive, see :data:`PRIMITIVES`."""
    PRIMITIVES.add(fn)
    return fn


@primitive
def select(cond, a, b):
    """Branch-free choice: ``a`` where ``cond`` else ``b`` (``np.where`` on arrays)."""
    return np.where(cond, a, b)


@jit_overload(select)
def _select_numba(cond, a, b):
    # Both operands are already evaluated; LLVM turns this into a select instruction.
    return lambda cond, a, b: a if cond else b


@primitive
def erf(x):
    """The error function (``scipy.special.erf`` on arrays, ``math.erf`` in compiled code)."""
    import scipy.special  # on first use: SciPy is not needed to start

    return scipy.special.erf(x)


@jit_overload(erf)
def _erf_numba(x):
    return lambda x: math.erf(x)


@primitive
def to_int(n):
    """A parameter as a Python/machine integer, for loops whose trip count depends on ``n``.

    On arrays the value must be the same everywhere (a parameter, not a varying quantity).
    """
    if isinstance(n, np.ndarray):
        first = n.flat[0]
        if not np.all(n == first):
            raise ValueError("to_int needs one value of the parameter, got several")
        return int(first)
    return int(n)


@jit_overload(to_int)
def _to_int_numba(n):
    return lambda n: int(n)


class _AfterNumbaImport(importlib.abc.MetaPathFinder):
    """One-shot import hook: the first ``import numba`` of the process runs :func:`jit_ready` as soon
    as Numba's own module has executed, so that code compiled with ``numba.njit`` anywhere can call
    formulas without calling :func:`jit_ready` first."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        with _jit_lock:
            if self in sys.meta_path:
                sys.meta_path.remove(self)
        spec = importlib.util.find_spec("numba")  # the ordinary finders (this one is gone)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_ready(module):
            exec_module(module)
            jit_ready()

        spec.loader.exec_module = exec_then_ready
        return spec


if "numba" in sys.modules:
    jit_ready()  # Numba came first: register as formulas are defined
else:
    sys.meta_path.insert(0, _AfterNumbaImport())
