"""Source generation and caching of the fused kernels.

Why generated modules
---------------------
A model's formula is a closure built from its options (``ModelFamily.build``). Numba 0.68 cannot
cache (``cache=True``) a kernel that captures a closure or receives a formula as a first-class
function argument across processes: the cache index is keyed by the kernel's own source file, and a
dispatcher-typed argument is specialised on the dispatcher *object*, which a new process does not
have. So each (family, options, grey-parameter mask) gets a small module file of its own, written
once to the kernel cache directory. The module obtains the formula from the registry at import
(``get_family(name).formula(options)``: the very function object the NumPy path uses, never a copy)
and defines module-level ``@njit(cache=True)`` kernels that call it by a global name. Numba then
caches the machine code next to that file (``__pycache__``), and a second process loads it instead
of compiling.

The file name carries a digest of the shadelab sources and of the module that defines the family,
so an edited formula gets a new file (Numba's own cache does not notice edits in *called*
functions).

Frame and light passes
----------------------
A model's module holds its formula's loops: the evaluation kernels and, for shading, the *light
passes* (``pass1``, ``pass1_f32``, ``pass2_f32``: the formula over one tile of points for one or two
lights), compiled on first use as C callbacks (:func:`light_pass`). Everything around them — tiles,
loads and normalisations, light directions and weights, stores — is the *frame*, generated once into
a module of its own (:func:`frame_module`, its name a digest of the shadelab sources) and compiled
once per machine: its ``lpass`` argument has one Numba type for every pass of a precision (a
first-class function type), so one compiled frame serves every model. Before, each model compiled its
own copy of the frame: ≈ 1.5 s of the 2.3 s Lambert took.

Precision
---------
The formulas are written with Python float literals (``0.0``, ``TINY``, ``np.pi``), which Numba types
as float64, so on float32 inputs a formula would mix float32 and float64 (LLVM: "floating point
conversion changes vector width"; measured: such a float32 GGX evaluation ran at 0.4× the float64
one). The float64 kernels (``pass1``, ``eval_fcos``) run the registry's formula; the float32 kernels
(``pass1_f32``, ``pass2_f32``, ``eval_fcos_f32``) run its float32 variant (:mod:`shadelab.kernels._f32`), float32
arithmetic throughout, 8 lanes per AVX2 vector. Their error is float32 evaluation: ≤ 1e-4 relative
for the registry's models at their defaults, growing with the sharpness of a lobe (see
:mod:`shadelab.kernels._f32`).

Grey parameters
---------------
A parameter whose value is the same on the three channels (an exponent, a roughness) is read from
channel 0 for all three channel evaluations. After inlining, every sub-expression that depends only
on the geometry and on grey parameters (``N·H``, ``pow(N·H, n)``, a GGX ``D``…) is then identical in
the three channel evaluations, and LLVM computes it once (common-subexpression elimination). Which
parameters are grey is part of the key, so the generated code stays exact for any values. A parameter the
formula does not read with the model's options (the ambient ``ka``, another Fresnel form's indices:
``ModelFamily.unread_params``) counts as grey.

Affine parameters
-----------------
Where the one coloured parameter is one the formula is affine in (``ModelFamily.affine``: kd, the
diffuse colour, beside grey lobes; a registry-wide test checks each declaration), the formula is
evaluated at 0 and at 1 of it and each channel is ``f(0) + v·(f(1) − f(0))`` (:func:`affine_channel`):
two inlined copies of the formula instead of three, the same values up to rounding (1e-14 against the
reference). Measured 2026-12-21 (AMD EPYC): the report's 21 kernels compile in 32 s instead of 36 s one
after another; the shading time is unchanged (LLVM had merged the copies' grey arithmetic already).
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import importlib.util
import inspect
import marshal
import os
import re
import shutil
import sys
import tempfile
import threading
import types
import warnings
from pathlib import Path

import shadelab
from shadelab.kernels import _stream, _sweep
from shadelab.kernels._tiles import light_tile_source

#: the tile buffers, one block of TILE each: point, unit normal, unit view direction, RGB sums, and for
#: each of the two lights shaded together the unit light direction and the weight (attenuation ×
#: visibility)
BUFFERS = ("px", "py", "pz", "nx", "ny", "nz", "vx", "vy", "vz", "r", "g", "b",
           "ax", "ay", "az", "aw", "bx", "by", "bz", "bw")


def cache_bytes(level: int, default: int) -> int:
    """This CPU's data cache of ``level`` in bytes (Linux: ``/sys/devices/system/cpu/cpu0/cache``),
    ``default`` where the system does not say."""
    for index in sorted(Path("/sys/devices/system/cpu/cpu0/cache").glob("index*")):
        try:
            lv = (index / "level").read_text().strip()
            kind = (index / "type").read_text().strip()
            size = (index / "size").read_text().strip().upper()
        except OSError:
            continue
        if lv == str(level) and kind in ("Data", "Unified"):
            scale = {"K": 1024, "M": 1024 * 1024}.get(size[-1:], 1)
            digits = size.rstrip("KM")
            if digits.isdigit():
                return int(digits) * scale
    return default


def _l1d_bytes() -> int:
    """This CPU's L1 data cache in bytes, 32 KiB where the system does not say."""
    return cache_bytes(1, 32 * 1024)


#: bytes of a tile's 20 buffers (:func:`tile_points`)
TILE_BYTES = 10 * 1024


def tile_points(itemsize: int, l1: int | None = None) -> int:
    """Points per tile for ``itemsize``-byte floats: the largest power of two from 32 whose 20 SoA
    buffers take at most :data:`TILE_BYTES` and 85 % of the L1 data cache (``l1`` bytes, default this
    CPU's): float32 128 points, float64 64.

    Short tiles because the tile pass's loads of P and N come from memory: profiled (perf) on Zen 5,
    1080p, the samples sat on those loads, which in a long tile run ahead of the hardware prefetchers and
    wait, where a short tile's next inputs arrive while its lights are shaded. Measured 2026-12-21 (AMD
    EPYC Zen 5, one thread, 1080p float32, 4 point lights; C reference 3.3 ms without a specular power,
    9.0 ms with Lyon's γ = 16): no specular power 5.8 / 5.2 / 3.9 / 5.3 / 7.1 / 7.9 ms at 32 / 64 / 128 /
    256 / 512 / 1024 points; Lyon 7.7 / 7.4 / 8.0 / 10.1 ms at 64 / 128 / 256 / 512; exact pow 27 against
    31 ms, GGX 7.8 against 10.2 ms, Cook–Torrance 15.7 against 22.8 ms at 128 against 512; float64 Lyon
    17.5 ms at 64 points, 22.2 ms at 256. (Until then 512 and 256 points measured best: each light of a
    tile then cost seven atomic reference counts, see :mod:`shadelab.kernels._tiles`, a fixed cost per
    tile that long tiles hid.)"""
    budget = min(TILE_BYTES, 0.85 * (l1 or _l1d_bytes()))
    t = 32
    while t < 4096 and len(BUFFERS) * itemsize * 2 * t <= budget:
        t *= 2
    return t


