"""Vectorisable ``pow`` and ``exp`` for compiled formulas, through glibc's vector math library (libmvec).

Numba lowers ``x ** n`` to LLVM's ``llvm.pow`` intrinsic. LLVM can only vectorise a loop around it
if it knows a vector version of the function, which it learns from a *vector library*: Numba's
llvmlite has none configured (no SVML in the PyPI build, and LLVM 22 ignores
``-vector-library=LIBMVEC`` set through ``llvmlite.binding.set_option``). So each ``pow`` in a
vectorised loop is a scalar libm call: formula (5) shading with it runs at about 0.45× the C
reference, which uses libmvec's vector ``powf`` (docs/benchmarks.md).

:func:`power` is ``np.power`` on arrays (and on the op-counting tracer: one ``pow``). In compiled
code it is a call to ``shadelab_pow`` / ``shadelab_powf`` (bound to libm's ``pow`` / ``powf``)
whose declaration carries LLVM's ``vector-function-abi-variant`` attribute naming libmvec's 2-, 4-,
8- and 16-lane versions (``_ZGVbN2vv_pow`` … ``_ZGVeN16vv_powf``, the x86-64 vector function ABI).
The loop vectoriser then calls those on whole vectors of lanes. A weak global keeps the vector
declarations alive until the vectoriser runs.

Accuracy: glibc documents ≤ 4 ulp for the libmvec ``pow``/``powf`` (libm's scalar ``pow`` is < 1
ulp), i.e. ≤ 1e-15 relative in float64. Where libmvec is missing (non-glibc, non-x86-64), the
attribute is not attached and the call is plain scalar libm ``pow``.

Underflow: glibc's vector ``pow`` leaves its fast path for lanes whose result is tiny (``x**n`` for
``n = 1000`` and ``x < 0.7``), which made shading 1.8× slower at n = 1000 than at n = 1 (the C
reference's ``powf`` has the same slow path: 1.5×). The compiled :func:`power` therefore returns 0
where ``x**n < 2**-500`` (≈ 3e-151; float32: ``2**-100`` ≈ 8e-31) for ``n > 1``: ``x`` is clamped at
``2**(-500/n)`` (a per-exponent constant that LLVM hoists out of loops) and the result selected.
The absolute difference from ``np.power`` is below 3e-151 (float32: 8e-31).

:func:`exp` and :func:`exp2` are the same construction for ``np.exp`` and ``np.exp2`` in float64
(libmvec ``_ZGVdN4v_exp`` …, ≤ 4 ulp; exp2's vector versions need glibc ≥ 2.35, and only the variants
the library has are declared): Numba's ``np.exp`` is a scalar call inside a vector loop, and glibc's
vector versions also leave their fast path where the result underflows, so the compiled functions
return 0 for arguments below −700, i.e. results below 1e-304, and for exp2 below −1000.

In float32 they are inline code instead of a call: ``x = k·ln2 + r`` (Cody & Waite's two-part ln 2),
``e**r`` by its Taylor polynomial of degree 7 and ``2**k`` written into the exponent field, ≤ 1.3 ulp
measured (≤ 10 ulp, 6e-7, for x within 0.7 of overflow), 0 below −80 (exp) and −115 (exp2), inf past
overflow, NaN kept (tests/test_kernels.py). A call of libmvec's 16-lane ``expf`` saves and restores the
loop's vector registers around it: it took 42 % of the float32 Beckmann evaluation's time (perf,
2026-12-21, AMD EPYC Zen 5), where Dr.Jit inlines its own polynomial.

:func:`maximum` and :func:`minimum` are ``np.maximum`` and ``np.minimum``; compiled on two floats of one
type they are LLVM's ``llvm.maximum``/``llvm.minimum`` (with ``nsz``: NumPy's values, NaN propagating from
either operand, the sign of a zero tie free), which x86 lowers to one ``vmaxps``/``vminps`` when the other
operand is a constant, as in a guard's floor. Numba's own ``np.maximum`` tests for NaN, compares and blends
(four AVX-512 instructions a floor). Other argument types compile as ``np.maximum`` does.
"""

from __future__ import annotations

