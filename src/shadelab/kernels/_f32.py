"""float32 variants of formula functions, derived mechanically from the formula objects themselves.

A formula is written once with Python float literals (``0.5``, ``TINY``, ``np.pi``), which Numba
types as float64: on float32 inputs every operation with a literal is widened to float64, and LLVM's
vectoriser then runs 4 float64 lanes (AVX2) instead of 8 float32 lanes. :func:`float32_variant`
returns the *same* function (same bytecode, same names) with only its constants retyped:

- float constants of the code object (``co_consts``, also inside tuples) and of its defaults become
  ``np.float32``;
- float globals and closure values (``TINY``, ``_INV_PI``, a ``scale`` chosen by an option) become
  ``np.float32``;
- the ``numpy`` module seen by the function is a proxy module whose float constants (``np.pi``,
  ``np.e``, ``np.inf``, ``np.nan``, ``np.euler_gamma``) are ``np.float32``, and whose ``maximum`` and
  ``minimum`` are :func:`shadelab.vecmath.maximum` / ``minimum`` — every other attribute is numpy's own
  object (``np.sqrt`` is ``np.sqrt``). Numba compiles ``np.maximum(x, TINY)`` on scalars as a
  NaN test and a comparison, a compare-and-blend sequence of four instructions once vectorised (AVX-512:
  ``vcmpunordps``, ``vcmpleps``, ``korw``, ``vblendmps``); LLVM's ``llvm.maximum`` has the same
  values — NaN propagates — and is one ``vmaxps`` with a constant (measured 2026-12-21, AMD EPYC Zen 5:
  the float32 Beckmann evaluation of 32,768 cache-resident pairs 0.072 → 0.053 ms);
- references to other plain Python functions of shadelab (``dot3``, ``d_ggx``, a Smith ``lam``
  captured in a closure) and to ``@formula`` functions defined anywhere (a power registered from a
  notebook) are replaced by *their* float32 variants, recursively and memoised, and each variant is
  registered with Numba (``register_jitable``) like the original.

Integer constants are left alone (indices such as ``p[1]``, exponents ``x**2`` — Numba types a
float32 to an integer power as float32). An integer constant *multiplied* with a float in a formula
would still promote to float64 (Numba types int64 × float32 as float64); the formulas write float
literals for arithmetic (``2.0 * x``), and ``tests/test_kernels.py`` checks that the float32 variant
of every registered model (at its default options) contains no float64 arithmetic.

Primitives with their own Numba overloads (:data:`shadelab.mathops.PRIMITIVES`: ``select``,
``power``, ``to_int``, the lookup-table interpolation) are kept: they are typed by their arguments
(the lookup tables stay float64: the table forms compute their interpolation in float64). ``erf``
becomes ``float32(erf(x))`` (Numba's ``math.erf`` returns float64). The variant is used only by the
float32 kernels; the NumPy path, the op counter and the float64 kernels use the original function.

Guards: the constants the guards use must stay meaningful in float32: ``TINY = 1e-12`` (its square
1e-24 and ``1/TINY²`` = 1e24 are normal float32 numbers) and the ``1e-30`` floor of ``normalize3``
are representable; a *literal* that rounds to 0 or to inf in float32 raises ``ValueError`` here
instead of silently changing a guard. Computed guards are not checked: ``1.0 - TINY`` is 1.0 in
float32 (no formula a kernel runs relies on such a guard today).

Precision: the variant is float32 arithmetic, as in the C reference and Mitsuba, so its error is
that of float32 evaluation, not only of rounding the inputs and the result. Sharp lobes amplify it:
``x**n`` near x = 1 carries a relative error ≈ 2n·2⁻²⁴, and GGX's ``1 + cos²θh (α² − 1)`` near the
peak ≈ 2⁻²¹/α² (tests/test_kernels.py bounds both). The float64 kernels (the default everywhere)
are the accurate path.
"""

from __future__ import annotations

import threading
import types

import numpy as np
from numba.extending import register_jitable

from shadelab import mathops

mathops.jit_ready()  # the variants are registered with Numba like the formulas

__all__ = ["float32_variant"]