#: Points per tile of the float64 kernels, and of the float32 ones (:func:`tile_points`)
TILE = tile_points(8)
TILE_F32 = tile_points(4)

#: Fast-math flags of the kernels (LLVM instruction flags). Deliberately a subset:
#:  - ``contract`` (fuse a·b + c into an FMA) and ``afn`` (approximate math functions allowed)
#:    change results by a few ulp, which the 1e-12 relative tolerance against the NumPy reference
#:    absorbs;
#:  - ``nnan``, ``ninf`` and ``nsz`` are NOT set: the guards of the formulas compare against 0
#:    (``select(nl > 0, …)``), clamp with ``np.maximum`` and floor denominators at TINY, and must
#:    keep their IEEE meaning where an input is NaN, ±0 or inf;
#:  - ``reassoc`` and ``arcp`` are not set: they would let LLVM reorder the sum over lights and
#:    replace divisions by reciprocals, i.e. results that differ from the reference for no gain
#:    here (there is no reduction across pixels to vectorise).
FASTMATH = frozenset({"contract", "afn"})

#: Fast-math flags of the float32 kernels: :data:`FASTMATH` and ``arcp``, which lets LLVM replace
#: ``1 / sqrt(d²)`` (the light and view directions) by the hardware reciprocal square root with one
#: Newton step, and ``a / b`` by ``a · rcp(b)`` refined, as GCC's ``-ffast-math`` does for the C
#: reference: ≈ 2 ulp instead of 0.5, far inside the float32 kernels' stated 1e-4, and the same
#: bits for any thread count. The guards keep their meaning: they floor the operand before the
#: reciprocal (``1 / sqrt(max(d², TINY))``, ``x / max(d, TINY)``), and ``nnan``/``ninf``/``nsz``
#: stay off. Not in float64, where the reference is 1e-12 and no double estimate is that close.
FASTMATH_F32 = FASTMATH | {"arcp"}

_lock = threading.Lock()