import math
import threading

import numpy as np

__all__ = ["power", "exp", "exp2", "maximum", "minimum", "LIBMVEC", "jit_setup"]


def _setup() -> str | None:
    import ctypes
    import ctypes.util
    import platform

    import llvmlite.binding as llvm

    libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    llvm.add_symbol("shadelab_pow", ctypes.cast(libm.pow, ctypes.c_void_p).value)
    llvm.add_symbol("shadelab_powf", ctypes.cast(libm.powf, ctypes.c_void_p).value)
    for fn in ("exp", "expf", "exp2", "exp2f"):
        llvm.add_symbol(f"shadelab_{fn}", ctypes.cast(getattr(libm, fn), ctypes.c_void_p).value)
    if platform.machine() not in ("x86_64", "AMD64"):
        return None
    name = ctypes.util.find_library("mvec")
    if name is None:
        return None
    try:
        llvm.load_library_permanently(name)
        mvec = ctypes.CDLL(name)
    except (RuntimeError, OSError):
        return None
    # keep only the vector variants this glibc has (exp2's arrived in glibc 2.35): LLVM would
    # otherwise emit calls to symbols that do not exist
    for key, variants in _VARIANTS.items():
        _VARIANTS[key] = [(w, v) for w, v in variants if hasattr(mvec, v)]
    return name


# x86-64 vector function ABI names: b = SSE (128 bit), d = AVX2 (256), e = AVX-512 (512)
_VARIANTS = {
    "shadelab_pow": [(2, "_ZGVbN2vv_pow"), (4, "_ZGVdN4vv_pow"), (8, "_ZGVeN8vv_pow")],
    "shadelab_powf": [(4, "_ZGVbN4vv_powf"), (8, "_ZGVdN8vv_powf"), (16, "_ZGVeN16vv_powf")],
    "shadelab_exp": [(2, "_ZGVbN2v_exp"), (4, "_ZGVdN4v_exp"), (8, "_ZGVeN8v_exp")],
    "shadelab_expf": [(4, "_ZGVbN4v_expf"), (8, "_ZGVdN8v_expf"), (16, "_ZGVeN16v_expf")],
    "shadelab_exp2": [(2, "_ZGVbN2v_exp2"), (4, "_ZGVdN4v_exp2"), (8, "_ZGVeN8v_exp2")],
    "shadelab_exp2f": [(4, "_ZGVbN4v_exp2f"), (8, "_ZGVdN8v_exp2f"), (16, "_ZGVeN16v_exp2f")],
}


_jit_lock = threading.Lock()
_jit_done = False


def jit_setup() -> None:
    """Bind the libm symbols and install the Numba overloads of :func:`power`, :func:`exp` and
    :func:`exp2` (once; called by :func:`shadelab.mathops.jit_ready`). Until then this module
    imports neither llvmlite nor Numba, so ``import shadelab`` and the NumPy path stay light."""
    global LIBMVEC, _jit_done
    with _jit_lock:
        if _jit_done:
            return
        LIBMVEC = _setup()
        _install_overloads()
        _jit_done = True


def __getattr__(name: str):
    # LIBMVEC is known once the symbols are bound: reading it binds them
    if name == "LIBMVEC":
        jit_setup()
        return globals()["LIBMVEC"]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def power(x, n):
    """``x ** n`` (``np.power``); compiled: libm ``pow`` that LLVM may vectorise with libmvec, results
    below 2**-500 (float32: 2**-100) flushed to 0 for ``n > 1``."""
    return np.power(x, n)


def exp(x):
    """``e ** x`` (``np.exp``); compiled: libm ``exp`` that LLVM may vectorise with libmvec (float32:
    inline), 0 for x < −700 (float32: x < −80)."""
    return np.exp(x)


def exp2(x):
    """``2 ** x`` (``np.exp2``); compiled: libm ``exp2`` that LLVM may vectorise with libmvec (float32:
    inline), 0 for x < −1000 (float32: x < −115)."""
    return np.exp2(x)


def maximum(x, y):
    """``np.maximum`` (NaN propagates); compiled, on two floats of one type: LLVM's ``llvm.maximum``,
    one ``vmaxps`` where the other operand is a constant (see the module notes)."""
    return np.maximum(x, y)


