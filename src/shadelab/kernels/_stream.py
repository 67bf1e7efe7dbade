"""Block stores for the evaluation kernels: a result written in whole 64-byte lines, optionally with
streaming (non-temporal) stores.

A plain store to a line that is not in the cache first reads the line (write-allocate): a 10⁶-pair
evaluation that reads 24 bytes a pair and writes 4 moves 32 bytes a pair, not 28. A streaming store
writes a whole line without reading it, as Dr.Jit's kernels store their results. LLVM's loop vectoriser
will not widen a ``!nontemporal`` scalar store whose alignment it cannot prove (a NumPy result is
16-byte aligned), so the kernels (:mod:`shadelab.kernels._codegen`) compute :data:`LINE` bytes of
results at a time into a local buffer and store the buffer here: one aligned vector store per line
where the block covers whole lines, element by element at the ends of a range.

The intrinsics work on raw pointers (``types.CPointer``: no reference counts in the loop; a pointer
indexes like a 1-D array in compiled code). Measured 2026-12-21 (AMD EPYC Zen 5, 2 threads, GGX
``channels=1`` on 10⁶ unit float32 pairs, in alternation with the single loop that came before): 1.10× and
1.11× it in two runs, plain whole-line stores 0.79–1.05×; against Mitsuba 3's kernel 1.04–1.47× in five
benchmark runs (docs/benchmarks.md).
"""
from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

#: the cache line: the unit of a streaming store
LINE = 64


def block(dtype) -> int:
    """Pairs per block of an evaluation kernel: one cache line of results of ``dtype``."""
    return LINE // np.dtype(dtype).itemsize


@intrinsic
def address(typingctx, arr):
    """The data pointer of a 1-D array."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        return context.make_array(sig.args[0])(context, builder, args[0]).data

    return types.CPointer(arr.dtype)(arr), codegen


@intrinsic(prefer_literal=True)
def local_buffer(typingctx, like, count):
    """A buffer of ``count`` (a constant) elements of ``like``'s dtype on the stack, 64-byte aligned: a
    pointer. In the function's entry block, so LLVM keeps it in registers or the L1 cache."""
    if not isinstance(count, types.IntegerLiteral):
        return None
    n = count.literal_value
    dtype = like.dtype

    def codegen(context, builder, sig, args):
        ty = context.get_data_type(dtype)
        arr = cgutils.alloca_once(builder, ir.ArrayType(ty, n))
        arr.align = LINE
        return builder.bitcast(arr, ty.as_pointer())

    return types.CPointer(dtype)(like, count), codegen


def _index(builder, value, ty):
    """An integer argument as a 64-bit index (sign- or zero-extended)."""
    i64 = ir.IntType(64)
    if value.type.width >= 64:
        return value
    return builder.sext(value, i64) if ty.signed else builder.zext(value, i64)


@intrinsic
def line_aligned(typingctx, ptr, index):
    """Whether ``ptr + index`` (elements) lies at the start of a cache line."""
    if not isinstance(ptr, types.CPointer) or not isinstance(index, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        i64 = ir.IntType(64)
        p = builder.ptrtoint(builder.gep(args[0], [_index(builder, args[1], sig.args[1])]), i64)
        return builder.icmp_unsigned("==", builder.and_(p, ir.Constant(i64, LINE - 1)), ir.Constant(i64, 0))

    return types.boolean(ptr, index), codegen


def _lines(nontemporal: bool):
    """An intrinsic ``(dst, index, src, count)`` that stores ``count`` elements (whole lines) from ``src``
    (a :func:`local_buffer`) at ``dst + index``, one vector of a line at a time: streaming stores
    (``dst + index`` line-aligned) or plain ones (any alignment)."""

    def typer(typingctx, dst, index, src, count):
        if not isinstance(dst, types.CPointer) or src != dst:
            return None

        def codegen(context, builder, sig, args):
            i64 = ir.IntType(64)
            elem = context.get_data_type(sig.args[0].dtype)
            size = context.get_abi_sizeof(elem)
            lanes = LINE // size
            vec = ir.VectorType(elem, lanes).as_pointer()
            base = builder.gep(args[0], [_index(builder, args[1], sig.args[1])])
            count = _index(builder, args[3], sig.args[3])
            pre = builder.block
            head = builder.append_basic_block("lines.head")
            body = builder.append_basic_block("lines.body")
            done = builder.append_basic_block("lines.done")
            builder.branch(head)
            builder.position_at_end(head)
            i = builder.phi(i64)
            i.add_incoming(ir.Constant(i64, 0), pre)
            builder.cbranch(builder.icmp_unsigned("<", i, count), body, done)
            builder.position_at_end(body)
            v = builder.load(builder.bitcast(builder.gep(args[2], [i]), vec), align=LINE)
            st = builder.store(v, builder.bitcast(builder.gep(base, [i]), vec), align=LINE if nontemporal else size)
            if nontemporal:
                st.set_metadata("nontemporal", builder.module.add_metadata([ir.Constant(ir.IntType(32), 1)]))
            i.add_incoming(builder.add(i, ir.Constant(i64, lanes)), body)
            builder.branch(head)
            builder.position_at_end(done)
            return context.get_dummy_value()

        return types.void(dst, index, src, count), codegen

    typer.__name__ = "stream_lines" if nontemporal else "store_lines"
    return intrinsic(typer)


#: whole lines from a local buffer as streaming stores (then :func:`store_fence` before another thread
#: reads them) / as plain stores
stream_lines = _lines(True)
store_lines = _lines(False)


@intrinsic
def store_fence(typingctx):
    """A full fence: the streaming stores before it are visible to every thread after it."""
    def codegen(context, builder, sig, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.void(), codegen


@njit(inline="always")
def put_lines(dst, start, src, count, stream):
    """``dst[start : start + count] = src[:count]``, whole lines: streaming stores with ``stream``
    (``dst + start`` line-aligned), plain vector stores without."""
    if stream:
        stream_lines(dst, start, src, count)
    else:
        store_lines(dst, start, src, count)


# The ends of a range: compiled once a process (and cached on disk) for every kernel, not inlined into
# each: less code in each kernel's compilation, and no vector code is needed there.

@njit(nogil=True, cache=True)
def first_line(ptr, lo, hi, per_pair):
    """The first pair index in [lo, hi) whose result (``per_pair`` elements a pair at ``ptr``) starts a
    cache line; ``lo`` if none does."""
    for t in range(lo, hi):
        if line_aligned(ptr, t * per_pair):
            return t
    return lo


@njit(nogil=True, cache=True)
def stage(dst, src, a0, a1, stride, width, soa):
    """Copy pairs a0..a1-1 (at most ``width``) of the three-component array at ``src`` into the
    ``width`` pairs of the buffer ``dst`` (the rest repeat pair a1 − 1): component arrays ``stride``
    apart in ``src`` and ``width`` apart in ``dst`` (``soa``), else rows of three."""
    for j in range(width):
        q = min(a0 + j, a1 - 1)
        for c in range(3):
            if soa:
                dst[j + c * width] = src[q + c * stride]
            else:
                dst[3 * j + c] = src[3 * q + c]


@njit(nogil=True, cache=True)
def put_elements(dst, start, src, count):
    """``dst[start : start + count] = src[:count]``, element by element."""
    for j in range(count):
        dst[start + j] = src[j]