def cache_dir() -> Path:
    """Where generated kernel modules (and Numba's cached machine code) live.

    ``$SHADELAB_KERNEL_CACHE`` if set, else ``$XDG_CACHE_HOME/shadelab/kernels`` (default
    ``~/.cache/shadelab/kernels``).
    """
    env = os.environ.get("SHADELAB_KERNEL_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "shadelab" / "kernels"


class KernelCacheError(RuntimeError):
    """A kernel cannot be keyed to its sources (a source file that cannot be read)."""


def _read_source(path: Path) -> bytes:
    """The bytes of one source file the kernels are made of; a file that cannot be read is an error,
    never an empty digest part (that would let an edited formula reuse a stale kernel)."""
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise KernelCacheError(f"kernel cache: cannot read the formula source {path} ({e.strerror or e}); "
                               "a kernel cannot be keyed to sources it cannot read") from None


@functools.cache
def _package_digest() -> str:
    """Digest of the sources formulas are made of (an edited formula changes the generated file name)."""
    root = Path(shadelab.__file__).resolve().parent
    h = hashlib.sha256(shadelab.__version__.encode())
    files = [root / "geometry.py", root / "mathops.py", root / "vecmath.py", root / "illumination" / "lights.py"]
    for sub in ("models", "terms", "kernels"):
        files += (root / sub).rglob("*.py")
    for path in sorted(set(files)):
        h.update(str(path.relative_to(root)).encode())
        h.update(_read_source(path))
    # the machine code calls the vector functions this glibc has (a cache shared with another glibc
    # must not load calls to symbols that do not exist there)
    from shadelab import vecmath

    h.update(repr((vecmath.LIBMVEC, sorted(vecmath._VARIANTS.items()))).encode())
    return h.hexdigest()


def _imported_modules(module) -> set[str]:
    """Names of the modules ``module``'s globals come from: imported modules and the defining modules
    of imported functions, classes and formula objects (``from shadelab.terms import d_ggx``)."""
    names = set()
    for value in vars(module).values():
        if isinstance(value, types.ModuleType):
            names.add(value.__name__)
        else:
            owner = getattr(value, "__module__", None)
            if isinstance(owner, str) and (inspect.isfunction(value) or inspect.isclass(value)):
                names.add(owner)
    return names


def _is_shadelab(name: str, extra: str) -> bool:
    return name == "shadelab" or name.startswith("shadelab.") or name == extra


def _outside_formula(f) -> bool:
    """A ``@formula`` defined outside shadelab (a notebook's power): digested by its code."""
    return getattr(f, "__shadelab_formula__", False) and not _is_shadelab(f.__module__ or "", "")


def _code_fingerprint(code, h) -> None:
    """Feed a code object (bytecode, names, constants, nested code) into the hash ``h``: what a
    formula computes, also when it has no source file (``python -c``, a notebook cell)."""
    h.update(code.co_code)
    h.update(repr((code.co_names, code.co_varnames, code.co_freevars)).encode())
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            _code_fingerprint(c, h)
        else:
            h.update(repr(c).encode())


def _formula_functions(fn, extra: str) -> tuple[set[str], list]:
    """What a formula reaches: itself, its closure values and the globals its code names, recursively
    (a term chosen by an option through a table such as ``SPEC_POWERS``). Returns the modules of the
    shadelab functions and of the family's own module ``extra``, and the ``@formula`` functions
    defined elsewhere (followed too; their code is digested, not their module)."""
    names, outside, seen, todo = set(), [], set(), [fn]
    while todo:
        f = todo.pop()
        if not inspect.isfunction(f) or id(f) in seen:
            continue
        if not (_is_shadelab(f.__module__ or "", extra) or _outside_formula(f)):
            continue
        seen.add(id(f))
        if _outside_formula(f) and f.__module__ != extra:
            outside.append(f)
        else:
            names.add(f.__module__)
        codes = [f.__code__]
        while codes:  # names used by nested code objects (lambdas, comprehensions) too
            code = codes.pop()
            codes += [c for c in code.co_consts if isinstance(c, types.CodeType)]
            todo += [f.__globals__[n] for n in code.co_names if n in f.__globals__]
        todo += [c.cell_contents for c in f.__closure__ or () if c.cell_contents is not None]
    return names, outside


def _formula_modules(fn, extra: str) -> set[str]:
    return _formula_functions(fn, extra)[0]


def family_sources(family, formula=None) -> list[tuple[str, str]]:
    """``(module name, source file)`` of the module defining ``family.build``, of the modules of the
    functions ``formula`` reaches, and of every shadelab module these import, transitively (sorted by
    name): the sources a kernel of ``family`` depends on.

    A family defined outside shadelab contributes its own module and, through its imports, the
    shadelab modules it uses. A module without a source file raises :class:`KernelCacheError`.
    """
    start = getattr(family.build, "__module__", None)
    if start not in sys.modules:
        raise KernelCacheError(f"kernel cache: the module of {family.name!r} ({start!r}) is not loaded")
    seen: dict[str, str] = {}
    todo = [start, *sorted(_formula_modules(formula, start) if formula is not None else ())]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        module = sys.modules.get(name)
        if module is None:
            continue  # a name a global reports without a loaded module (a C type's module)
        try:
            path = inspect.getsourcefile(module)
        except TypeError:  # a built-in module
            path = None
        if path is None:
            raise KernelCacheError(f"kernel cache: no source file for module {name!r} "
                                   f"(used by the formula of {family.name!r})")
        seen[name] = path
        todo += [m for m in _imported_modules(module) if _is_shadelab(m, "")]
    return sorted(seen.items())


#: id(formula) -> (family name, formula, digest): sources are read once per formula and process
_family_digests: dict[int, tuple[str, object, str]] = {}


def _family_digest(family, formula=None) -> str:
    """Digest of the module defining ``family.build``, of the modules ``formula`` reaches and of every
    shadelab module they import, transitively (:func:`family_sources`): an edited term module changes
    the kernel's file name. Read once per formula and process, like :func:`_package_digest`."""
    hit = _family_digests.get(id(formula))
    if hit is not None and hit[0] == family.name and hit[1] is formula:
        return hit[2]
    h = hashlib.sha256()
    for name, path in family_sources(family, formula):
        h.update(name.encode())
        h.update(b"\0")
        h.update(_read_source(Path(path)))
        h.update(b"\0")
    start = getattr(family.build, "__module__", "")
    for f in sorted(_formula_functions(formula, start)[1] if formula is not None else (),
                    key=lambda f: (f.__module__ or "", f.__qualname__)):
        h.update(f"{f.__module__}.{f.__qualname__}".encode())
        _code_fingerprint(f.__code__, h)
        # the numbers it reads from its closure and globals (coefficients chosen at definition)
        values = [c.cell_contents for c in f.__closure__ or ()]
        values += [f.__globals__.get(n) for n in f.__code__.co_names]
        h.update(repr([v for v in values if isinstance(v, (int, float, tuple, str))]).encode())
    digest = h.hexdigest()
    _family_digests[id(formula)] = (family.name, formula, digest)
    return digest


def affine_channel(family, grey: tuple[bool, ...]) -> int | None:
    """The position of the one parameter that differs between the colour channels, where the formula is
    affine in it (``ModelFamily.affine``: a coloured kd beside a grey lobe), else None. The kernels then
    evaluate the formula at 0 and at 1 of it and form each channel as ``f(0) + v·(f(1) − f(0))``: two
    evaluations a light instead of three (the same values up to rounding, tested against the
    reference)."""
    coloured = [k for k, g in enumerate(grey) if not g]
    if len(coloured) == 1 and family.params[coloured[0]].name in family.affine:
        return coloured[0]
    return None


def _kernel_source(sfx: str, ft: str, n_params: int, grey: tuple[bool, ...], affine: int | None = None) -> str:
    """Source of a model's light passes and evaluation kernels of one precision: ``ft`` the float type
    name ("f64"/"f32"), ``sfx`` the suffix of the formula names (the float32 variants of
    :mod:`shadelab.kernels._f32`); ``affine``: see :func:`affine_channel`. The passes are plain functions
    here, compiled on first use as C callbacks (:func:`light_pass`) for the shared shade loops
    (:func:`_frame_source`)."""

    # Grey parameters are read into locals before the loops: a load from ``params`` inside a loop
    # could alias the stores to the buffers as far as LLVM knows, so it would stay in the loop, and
    # with it everything computed from the parameter (such as the underflow bound of vecmath.power).
    # Per-channel parameters stay loads in the loop (measured: hoisting them too made formula (5)
    # 1.4× slower, the loop then keeps more values live across iterations).
    used = sorted({(0, k) for k in range(n_params) if grey[k]}
                  | ({(c, affine) for c in range(3)} if affine is not None else set())) or [(0, 0)]
    load_params = "\n".join(f"    p{c}_{k} = {ft}(params[{c}, {k}])" for c, k in used)

    def par(c: int) -> str:
        if n_params == 0:
            return "(p0_0,)"
        items = [f"p0_{k}" if grey[k] else f"{ft}(params[{c}, {k}])" for k in range(n_params)]
        return "(" + ", ".join(items) + ("," if n_params == 1 else "") + ")"

    # One formula call per channel; channels whose parameters are all grey share one call (less code
    # to compile: compilation is mostly Numba's work on each inlined copy of the formula; LLVM would
    # merge the identical calls anyway, but not their vector-library calls). A grey parameter is the
    # same local in every channel, so LLVM computes what depends only on it once.
    p0, p1, p2 = par(0), par(1), par(2)

    def at(value: str) -> str:
        """The parameter tuple with the affine parameter set to ``value`` (the others grey)."""
        items = [value if k == affine else f"p0_{k}" for k in range(n_params)]
        return "(" + ", ".join(items) + ("," if n_params == 1 else "") + ")"

    def channels(f: str, light: str) -> list[str]:
        """The three channels' values ``{f}0 {f}1 {f}2`` of the formula for the light direction ``light``."""
        call = f"fcos{sfx}(nx, ny, nz, {light}, vx, vy, vz, {{}})"
        if affine is not None:  # f(v) = f(0) + v·(f(1) − f(0)), v the affine parameter of each channel
            return [f"{f}z = {call.format(at(f'ZERO{sfx}'))}", f"{f}d = {call.format(at(f'ONE{sfx}'))} - {f}z",
                    *(f"{f}{c} = {f}z + p{c}_{affine} * {f}d" for c in range(3))]
        return [f"{f}0 = {call.format(p0)}",
                f"{f}1 = {f}0" if p1 == p0 else f"{f}1 = {call.format(p1)}",
                f"{f}2 = {f}0" if p2 == p0 else (f"{f}2 = {f}1" if p2 == p1 else f"{f}2 = {call.format(p2)}")]

    def indent(lines, n):
        return "\n".join(" " * n + line for line in lines)

    point_loads = ["nx = buf[O_NX + i]", "ny = buf[O_NY + i]", "nz = buf[O_NZ + i]",
                   "vx = buf[O_VX + i]", "vy = buf[O_VY + i]", "vz = buf[O_VZ + i]"]

    def light_pass(slots: str) -> str:
        """The formula's loop over a tile for the lights in ``slots`` ("ab": two lights shaded together,
        "a": one), adding each light's ``intensity × weight × fcos`` to the sums, light a before light b
        (the order of the sum over lights is the reference's). ``cnt = min(cnt, TILE)``: with the
        bound known, LLVM proves the constant-offset buffers apart and vectorises without checks."""
        lines = [*point_loads]
        for sl in slots:
            lines += [f"{sl}x = buf[O_{sl.upper()}X + i]", f"{sl}y = buf[O_{sl.upper()}Y + i]",
                      f"{sl}z = buf[O_{sl.upper()}Z + i]", f"w{sl} = buf[O_{sl.upper()}W + i]"]
        for sl in slots:
            lines += channels(f"f{sl}", f"{sl}x, {sl}y, {sl}z")
        for c, (ch, rgb) in enumerate((("R", "r"), ("G", "g"), ("B", "b"))):
            terms = " + ".join(f"i{sl}{rgb} * w{sl} * f{sl}{c}" for sl in slots)
            lines.append(f"buf[O_{ch} + i] = buf[O_{ch} + i] + {terms}")
        intensities = "".join(f", i{sl}r, i{sl}g, i{sl}b" for sl in slots)
        text = f'''
def {PASSES[len(slots)]}{sfx}(buf, cnt{intensities}, params):
    """The formula for {"two lights" if len(slots) == 2 else "one light"} at the cnt points of a tile ({ft}): adds
    intensity × weight × fcos to the tile's sums (a C callback of the shade loops, :func:`light_pass`)."""
    cnt = min(cnt, TILE)
{load_params}
    for i in range(cnt):
{indent(lines, 8)}
'''
        # the float32 passes' tile size and buffer offsets are their own (TILE_f32, O_PX_f32 …)
        return re.sub(r"\b(TILE|O_[A-Z]+)\b", rf"\1{sfx}", text) if sfx else text

    def load(arr, names, normalise, o1, o2):
        comps = f"{ft}({arr}[k]), {ft}({arr}[k + {o1}]), {ft}({arr}[k + {o2}])"
        if normalise:
            return [f"{names} = normalize3{sfx}({comps})"]
        return [f"{names} = {comps}"]

    def eval_kernel(n_uniform: bool, unit: bool, divide: bool, soa: bool, mono: bool) -> str:
        """One evaluation kernel (see :func:`eval_name`) in blocks of one cache line of results
        (:mod:`shadelab.kernels._stream`): each block one branch-free loop of the formula into a local
        buffer, stored from it as whole lines. The range's pairs before its first line-aligned result and
        after its last whole block are computed by the same loop on a local copy of them (the missing
        pairs of the block repeat an edge pair), so every pair goes through the same vector code: the
        bits do not depend on where the ranges of a split fall."""
        W = f"BLOCK{sfx}"
        arrays = ("L", "V") if n_uniform else ("N", "L", "V")
        # the whole blocks read the arrays at pair a0, an end their copy (SoA: components W apart)
        whole = [f"{a}q = {a}p" for a in arrays] + ["base = np.uint64(a0)" if soa else "base = U3 * np.uint64(a0)"]
        end = [f"{a}q = {a}s" for a in arrays] + ["base = U0"]
        if soa:
            whole += ["s1 = S1", "s2 = S2"]
            end += [f"s1 = np.uint64({W})", f"s2 = np.uint64(2 * {W})"]
        copy = [f"stage({a}s, {a}p, a0, a1, n3, {W}, {soa})" for a in arrays]
        o1, o2 = ("s1", "s2") if soa else ("U1", "U2")
        lines = ["k = base + np.uint64(j)" if soa else "k = base + U3 * np.uint64(j)"]
        lines += ["nx = ux", "ny = uy", "nz = uz"] if n_uniform else load("Nq", "nx, ny, nz", not unit, o1, o2)
        lines += load("Lq", "lx, ly, lz", not unit, o1, o2) + load("Vq", "vx, vy, vz", not unit, o1, o2)
        lines += channels("f", "lx, ly, lz")
        if divide:
            lines += [
                "# f = fcos / cos(theta_i); guard: undefined at and below the horizon, where f is 0",
                f"nl = dot3{sfx}(nx, ny, nz, lx, ly, lz)",
                f"den = maximum(nl, TINY{sfx})",
                *(f"f{c} = select(nl > TINY{sfx}, f{c} / den, ZERO{sfx})" for c in range(1 if mono else 3))]
        # the result: per the elements a pair, streams (offset, buffer) and the buffer's elements
        if mono:
            per, streams, size = 1, [("", "R")], W
            lines += ["R[j] = f0"]
        elif soa:
            per, streams, size = 1, [("", "R0"), (" + n3", "R1"), (" + n3 + n3", "R2")], W
            lines += ["R0[j] = f0", "R1[j] = f1", "R2[j] = f2"]
        else:
            per, streams, size = 3, [("", "R")], f"STAGE{sfx}"
            lines += ["R[3 * j] = f0", "R[3 * j + 1] = f1", "R[3 * j + 2] = f2"]
        at = "b" if per == 1 else "3 * b"
        buffers = [f"{a}s = local_buffer({a}, STAGE{sfx})" for a in arrays]
        buffers += [f"{r} = local_buffer(out, {size})" for _, r in streams]
        nts = [f"nt{c} = stream and line_aligned(Op, {'g' if per == 1 else '3 * g'}{off})"
               for c, (off, _) in enumerate(streams)]
        whole_puts = [f"put_lines(Op, {at}{off}, {r}, {size}, nt{c})" for c, (off, r) in enumerate(streams)]
        count = "a1 - a0" if per == 1 else "3 * (a1 - a0)"
        end_puts = [f"put_elements(Op, {at}{off}, {r}, {count})" for off, r in streams]
        what = "f = fcos / N·L" if divide else "fcos"
        layout = ("components one after another (x of every pair, then y, then z)" if soa
                  else "(pairs, 3) rows")
        result = "; the result one channel a pair (a grey model: its three are the same)" if mono else ""
        name = eval_name(n_uniform, unit, divide, soa, mono) + sfx
        return f"""
@_lazy(_JIT{sfx})
def {name}(N, L, V, params, out, k0, k1, stream):
    \"\"\"{what} on direction pairs k0..k1-1 ({ft}); arrays flat, {layout}; N {"one vector (3,)" if n_uniform
    else "one per pair"}{", every direction unit length already" if unit else ""}{result}; ``stream``: the
    result's whole lines as streaming stores.\"\"\"
{load_params}
    n3 = L.shape[0] // 3
    S1 = np.uint64(n3)
    S2 = S1 + S1
    ux, uy, uz = normalize3{sfx}({ft}(N[0]), {ft}(N[1]), {ft}(N[2]))
    {", ".join(a + "p" for a in arrays)}, Op = {", ".join(f"address({a})" for a in arrays)}, address(out)
{indent(buffers, 4)}
    g = first_line(Op, k0, min(k0 + {W}, k1), {per})
    whole_end = g + (k1 - g) // {W} * {W}
{indent(nts, 4)}
    # the pairs before the first aligned block, the whole blocks, the pairs after them
    for part in range(3):
        if part == 1:
            a0 = g
            blocks = (whole_end - g) // {W}
{indent(whole, 12)}
        else:
            a0, a1 = (k0, g) if part == 0 else (whole_end, k1)
            blocks = 1 if a1 > a0 else 0
            if a1 > a0:
{indent(copy, 16)}
{indent(end, 12)}
        for m in range(blocks):
            for j in range({W}):
{indent(lines, 16)}
            if part == 1:
                b = a0 + m * {W}
{indent(whole_puts, 16)}
                base += np.uint64({W if soa else f"3 * {W}"})
            else:
                b = a0
{indent(end_puts, 16)}
    if stream:
        store_fence()


@_lazy(_JIT{sfx}, parallel=True)
def {name}_par(N, L, V, params, out, n, chunk, parts, stream):
    \"\"\"The kernel above on pairs 0..n-1 in ``parts`` contiguous ranges of whole chunks on Numba's threads.\"\"\"
    chunks = (n + chunk - 1) // chunk
    for c in prange(parts):
        {name}(N, L, V, params, out, chunks * c // parts * chunk, min(n, chunks * (c + 1) // parts * chunk), stream)
"""

    evals = "".join(eval_kernel(*v) for v in EVAL_VARIANTS)
    # float64, the accurate path, compiled for every model a report or a fit uses: one light per pass,
    # where two compile 35–80 % slower (the formula inlined twice as often) for a few per cent (exact
    # pow, 1080p, 4 lights: 77 ms paired, 79 ms one light per pass); the speed path is float32
    passes = light_pass("a") + (light_pass("ab") if ft == "f32" else "")
    return passes + evals


#: the light passes of a kernel module by the lights they shade at once: ``pass1`` (float64 and
#: float32), ``pass2_f32`` (float32, two lights per pass over a tile)
PASSES = {1: "pass1", 2: "pass2"}


def _frame_source(sfx: str, ft: str) -> str:
    """Source of the shade loops of one precision, shared by every model: the tiles, the points' loads
    and normalisations, the lights' directions and weights at the tile's points, and the stores, with
    the model's formula called once per tile and light (pair) through ``lpass``, a C callback of the
    model's kernel module (:func:`light_pass`). Written once, this frame compiles once per machine and
    precision; a model compiles only its formula's loop (measured 2026-12-21, AMD EPYC: Lambert's
    whole shade kernel took 2.3 s to compile, the frame 2.1 s once, Lambert's pass 0.55 s, GGX's 0.9 s;
    the same shading time: one call per tile and light)."""

    def indent(lines, n):
        return "\n".join(" " * n + line for line in lines)

    def light_setup(slot: str, j: str) -> str:
        """Light ``j`` into tile slot ``slot`` ("a" or "b"): direction and weight at the tile's points
        (:func:`shadelab.kernels._tiles.light_tile_source`), intensity into ``i{slot}r/g/b``."""
        return (light_tile_source(slot, j, ft, sfx, 12) + "\n"
                + indent([f"i{slot}r = {ft}(lint[{j}, 0])", f"i{slot}g = {ft}(lint[{j}, 1])",
                          f"i{slot}b = {ft}(lint[{j}, 2])"], 12))

    def load_n():
        return f"nx, ny, nz = normalize3{sfx}({ft}(N[k]), {ft}(N[k + U1]), {ft}(N[k + U2]))"

    def tile_loop(from_eye: bool) -> str:
        """One pass over a tile: P, unit N and unit V into the tile buffers, the ambient term into the
        sums; V towards the eye (``use_eye``) or read from the G-buffer."""
        view = "ex - px, ey - py, ez - pz" if from_eye else f"{ft}(V[k]), {ft}(V[k + U1]), {ft}(V[k + U2])"
        lines = ["k = U3 * np.uint64(i0 + i)",
                 f"px = {ft}(P[k])", f"py = {ft}(P[k + U1])", f"pz = {ft}(P[k + U2])",
                 "buf[O_PX + i] = px", "buf[O_PY + i] = py", "buf[O_PZ + i] = pz",
                 load_n(),
                 "buf[O_NX + i] = nx", "buf[O_NY + i] = ny", "buf[O_NZ + i] = nz",
                 f"vx, vy, vz = normalize3{sfx}({view})",
                 "buf[O_VX + i] = vx", "buf[O_VY + i] = vy", "buf[O_VZ + i] = vz",
                 "buf[O_R + i] = a0", "buf[O_G + i] = a1", "buf[O_B + i] = a2"]
        return "            for i in range(cnt):\n" + indent(lines, 16)

    tile_eye, tile_view = tile_loop(True), tile_loop(False)
    buffers = f"    buf = np.empty({len(BUFFERS)} * TILE, dtype=np.{'float32' if ft == 'f32' else 'float64'})"

    def frame(name: str, doc: str, lights: str) -> str:
        """A shade frame: the tile pass, then ``lights`` (the light loop), then the tile's store."""
        text = f"""
@njit(**_JIT{sfx})
def {name}{sfx}(P, N, V, eye, use_eye, kind, lvec, lint, vis, use_vis, params, amb, out, lpass, t0, t1):
    \"\"\"{doc} ({ft}), tiles t0..t1-1: SoA tile buffers, lights outside, points inside; the formula is
    ``lpass`` (a model's light pass, :func:`shadelab.kernels._codegen.light_pass`).\"\"\"
    npx = P.shape[0] // 3
    nlights = kind.shape[0]
    # SoA tile buffers, one array: buf[O_PX + i] is component x of point i of the tile. Constant
    # offsets from one base let LLVM prove the buffers apart; separate arrays needed runtime
    # overlap checks (hundreds of instructions per tile) and spilled their pointers (measured at
    # 1080p on one thread: the no-specular float32 kernel ≈ 10 % faster, Lyon's unchanged)
{buffers}
    ex = {ft}(eye[0])
    ey = {ft}(eye[1])
    ez = {ft}(eye[2])
    a0 = {ft}(amb[0])
    a1 = {ft}(amb[1])
    a2 = {ft}(amb[2])
    for t in range(t0, t1):
        i0 = t * TILE
        cnt = min(TILE, npx - i0)
        # branches on use_eye / use_vis stay outside the point loops: a load under a condition
        # inside a loop keeps LLVM from vectorising it ("cannot identify array bounds"). One pass
        # per tile loads P and N and forms V (no second pass over the tile buffers)
        if use_eye:
{tile_eye}
        else:
{tile_view}
{lights}        for i in range(cnt):
            k = U3 * np.uint64(i0 + i)
            out[k] = buf[O_R + i]
            out[k + U1] = buf[O_G + i]
            out[k + U2] = buf[O_B + i]
"""
        # the float32 frames' tile size and buffer offsets are their own (TILE_f32, O_PX_f32 …):
        # float32 tiles hold twice the points in the same bytes
        return re.sub(r"\b(TILE|O_[A-Z]+)\b", rf"\1{sfx}", text) if sfx else text

    single = frame("shade", "Integral formula, one light per pass", f"""\
        # one light at a time: its direction and weight at the tile's points, then the formula's loop
        for ja in range(nlights):
{light_setup("a", "ja")}
            lpass(buf, cnt, iar, iag, iab, params)
""")
    if ft == "f64":
        return single
    paired = frame("shade", "Integral formula, two lights per pass", f"""\
        # the lights two at a time (an odd one last, beside itself at intensity 0); per pass, first
        # the lights' directions and weights at the tile's points (no light-kind branch is left in the
        # formula's loop); the two formula evaluations are independent chains the CPU overlaps (measured
        # on formula (5), 1080p, one thread: the recommended cheap power 19 % faster)
        for jj in range((nlights + 1) // 2):
            ja = 2 * jj
            jb = min(ja + 1, nlights - 1)
{light_setup("a", "ja")}
{light_setup("b", "jb")}
            if jb == ja:
                ibr = ZERO{sfx}
                ibg = ZERO{sfx}
                ibb = ZERO{sfx}
            lpass(buf, cnt, iar, iag, iab, ibr, ibg, ibb, params)
""")
    return paired + single.replace(f"def shade{sfx}(", f"def shade1{sfx}(", 1)


#: the evaluation kernels' variants (n_uniform, unit, divide, soa, mono): one compiled function each,
#: compiled on first use, so that a program compiles only the loops it runs (a kernel with the sixteen
#: loops of the first four compiled them all, each with the model's formula inlined three times)
EVAL_VARIANTS = tuple((n1, unit, divide, soa, mono) for n1 in (False, True) for unit in (False, True)
                      for divide in (False, True) for soa in (False, True) for mono in (False, True))


def eval_name(n_uniform: bool, unit: bool, divide: bool, soa: bool, mono: bool = False) -> str:
    """Name of an evaluation kernel (float64; the float32 one adds ``_f32``): ``eval_`` + ``fcos`` or
    ``f`` (divided by N·L) + ``_n1`` (one normal for all pairs) + ``_unit`` (unit directions, not
    normalised) + ``_soa`` (component-major arrays: loads without shuffles) + ``_1ch`` (one channel
    out, for a grey model)."""
    return ("eval_" + ("f" if divide else "fcos") + ("_n1" if n_uniform else "") + ("_unit" if unit else "")
            + ("_soa" if soa else "") + ("_1ch" if mono else ""))


def _module_source(family_name: str, options: dict, n_params: int, grey: tuple[bool, ...],
                   affine: int | None = None) -> str:
    """Python source of the kernel module for one formula: float64 light passes and evaluation kernels
    (``pass1``, ``eval_fcos``) on the registry's formula, float32 ones (``pass1_f32``, ``pass2_f32``,
    ``eval_fcos_f32``) on its float32 variant (:func:`shadelab.kernels._f32.float32_variant`)."""
    head = f"""\"\"\"Generated by shadelab.kernels for {family_name!r} with options {options!r}. Do not edit.\"\"\"
{_sweep.SOURCES_TAG}{_package_digest()}
import numpy as np
from numba import njit, prange

from shadelab.geometry import dot3, normalize3
from shadelab.kernels._f32 import float32_variant
from shadelab.kernels._lazy import LazyKernels
from shadelab.kernels._stream import (address, first_line, line_aligned, local_buffer, put_elements, put_lines,
                                      stage, store_fence)
from shadelab.mathops import TINY, maximum, select
from shadelab.models.registry import get_family

# the evaluation kernels become Numba dispatchers on first use (shadelab.kernels._lazy)
_lazy = LazyKernels(globals())

# the registry's own formula object; inline="always" inlines it at Numba-IR level, so the loops
# around it have no call and can be vectorised (LLVM declines to inline large formulas such as GGX)
_formula = get_family({family_name!r}).formula({options!r})
fcos = njit(inline="always")(_formula)
# the same formula with float32 constants (shadelab.kernels._f32): float32 arithmetic throughout
fcos_f32 = njit(inline="always")(float32_variant(_formula))
normalize3_f32 = float32_variant(normalize3)
dot3_f32 = float32_variant(dot3)
{_common_head()}"""
    return (head + _kernel_source("", "f64", n_params, grey, affine)
            + _kernel_source("_f32", "f32", n_params, grey, affine) + "\n\n__getattr__ = _lazy.seal()\n")


def _common_head() -> str:
    """The constants of the kernel and frame modules: float types, tile sizes and buffer offsets,
    unsigned indices and the compile options."""
    fm = "{" + ", ".join(repr(f) for f in sorted(FASTMATH)) + "}"
    fm32 = "{" + ", ".join(repr(f) for f in sorted(FASTMATH_F32)) + "}"
    return f"""f64 = np.float64
f32 = np.float32
TINY_f32 = np.float32(TINY)
ZERO = 0.0
ZERO_f32 = np.float32(0.0)
ONE = 1.0
ONE_f32 = np.float32(1.0)
TILE = {TILE}
TILE_f32 = {TILE_F32}
{_offsets(TILE)}
{_offsets(TILE_F32, "_f32")}
# unsigned flat indices: Numba adds no negative-index wraparound, so LLVM sees affine addresses
U0 = np.uint64(0)
U1 = np.uint64(1)
U2 = np.uint64(2)
U3 = np.uint64(3)
# the evaluation kernels' blocks: a cache line of results (pairs), and a block's three components
BLOCK = {_stream.block("float64")}
BLOCK_f32 = {_stream.block("float32")}
STAGE = {3 * _stream.block("float64")}
STAGE_f32 = {3 * _stream.block("float32")}
_JIT = dict(cache=True, nogil=True, error_model="numpy", fastmath={fm})
_JIT_f32 = dict(cache=True, nogil=True, error_model="numpy", fastmath={fm32})
"""


def _frame_module_source() -> str:
    """Python source of the shade frames (:func:`_frame_source`): ``shade`` (float64), ``shade_f32``
    (float32, two lights per pass) and ``shade1_f32`` (float32, one)."""
    head = f"""\"\"\"Generated by shadelab.kernels: the shade loops every model shares. Do not edit.\"\"\"
{_sweep.SOURCES_TAG}{_package_digest()}
import numpy as np
from numba import njit

from shadelab.geometry import normalize3
from shadelab.illumination.lights import KIND_DIRECTIONAL, KIND_POINT, KIND_POINT_FALLOFF, light_vector
from shadelab.kernels._f32 import float32_variant
from shadelab.mathops import TINY

normalize3_f32 = float32_variant(normalize3)
light_vector_f32 = float32_variant(light_vector)
{_common_head()}"""
    return head + _frame_source("", "f64") + _frame_source("_f32", "f32")


def _offsets(tile: int, sfx: str = "") -> str:
    """Module constants ``O_PX = 0``, ``O_PY = TILE`` … (``sfx``: of the float32 kernels): where each tile
    buffer starts in ``buf``."""
    return "\n".join(f"O_{b.upper()}{sfx} = {k * tile}" for k, b in enumerate(BUFFERS))


def _module_name(family, options: dict, grey: tuple[bool, ...]) -> str:
    h = hashlib.sha256()
    for part in (family.name, repr(sorted(options.items())), repr(grey), repr(sorted(FASTMATH)),
                 repr(sorted(FASTMATH_F32)), str((TILE, TILE_F32)),
                 _package_digest(), _family_digest(family, family.formula(options)), sys.version):
        h.update(part.encode())
        h.update(b"\0")
    safe = "".join(c if c.isalnum() else "_" for c in family.name)
    return f"shadelab_kernel_{safe}_{h.hexdigest()[:16]}"


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)  # concurrent processes never import a half-written file
    finally:
        tmp.unlink(missing_ok=True)