def minimum(x, y):
    """``np.minimum`` (NaN propagates); compiled, on two floats of one type: LLVM's ``llvm.minimum``."""
    return np.minimum(x, y)


def _install_overloads() -> None:
    """The Numba side: vector-callable libm declarations, intrinsics and the overloads."""
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic, overload, register_jitable

    class _FnAttrs(ir.values.FunctionAttributes):
        """Function attributes that also accept LLVM string attributes (``"key"="value"``)."""

        def add(self, name):
            set.add(self, name)

    def _declare(module: ir.Module, name: str, ty: ir.Type, arity: int = 2) -> ir.Function:
        fn = cgutils.get_or_insert_function(module, ir.FunctionType(ty, [ty] * arity), name)
        if isinstance(fn.attributes, _FnAttrs):
            return fn  # already declared in this module
        attrs = _FnAttrs()
        for a in ("nounwind", "willreturn", "memory(none)"):
            attrs.add(a)
        variants = _VARIANTS[name] if LIBMVEC is not None else []
        if variants:
            attrs.add('"vector-function-abi-variant"="'
                      + ",".join(f"_ZGV_LLVM_N{w}{'v' * arity}_{name}({v})" for w, v in variants) + '"')
            ptr = ir.PointerType(ir.IntType(8))
            fns = []
            for w, v in variants:
                vt = ir.VectorType(ty, w)
                fns.append(cgutils.get_or_insert_function(module, ir.FunctionType(vt, [vt] * arity), v))
            # keep the vector declarations referenced until the loop vectoriser has run
            keep = ir.GlobalVariable(module, ir.ArrayType(ptr, len(fns)), f"{name}_vector_variants")
            keep.linkage = "weak_odr"
            keep.global_constant = True
            keep.initializer = ir.Constant(ir.ArrayType(ptr, len(fns)), [f.bitcast(ptr) for f in fns])
        fn.attributes = attrs
        return fn

    @intrinsic
    def _vpow(typingctx, x, y):
        if not (isinstance(x, types.Float) and x == y):
            return None

        def codegen(context, builder, signature, args):
            if signature.return_type == types.float32:
                fn = _declare(builder.module, "shadelab_powf", ir.FloatType())
            else:
                fn = _declare(builder.module, "shadelab_pow", ir.DoubleType())
            return builder.call(fn, args)

        return x(x, y), codegen

    @overload(power)
    def _power_numba(x, n):
        if not (isinstance(x, types.Number) and isinstance(n, types.Number)):
            return None
        if x == types.float32 and n == types.float32:

            def power_f32(x, n):
                # results below 2**-100 are returned as 0 (see the module docstring: underflow slow path)
                lo = np.exp2(np.float32(-100.0) / n) if n > np.float32(1.0) else np.float32(0.0)
                r = _vpow(maximum(x, lo), n)
                return np.float32(0.0) if x < lo else r

            return power_f32

        def power_f64(x, n):
            x = np.float64(x)
            n = np.float64(n)
            # results below 2**-500 are returned as 0 (see the module docstring: underflow slow path)
            lo = np.exp2(-500.0 / n) if n > 1.0 else 0.0
            r = _vpow(maximum(x, lo), n)
            return 0.0 if x < lo else r

        return power_f64

    def _unary_call(name: str):
        """An intrinsic calling libm's ``name`` / ``namef`` (float64 / float32) with its vector variants."""

        @intrinsic
        def call(typingctx, x):
            if not isinstance(x, types.Float):
                return None

            def codegen(context, builder, signature, args):
                if signature.return_type == types.float32:
                    fn = _declare(builder.module, f"shadelab_{name}f", ir.FloatType(), 1)
                else:
                    fn = _declare(builder.module, f"shadelab_{name}", ir.DoubleType(), 1)
                return builder.call(fn, args)

            return x(x), codegen

        return call

    @intrinsic
    def _pow2_f32(typingctx, k):
        """``2**k`` for an int32 ``k`` in [−126, 127]: ``k + 127`` written into a float32's exponent field."""
        if k != types.int32:
            return None

        def codegen(context, builder, signature, args):
            i32 = ir.IntType(32)
            bits = builder.shl(builder.add(args[0], ir.Constant(i32, 127)), ir.Constant(i32, 23))
            return builder.bitcast(bits, ir.FloatType())

        return types.float32(types.int32), codegen

    f32 = np.float32
    c0, c1, c2, c3, c4, c5, c6, c7 = (f32(1.0 / math.factorial(k)) for k in range(8))
    half, kmin, kmax, zero = f32(0.5), f32(-126.0), f32(127.0), f32(0.0)
    log2e, ln2 = f32(1.0 / np.log(2.0)), f32(np.log(2.0))
    # Cody & Waite's split of ln 2 (Cody & Waite 1980): ln2_hi = 355/512 has 9 significant bits, so
    # k·ln2_hi is exact for the |k| ≤ 127 here and x − k·ln2_hi loses nothing
    ln2_hi, ln2_lo = f32(355.0 / 512.0), f32(np.log(2.0) - 355.0 / 512.0)

    @register_jitable
    def _exp_reduced_f32(r, k, x, lo):
        """``e**r · 2**k`` (``r`` within ±ln2/2 but for the clamped ends; ``k`` integral), 0 where
        ``x < lo``, NaN where ``x`` is NaN: e**r by its Taylor polynomial of degree 7 (remainder
        ≤ 0.347⁸/8! ≈ 5e-9 relative), 2**k by the exponent field."""
        p = ((((((c7 * r + c6) * r + c5) * r + c4) * r + c3) * r + c2) * r + c1) * r + c0
        v = p * _pow2_f32(np.int32(k))
        v = zero if x < lo else v
        return x if x != x else v

    def exp_f32(x):
        # x = k·ln2 + r, k = round(x / ln2) within float32's exponents (beyond, r grows and the product
        # overflows to inf as e**x does)
        k = minimum(maximum(np.floor(x * log2e + half), kmin), kmax)
        return _exp_reduced_f32((x - k * ln2_hi) - k * ln2_lo, k, x, f32(-80.0))

    def exp2_f32(x):
        k = minimum(maximum(np.floor(x + half), kmin), kmax)
        return _exp_reduced_f32((x - k) * ln2, k, x, f32(-115.0))

    def _overload_exp(py_fn, name: str, lo64: float, impl_f32) -> None:
        """Compiled ``py_fn``: ``impl_f32`` in float32 (inline); in float64 the vector-callable libm
        ``name``, 0 for arguments below ``lo64``."""
        vcall = _unary_call(name)

        @overload(py_fn)
        def impl(x):
            if not isinstance(x, types.Number):
                return None
            if x == types.float32:
                return impl_f32

            def flushed_f64(x):
                x = np.float64(x)
                r = vcall(maximum(x, lo64))
                return 0.0 if x < lo64 else r

            return flushed_f64

    def _overload_minmax(py_fn, name: str, np_fn) -> None:
        """Compiled ``py_fn``: ``llvm.<name>`` with no-signed-zeros on two floats of one type, else
        ``np_fn`` as Numba compiles it."""

        @intrinsic
        def call(typingctx, x, y):
            if not (isinstance(x, types.Float) and x == y):
                return None

            def codegen(context, builder, signature, args):
                ty = args[0].type
                fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ty, [ty, ty]),
                                                    f"llvm.{name}.{'f32' if ty == ir.FloatType() else 'f64'}")
                return builder.call(fn, args, fastmath=("nsz",))

            return x(x, y), codegen

        @overload(py_fn)
        def impl(x, y):
            if isinstance(x, types.Float) and x == y:
                return lambda x, y: call(x, y)
            if isinstance(x, types.Number) and isinstance(y, types.Number):
                return lambda x, y: np_fn(x, y)
            return None

    _overload_minmax(maximum, "maximum", np.maximum)
    _overload_minmax(minimum, "minimum", np.minimum)

    _overload_exp(exp, "exp", -700.0, exp_f32)
    _overload_exp(exp2, "exp2", -1000.0, exp2_f32)