_F32_MIN = float(np.finfo(np.float32).tiny)
_F32_MAX = float(np.finfo(np.float32).max)

_memo: dict[int, tuple[object, object]] = {}  # id(original) -> (original, variant)
_lock = threading.RLock()


def _f32(value: float, where: str) -> np.float32:
    if value != 0.0 and np.isfinite(value) and not (_F32_MIN <= abs(value) <= _F32_MAX):
        raise ValueError(f"float constant {value!r} in {where} is not a normal float32 number")
    return np.float32(value)


def _numpy_proxy() -> types.ModuleType:
    mod = types.ModuleType("numpy")  # the name Numba reports; attributes are numpy's objects
    mod.__dict__.update({k: v for k, v in vars(np).items() if not k.startswith("__")})
    for k, v in vars(np).items():
        if isinstance(v, float):
            setattr(mod, k, np.float32(v))
    return mod


_NP32 = _numpy_proxy()
_NP32.maximum, _NP32.minimum = mathops.maximum, mathops.minimum


def _is_formula_function(obj) -> bool:
    """Plain Python functions defined in shadelab (formulas and the closures models build) and
    formulas marked by :func:`shadelab.mathops.formula` wherever they are defined."""
    return (isinstance(obj, types.FunctionType)
            and ((obj.__module__ or "").startswith("shadelab") or getattr(obj, "__shadelab_formula__", False))
            and not _has_overload(obj))


def _has_overload(fn) -> bool:
    # primitives with a hand-written Numba overload (select, erf, power, to_int, the lookup-table
    # interpolation) are typed by their arguments and keep working on float32
    return fn in mathops.PRIMITIVES


@register_jitable
def _erf32(x):
    # Numba's math.erf returns float64 for a float32 argument (a scalar libm call either way):
    # rounded back here so that the rest of the formula stays float32
    return np.float32(mathops.erf(x))


def _value(obj, where: str):
    """The float32 counterpart of a constant, global or closure value (or the value itself)."""
    if isinstance(obj, (float, np.float64)):  # Python floats and np.float64 (1 / np.sqrt(np.pi))
        return _f32(float(obj), where)
    if obj is np:
        return _NP32
    if obj is mathops.erf:
        return _erf32
    if type(obj) is tuple:
        return tuple(_value(o, where) for o in obj)
    if _is_formula_function(obj):
        return float32_variant(obj)
    return obj


def _code(code: types.CodeType, where: str) -> types.CodeType:
    consts = []
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            consts.append(_code(c, where))
        else:
            consts.append(_value(c, where) if isinstance(c, (float, tuple)) else c)
    return code.replace(co_consts=tuple(consts))


def float32_variant(fn):
    """The float32-typed variant of formula ``fn`` (memoised; see the module docstring)."""
    with _lock:
        hit = _memo.get(id(fn))
        if hit is not None and hit[0] is fn:
            return hit[1]
        where = f"{fn.__module__}.{fn.__qualname__}"
        # the variant exists (and is memoised) before its globals and closure cells are converted,
        # so that a formula that refers to itself, directly or through others, terminates
        g = dict(fn.__globals__)
        cells = None if fn.__closure__ is None else tuple(types.CellType() for _ in fn.__closure__)
        new = types.FunctionType(_code(fn.__code__, where), g, fn.__name__, None, cells)
        _memo[id(fn)] = (fn, new)
        try:
            for name in fn.__code__.co_names:
                if name in g:
                    g[name] = _value(g[name], where)
            for cell, old in zip(cells or (), fn.__closure__ or (), strict=True):
                cell.cell_contents = _value(old.cell_contents, where)
        except BaseException:
            del _memo[id(fn)]  # no half-converted variant stays behind (a lost guard raises here)
            raise
        if fn.__defaults__:
            new.__defaults__ = tuple(_value(d, where) for d in fn.__defaults__)
        new.__kwdefaults__ = fn.__kwdefaults__
        new.__qualname__ = fn.__qualname__
        new.__module__ = fn.__module__
        new.__doc__ = fn.__doc__
        new.__wrapped_float64__ = fn
        register_jitable(new)
        return new