def _warn(message: str) -> None:
    warnings.warn(f"shadelab kernel cache: {message}", RuntimeWarning, stacklevel=3)


class _GuardedCache:
    """Numba's on-disk cache of one kernel, with damaged entries treated as missing.

    Numba unpickles its index (``.nbi``) and machine code (``.nbc``) files as they are: a truncated
    file (a full disk, a killed process) raises inside the first call of the kernel. Here a load that
    fails is a miss with a warning: the damaged index is removed (Numba's save reads it first, so it
    would fail too), the kernel is compiled again and its save writes a fresh entry. A save that
    fails (a read-only cache) keeps the compiled kernel for this process.
    """

    def __init__(self, cache, name: str):
        self._cache = cache
        self._name = name

    def load_overload(self, sig, target_context):
        try:
            return self._cache.load_overload(sig, target_context)
        except Exception as e:  # any damage: unpickling errors, EOF, a wrong object
            _warn(f"damaged cached machine code of {self._name} ignored, compiling again ({type(e).__name__}: {e})")
            self._drop_index()
            return None

    def _drop_index(self) -> None:
        index = getattr(getattr(self._cache, "_cache_file", None), "_index_path", None)
        if index:
            with contextlib.suppress(OSError):
                os.unlink(index)

    def save_overload(self, sig, data):
        try:
            self._cache.save_overload(sig, data)
        except Exception as e:
            _warn(f"cannot save the machine code of {self._name} ({type(e).__name__}: {e})")

    def __getattr__(self, attr):
        return getattr(self._cache, attr)


#: the dispatchers of a generated kernel module, and of the frame module
_KERNELS = tuple(eval_name(*v) + sfx + par for sfx in ("", "_f32") for v in EVAL_VARIANTS for par in ("", "_par"))
_FRAMES = ("shade", "shade_f32", "shade1_f32")

#: a private directory used for this process when the cache directory cannot be used
_fallback_dir: Path | None = None
#: whether this process has swept the cache folder (:mod:`shadelab.kernels._sweep`)
_swept = False


def _private_dir(directory: Path, error: Exception) -> Path:
    """A temporary directory for this process only (kernels compile but are not shared), made and
    announced once, used when ``directory`` cannot hold the kernels (``error`` says why)."""
    global _fallback_dir
    if _fallback_dir is None:
        _fallback_dir = Path(tempfile.mkdtemp(prefix="shadelab-kernels-"))
        atexit.register(shutil.rmtree, _fallback_dir, ignore_errors=True)
        _warn(f"cannot use {directory} ({error}); compiling into {_fallback_dir} for this process only")
    return _fallback_dir


def _usable_dir() -> Path:
    """``cache_dir()`` if kernel modules can be written and read there, else a private directory."""
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        if not directory.is_dir() or not os.access(directory, os.R_OK | os.W_OK | os.X_OK):
            raise PermissionError(f"{directory} is not a readable and writable folder")
        return directory
    except OSError as e:
        return _private_dir(directory, e)


def _code(path: Path, source: str) -> types.CodeType:
    """The code object of the generated ``source`` whose file is ``path``, kept beside Numba's machine
    code as ``__pycache__/<module>.code``: marshal data under a header of Python's bytecode magic number,
    the digest of the path and source it was compiled from, and the digest of the data. Compiling a
    module's text (≈ 5,600 lines) took 70 ms, 1.4 s for the report gallery's 20 models (2026-12-22).
    A file that is missing, damaged, or of another source or Python is not used: the text is compiled
    and the file written again (atomically, as the modules are); a folder that cannot be written only
    costs the compilation."""
    head = importlib.util.MAGIC_NUMBER + hashlib.sha256(f"{path}\0{source}".encode()).digest()
    file = path.parent / "__pycache__" / f"{path.stem}.code"
    try:
        blob = file.read_bytes()
        data = blob[len(head) + 32:]
        if blob[:len(head)] == head and blob[len(head):len(head) + 32] == hashlib.sha256(data).digest():
            return marshal.loads(data)
    except (OSError, ValueError, EOFError, TypeError):
        pass
    code = compile(source, str(path), "exec")
    data = marshal.dumps(code)
    tmp = path.with_name(f".{file.name}.{os.getpid()}.{threading.get_ident()}.tmp")  # swept if left
    try:
        file.parent.mkdir(exist_ok=True)
        tmp.write_bytes(head + hashlib.sha256(data).digest() + data)
        os.replace(tmp, file)
    except OSError:
        pass
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
    return code


def _load(name: str, path: Path, source: str, kernels=_KERNELS):
    """Execute the generated ``source`` as module ``name`` whose file is ``path``. Its code object comes
    from :func:`_code`, never from a ``.pyc`` of Python's import system (a damaged bytecode file cannot
    break the import); the code's file name is ``path``, where Numba's cache looks for the machine code."""
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # Numba's cache locates functions through their module
    try:
        exec(_code(path, source), mod.__dict__)
    except BaseException:
        del sys.modules[name]
        raise

    def guard(kernel, disp):
        if disp._cache is not None and not isinstance(disp._cache, _GuardedCache):
            disp._cache = _GuardedCache(disp._cache, f"{name}.{kernel}")

    mod._made_hook = guard  # the kernels made on first use (shadelab.kernels._lazy)
    for kernel in kernels:
        if kernel in mod.__dict__:  # made at import
            guard(kernel, mod.__dict__[kernel])
    return mod


#: In-process cache: module name -> loaded module, and the key of a call (family, options, grey mask) ->
#: the same module
_modules: dict = {}


def kernel_module(family, options: dict, grey: tuple[bool, ...]):
    """The loaded kernel module for ``family`` with ``options`` and grey mask (generated on first use).

    Robust to the state of the cache directory: a module file that differs from the generated
    source (truncated, edited, half-written by another process) is written again, atomically; a
    damaged cache of machine code is compiled again; a cache directory that cannot be used gives
    a warning and a private directory for the process.
    """
    # the key of this call first (the module's name is a digest of sources, options and mask: tens of µs)
    key = (id(family), family.name, tuple(sorted(options.items())), grey)
    mod = _modules.get(key)
    if mod is not None and mod.__shadelab_family__ is family:
        return mod
    name = _module_name(family, options, grey)
    mod = _modules.get(name)
    if mod is None:
        mod = _module(name, lambda: _module_source(family.name, dict(options), len(family.params), grey,
                                                   affine_channel(family, grey)))
    mod.__shadelab_family__ = family
    _modules[key] = mod
    return mod


@functools.cache
def _frame_name() -> str:
    h = hashlib.sha256()
    for part in (repr(sorted(FASTMATH)), repr(sorted(FASTMATH_F32)), str((TILE, TILE_F32)), _package_digest(),
                 sys.version):
        h.update(part.encode())
        h.update(b"\0")
    return f"shadelab_frame_{h.hexdigest()[:16]}"


def frame_module():
    """The loaded module of the shade frames every model shares (:func:`_frame_source`), generated and
    compiled once per machine (the file name carries the digest of the shadelab sources)."""
    name = _frame_name()
    mod = _modules.get(name)
    return mod if mod is not None else _module(name, _frame_module_source, _FRAMES)


def _sweep_once(directory: Path) -> None:
    """Remove the cache folder's modules of other sources unused for a month (:mod:`._sweep`), in the
    first module load of a process (the folder itself at most once a day)."""
    global _swept
    if not _swept and directory != _fallback_dir:
        _swept = True
        _sweep.sweep(directory, keep=_package_digest())


def _module(name: str, make_source, kernels=_KERNELS):
    """Write (if the file differs) and load the generated module ``name`` whose text ``make_source()``
    returns, once per process; a cache folder that cannot be written gives a private one."""
    with _lock:
        mod = _modules.get(name)
        if mod is not None:
            return mod
        source = make_source()
        directory = _usable_dir()
        _sweep_once(directory)
        path = directory / f"{name}.py"
        _sweep.mark_used(path)  # before the check below: a sweep in another process keeps it
        try:
            current = path.read_text(encoding="utf-8") if path.exists() else None
        except (OSError, UnicodeDecodeError):
            current = None  # unreadable or damaged: written again below
        if current != source:
            try:
                _write_atomic(path, source)
            except OSError as e:  # a full disk, a read-only file system
                if directory == _fallback_dir:
                    raise
                path = _private_dir(directory, e) / f"{name}.py"
                _write_atomic(path, source)
        mod = _load(name, path, source, kernels)
        mod.__shadelab_passes__ = {}
        _modules[name] = mod
        return mod


def _pass_signature(name: str):
    """Numba signature of the light pass ``name`` (``pass1``, ``pass1_f32``, ``pass2_f32``): the tile
    buffer, the point count, the intensities of one or two lights, the parameter matrix."""
    from numba import types

    ft = types.float32 if name.endswith("_f32") else types.float64
    lights = 2 if name.startswith(PASSES[2]) else 1
    return types.void(ft[::1], types.intp, *(ft,) * (3 * lights), ft[:, ::1])


_pass_lock = threading.Lock()


class LightPass:
    """A compiled light pass as the shade frames take it: a Numba ``cfunc`` passed by its address (Numba's
    wrapper-address protocol) with its Numba type worked out once, not on every call (typing the
    ``cfunc`` object itself took 10 µs a call, its unboxing more: a frame call 23 µs, with this 10 µs)."""

    __slots__ = ("cfunc", "numba_type", "address")

    def __init__(self, cfunc):
        from numba import typeof

        self.cfunc = cfunc  # keeps the machine code alive
        self.numba_type = typeof(cfunc)
        self.address = cfunc.address

    def __wrapper_address__(self, sig=None) -> int:
        return self.address


def _register_light_pass_type() -> None:
    from numba.extending import typeof_impl

    @typeof_impl.register(LightPass)
    def _typeof_light_pass(val, c):
        return val.numba_type


_register_light_pass_type()


def light_pass(mod, name: str) -> LightPass:
    """The light pass ``name`` of the kernel module ``mod`` compiled as a C callback (a Numba ``cfunc``,
    cached on disk like the kernels), which the shade frames take as a first-class function: every
    callback of one precision has one type, so one compiled frame serves every model. Compiled on
    first use."""
    from numba.core import sigutils
    from numba.core.ccallback import CFunc

    passes = mod.__shadelab_passes__
    cf = passes.get(name)
    if cf is None:
        with _pass_lock:
            cf = passes.get(name)
            if cf is None:
                fm = FASTMATH_F32 if name.endswith("_f32") else FASTMATH
                cf = CFunc(getattr(mod, name), sigutils.normalize_signature(_pass_signature(name)), locals={},
                           options={"nogil": True, "error_model": "numpy", "fastmath": set(fm)})
                cf.enable_caching()
                cf._cache = _GuardedCache(cf._cache, f"{mod.__name__}.{name}")
                cf.compile()
                cf = passes[name] = LightPass(cf)
    return cf
