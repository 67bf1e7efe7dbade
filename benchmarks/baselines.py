"""Baselines that shadelab's compiled (Numba) shading kernels are benchmarked against.

Formula (5) of the paper (Blinn specular with Lambert diffuse, many lights), per RGB channel::

    I = Ia*ka + sum_i Il_i * (kd * max(N.L_i, 0) + ks * (N.H_i)^n)

Conventions (DESIGN.md section 2), shared by both baselines:

* every direction points away from the surface point: ``V = normalize(eye - P)``,
  ``L_i = normalize(lpos_i - P)``, ``H_i = normalize(L_i + V)``;
* point lights have **no distance falloff** (formula (5) has none; ``Il_i`` is the intensity
  arriving at the point);
* normals are used as given (callers pass unit normals);
* the specular term is gated by ``N.L_i > 0`` (a light below the horizon gives neither diffuse
  nor highlight) and ``N.H_i`` is clamped at 0 before the power; there is no gate on ``N.V``;
* degenerate directions (eye or light exactly at the point, ``L = -V``) become zero vectors and
  so contribute nothing, never NaN.

Two baselines:

``shade_c``      hand-written C (``benchmarks/c/shade_blinn.c``), compiled at benchmark time by
                 :func:`build_c_reference` with ``gcc -O3 -march=native -ffast-math -fopenmp
                 -fPIC -shared``: OpenMP ``parallel for schedule(static)`` over 64-pixel tiles,
                 light loop inside, ``omp simd`` over the tile with libm ``powf`` (vectorised by
                 GCC into glibc's libmvec).  float32 and float64 entry points.
``shade_numpy``  plain vectorised NumPy, a loop over lights only.

Thread count of the C baseline: :func:`shade_c` takes ``threads``; it calls
``omp_set_num_threads`` (through the exported ``shadelab_c_set_threads``) from the calling Python
thread right before the kernel, which is the thread whose OpenMP settings the kernel's parallel
region uses.  ``threads=None`` restores the default that was in force when the library was loaded
(``OMP_NUM_THREADS`` if that was set in the environment before the first load, otherwise all
cores).  ctypes releases the GIL during the call.

Run ``python benchmarks/baselines.py`` for a self-check (C vs NumPy vs a float64 reference) and a
short timing at 1920x1080 with 4 lights, n = 100 and n = 1000.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
C_DIR = HERE / "c"
DEFAULT_BUILD_DIR = HERE / "_build"
C_SOURCES = ("shade_blinn.c", "shade_blinn_kernel.h")
CC_FLAGS = ("-O3", "-march=native", "-ffast-math", "-fopenmp", "-fPIC", "-shared")
#: Link step flags: no -ffast-math here (see build_c_reference: it would pull in crtfastmath.o).
LINK_FLAGS = ("-shared", "-fopenmp")

__all__ = [
    "CC_FLAGS",
    "build_c_forms",
    "build_c_reference",
    "default_lights",
    "default_material",
    "gbuffer",
    "shade_c",
    "shade_numpy",
]


# ------------------------------------------------------------------------------------------------
# C reference: build and call
# ------------------------------------------------------------------------------------------------


class CompilerNotFoundError(RuntimeError):
    """Raised when no C compiler is available to build the C baseline."""


def _gcc_version(gcc: str) -> str:
    out = subprocess.run([gcc, "--version"], capture_output=True, text=True, check=True).stdout
    return out.splitlines()[0].strip()


def build_c_reference(build_dir: str | os.PathLike | None = None, gcc: str | None = None) -> ctypes.CDLL:
    """Compile ``benchmarks/c/shade_blinn.c`` into a shared library and load it with ctypes.

    The source is compiled with ``gcc -O3 -march=native -ffast-math -fopenmp -fPIC -shared`` and
    linked with ``gcc -shared -fopenmp`` (no ``-ffast-math`` at link time, so the library does not
    switch the process to flush-to-zero on load) into ``build_dir`` (default ``benchmarks/_build``).
    Its file name carries a hash of the sources, flags and compiler version, so an edited source is
    rebuilt and never confused with a stale library already loaded in the process.

    The returned ``CDLL`` has the argument types set for ``shade_blinn_f32``, ``shade_blinn_f64``,
    ``shade_blinn_scalar_f32``, ``shade_blinn_scalar_f64`` and gains an attribute ``build_info``
    (dict: ``compiler`` version line, ``flags``, ``command``, ``path``, ``default_threads``).

    Raises :class:`CompilerNotFoundError` if ``gcc`` (or the compiler named by ``gcc`` / ``$CC``)
    is not on ``PATH``, and :class:`RuntimeError` with the compiler's output if compilation fails.
    """
    gcc_name = gcc or os.environ.get("CC") or "gcc"
    gcc_path = shutil.which(gcc_name)
    if gcc_path is None:
        raise CompilerNotFoundError(
            f"C compiler {gcc_name!r} not found on PATH; the C baseline needs gcc with OpenMP "
            "(e.g. `apt-get install gcc`). Set $CC to use another GCC-compatible compiler."
        )
    version = _gcc_version(gcc_path)

    build = Path(build_dir) if build_dir is not None else DEFAULT_BUILD_DIR
    build.mkdir(parents=True, exist_ok=True)
    h = hashlib.sha256()
    for name in C_SOURCES:
        h.update((C_DIR / name).read_bytes())
    h.update(" ".join(CC_FLAGS + ("|link",) + LINK_FLAGS).encode())
    h.update(version.encode())
    so = build / f"shade_blinn_{h.hexdigest()[:12]}.so"

    # Compile and link in two steps.  The compile step gets every flag in CC_FLAGS.  The link
    # step deliberately omits -ffast-math: GCC < 13, given -ffast-math when linking, adds
    # crtfastmath.o even to a shared library, whose constructor switches on flush-to-zero and
    # denormals-are-zero (MXCSR) in the loading thread -- silently changing NumPy's and Numba's
    # arithmetic (and speed) for the rest of the benchmark process (GCC PR 55522, fixed in 13).
    obj_tmp = build / f"{so.stem}.{os.getpid()}.o"
    so_tmp = build / f"{so.stem}.{os.getpid()}.tmp.so"
    compile_cmd = [gcc_path, *CC_FLAGS, "-c", str(C_DIR / "shade_blinn.c"), "-o", str(obj_tmp)]
    link_cmd = [gcc_path, *LINK_FLAGS, str(obj_tmp), "-o", str(so_tmp), "-lm"]
    if not so.exists():
        for step in (compile_cmd, link_cmd):
            res = subprocess.run(step, capture_output=True, text=True)
            if res.returncode != 0:
                raise RuntimeError("building the C baseline failed:\n  " + " ".join(step) + "\n" + res.stderr)
        obj_tmp.unlink(missing_ok=True)
        os.replace(so_tmp, so)  # atomic: concurrent builders never load a half-written file

    lib = ctypes.CDLL(str(so))
    for dt, suffix in ((ctypes.c_float, "f32"), (ctypes.c_double, "f64")):
        ptr = ctypes.POINTER(dt)
        for base in ("shade_blinn", "shade_blinn_scalar"):
            fn = getattr(lib, f"{base}_{suffix}")
            fn.restype = None
            # P, N, n | eye, lpos, lint, nlights | ka, kd, ks, nexp | Ia, out
            fn.argtypes = [ptr, ptr, ctypes.c_long, ptr, ptr, ptr, ctypes.c_int, ptr, ptr, ptr, dt, ptr, ptr]
    lib.shadelab_c_set_threads.argtypes = [ctypes.c_int]
    lib.shadelab_c_set_threads.restype = None
    lib.shadelab_c_max_threads.argtypes = []
    lib.shadelab_c_max_threads.restype = ctypes.c_int
    lib.build_info = {
        "compiler": version,
        "flags": " ".join(CC_FLAGS),
        "command": f"{Path(gcc_path).name} {' '.join(CC_FLAGS)} -c shade_blinn.c -o shade_blinn.o && "
        f"{Path(gcc_path).name} {' '.join(LINK_FLAGS)} shade_blinn.o -o {so.name} -lm",
        "path": str(so),
        "default_threads": lib.shadelab_c_max_threads(),
    }
    return lib


#: Extra compile flag of the forms library (:func:`build_c_forms`): the emitted forms are written in
#: double; compiled as float (``#define double float`` around them, ``<tgmath.h>`` for the float math
#: functions), their literals must be float too, or each operation with one would widen to double.
FORMS_FLAGS = ("-fsingle-precision-constant",)


def build_c_forms(forms: dict[str, str], build_dir: str | os.PathLike | None = None,
                  gcc: str | None = None) -> ctypes.CDLL:
    """Formula (5) in C with other specular powers: one float32 entry point ``shade_blinn_<key>_f32``
    per item of ``forms`` (key: a C identifier; value: the C source of one function ``double
    <name>(double x, double n)`` as :func:`shadelab.analysis.search.emit` writes it, or ``"0"`` for no
    specular power at all), instantiated from the same ``shade_blinn_kernel.h`` as the reference.

    The emitted functions are compiled untouched, in float: ``#define double float`` around them,
    ``<tgmath.h>`` (``sqrt``, ``fmax``, ``exp2`` of a float are ``sqrtf``, ``fmaxf``, ``exp2f``) and
    ``-fsingle-precision-constant``; otherwise the flags of :func:`build_c_reference`. Each function
    is ``static inline``, so GCC inlines it into the ``omp simd`` loop and hoists its per-material
    setup (the lines that depend on n only) out of the loop. Same arguments and ``build_info`` as
    :func:`build_c_reference`, plus ``forms`` (key -> entry point name).
    """
    gcc_name = gcc or os.environ.get("CC") or "gcc"
    gcc_path = shutil.which(gcc_name)
    if gcc_path is None:
        raise CompilerNotFoundError(f"C compiler {gcc_name!r} not found on PATH; the C baseline needs gcc with OpenMP")
    version = _gcc_version(gcc_path)
    parts = ["/* Generated by benchmarks/baselines.py (build_c_forms): formula (5) with other specular powers. */",
             "#include <math.h>", "#include <omp.h>", "#include <tgmath.h>",
             "#undef I  /* <complex.h>'s imaginary unit, through <tgmath.h>; the kernel names a variable I */", "",
             "#define REAL float", "#define SQRT sqrtf", "", "#define double float"]
    entries = {}
    for src in forms.values():
        if src.strip() != "0":
            parts.append("static inline " + src.strip())
    parts.append("#undef double")
    for key, src in forms.items():
        fname = None if src.strip() == "0" else src.strip().split("(", 1)[0].split()[-1]
        parts += ["", f"#define POW(x, n) {'((REAL)0)' if fname is None else f'{fname}((x), (n))'}",
                  f"#define FN(name) name##_{key}_f32", '#include "shade_blinn_kernel.h"', "#undef POW", "#undef FN"]
        entries[key] = f"shade_blinn_{key}_f32"
    parts += ["", "void shadelab_c_set_threads(int n) { if (n > 0) omp_set_num_threads(n); }",
              "int shadelab_c_max_threads(void) { return omp_get_max_threads(); }", ""]
    text = "\n".join(parts)
    build = Path(build_dir) if build_dir is not None else DEFAULT_BUILD_DIR
    build.mkdir(parents=True, exist_ok=True)
    flags = CC_FLAGS + FORMS_FLAGS + (f"-I{C_DIR}",)
    h = hashlib.sha256(text.encode())
    h.update((C_DIR / "shade_blinn_kernel.h").read_bytes())
    h.update(" ".join(flags + ("|link",) + LINK_FLAGS).encode())
    h.update(version.encode())
    stem = f"shade_forms_{h.hexdigest()[:12]}"
    src_path, so = build / f"{stem}.c", build / f"{stem}.so"
    obj_tmp = build / f"{stem}.{os.getpid()}.o"
    so_tmp = build / f"{stem}.{os.getpid()}.tmp.so"
    compile_cmd = [gcc_path, *flags, "-c", str(src_path), "-o", str(obj_tmp)]
    link_cmd = [gcc_path, *LINK_FLAGS, str(obj_tmp), "-o", str(so_tmp), "-lm"]
    if not so.exists():
        src_path.write_text(text, encoding="utf-8")
        for step in (compile_cmd, link_cmd):  # link without -ffast-math: see build_c_reference
            res = subprocess.run(step, capture_output=True, text=True)
            if res.returncode != 0:
                raise RuntimeError("building the C forms failed:\n  " + " ".join(step) + "\n" + res.stderr)
        obj_tmp.unlink(missing_ok=True)
        os.replace(so_tmp, so)
    lib = ctypes.CDLL(str(so))
    ptr = ctypes.POINTER(ctypes.c_float)
    for name in entries.values():
        fn = getattr(lib, name)
        fn.restype = None
        fn.argtypes = [ptr, ptr, ctypes.c_long, ptr, ptr, ptr, ctypes.c_int, ptr, ptr, ptr, ctypes.c_float, ptr, ptr]
    lib.shadelab_c_set_threads.argtypes = [ctypes.c_int]
    lib.shadelab_c_set_threads.restype = None
    lib.shadelab_c_max_threads.argtypes = []
    lib.shadelab_c_max_threads.restype = ctypes.c_int
    lib.forms = entries
    shown = " ".join(flags).replace(str(C_DIR), "benchmarks/c")  # the command as run from the project root
    cc = Path(gcc_path).name
    lib.build_info = {"compiler": version, "flags": shown, "source": str(src_path), "path": str(so),
                      "command": f"{cc} {shown} -c {src_path.name} && {cc} {' '.join(LINK_FLAGS)} -o {so.name} -lm",
                      "default_threads": lib.shadelab_c_max_threads()}
    return lib


def _as(a, dtype, shape=None) -> np.ndarray:
    out = np.ascontiguousarray(np.asarray(a, dtype=dtype))
    if shape is not None:
        out = out.reshape(shape)
    return out


def shade_c(
    lib: ctypes.CDLL,
    P,
    N,
    eye,
    lpos,
    lint,
    ka,
    kd,
    ks,
    n,
    Ia,
    threads: int | None = None,
    variant: str = "simd",
    out: np.ndarray | None = None,
    form: str | None = None,
) -> np.ndarray:
    """Shade a G-buffer with formula (5) using the C baseline; returns ``(..., 3)``.

    ``P`` and ``N`` are ``(..., 3)`` arrays; their dtype (float32 or float64) picks the
    ``shade_blinn_f32`` / ``shade_blinn_f64`` entry point, and every other array is converted to
    it.  ``lpos``, ``lint`` are ``(m, 3)``; ``eye``, ``ka``, ``kd``, ``ks``, ``Ia`` are ``(3,)``
    (scalars broadcast); ``n`` is the Blinn exponent.

    ``threads``: OpenMP threads for this call (``None``: the library's load-time default).
    ``variant``: ``"simd"`` (tiled, the baseline) or ``"scalar"`` (plain per-pixel loop).
    ``out``: optional preallocated contiguous output of the right shape and dtype.
    ``form``: a key of a :func:`build_c_forms` library ``lib`` (float32 only): that specular power.
    """
    P = np.asarray(P)
    dtype = np.float64 if P.dtype == np.float64 else np.float32
    shape = P.shape
    if shape[-1] != 3 or np.shape(N) != shape:
        raise ValueError(f"P and N must both be (..., 3); got {np.shape(P)} and {np.shape(N)}")
    P = _as(P, dtype, (-1, 3))
    N = _as(N, dtype, (-1, 3))
    lpos = _as(lpos, dtype, (-1, 3))
    lint = _as(lint, dtype, (-1, 3))
    if lpos.shape != lint.shape:
        raise ValueError(f"lpos and lint must have the same shape; got {lpos.shape} and {lint.shape}")
    vec3 = [_as(np.broadcast_to(np.asarray(x, dtype=dtype), (3,)), dtype) for x in (eye, ka, kd, ks, Ia)]
    eye, ka, kd, ks, Ia = vec3
    if out is None:
        out = np.empty(P.shape, dtype=dtype)
    elif out.dtype != dtype or out.size != P.size or not out.flags.c_contiguous:
        raise ValueError("out must be C-contiguous with the same size and dtype as P")

    suffix = "f64" if dtype == np.float64 else "f32"
    base = {"simd": "shade_blinn", "scalar": "shade_blinn_scalar"}[variant]
    if form is not None:
        if dtype != np.float32 or variant != "simd":
            raise ValueError("the C forms are float32, tiled (simd) kernels")
        base = f"{base}_{form}"
    fn = getattr(lib, f"{base}_{suffix}")
    ct = ctypes.c_double if dtype == np.float64 else ctypes.c_float
    ptr = ctypes.POINTER(ct)

    def p(a):
        return a.ctypes.data_as(ptr)

    lib.shadelab_c_set_threads(int(threads) if threads else lib.build_info["default_threads"])
    fn(
        p(P),
        p(N),
        P.shape[0],
        p(eye),
        p(lpos),
        p(lint),
        lpos.shape[0],
        p(ka),
        p(kd),
        p(ks),
        ct(float(n)),
        p(Ia),
        p(out),
    )
    return out.reshape(shape)


# ------------------------------------------------------------------------------------------------
# NumPy baseline
# ------------------------------------------------------------------------------------------------


def _normalize(v: np.ndarray) -> np.ndarray:
    l2 = np.einsum("...k,...k->...", v, v)
    # Guard: a zero-length direction (eye/light at the point, L = -V) becomes the zero vector
    # instead of 0/0 = NaN, so it contributes nothing.
    tiny = np.asarray(1e-30, dtype=v.dtype)
    inv = np.where(l2 > tiny, 1.0 / np.sqrt(np.maximum(l2, tiny)), 0.0).astype(v.dtype, copy=False)
    return v * inv[..., None]


def shade_numpy(P, N, eye, lpos, lint, ka, kd, ks, n, Ia, dtype=np.float32) -> np.ndarray:
    """Plain vectorised NumPy formula (5) — a baseline, looping over lights only.

    Same conventions and guards as the C baseline (module docstring).  All inputs are converted
    to ``dtype``; with ``dtype=np.float64`` this is the float64 reference the fast paths are
    measured against.  Returns ``(..., 3)`` of ``dtype``.
    """
    P = np.asarray(P, dtype=dtype)
    N = np.asarray(N, dtype=dtype)
    eye = np.asarray(eye, dtype=dtype)
    lpos = np.asarray(lpos, dtype=dtype).reshape(-1, 3)
    lint = np.asarray(lint, dtype=dtype).reshape(-1, 3)
    ka, kd, ks, Ia = (np.broadcast_to(np.asarray(x, dtype=dtype), (3,)) for x in (ka, kd, ks, Ia))
    nexp = np.dtype(dtype).type(n)
    zero = np.asarray(0, dtype=dtype)

    V = _normalize(eye - P)
    out = np.empty(P.shape, dtype=dtype)
    out[...] = Ia * ka
    for lp, il in zip(lpos, lint, strict=True):
        L = _normalize(lp - P)
        H = _normalize(L + V)
        ndl = np.einsum("...k,...k->...", N, L)
        ndh = np.maximum(np.einsum("...k,...k->...", N, H), zero)  # clamp: no negative base
        # Specular gated by N.L > 0 (light below the horizon gives no highlight).
        spec = np.where(ndl > zero, np.power(ndh, nexp), zero)
        diff = np.maximum(ndl, zero)
        out += il * (kd * diff[..., None] + ks * spec[..., None])
    return out


# ------------------------------------------------------------------------------------------------
# Scene: G-buffer, lights, material
# ------------------------------------------------------------------------------------------------

#: Camera of :func:`gbuffer`: eye position (pass it to the shaders as ``eye``).
GBUFFER_EYE = np.array([0.0, 1.6, 4.5])
_LOOK_AT = np.array([0.0, 0.7, 0.0])
_VFOV_DEG = 45.0

# Scene of :func:`gbuffer`: spheres (centre, radius), floor y = 0, back wall z = -3.
_SPHERES = (
    (np.array([0.0, 1.0, 0.0]), 1.0),
    (np.array([-2.0, 0.5, 0.8]), 0.5),
    (np.array([1.9, 0.7, 0.6]), 0.7),
)
_WALL_Z = -3.0


def gbuffer(
    width: int, height: int, seed: int = 0, dtype=np.float32, jitter: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """A realistic G-buffer: positions and unit normals ``(height, width, 3)`` of ``dtype``.

    Pinhole camera at :data:`GBUFFER_EYE` looking at (0, 0.7, 0), 45 degree vertical field of
    view, ray-cast against three spheres standing on a floor plane (y = 0) in front of a back wall
    (z = -3), so every pixel hits a surface: curved surfaces carry highlights for every exponent,
    planes carry broad diffuse gradients and some pixels face away from some lights.  ``seed``
    drives a sub-pixel jitter of the ray (``jitter=False``: pixel centres).  Geometry is computed
    in float64 and cast once; normals are renormalised in float64 before the cast.
    """
    rng = np.random.default_rng(seed)
    fwd = _LOOK_AT - GBUFFER_EYE
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    th = np.tan(np.radians(_VFOV_DEG) / 2)
    tw = th * width / height

    jx = rng.uniform(-0.5, 0.5, (height, width)) if jitter else 0.0
    jy = rng.uniform(-0.5, 0.5, (height, width)) if jitter else 0.0
    xs = (np.arange(width)[None, :] + 0.5 + jx) / width * 2 - 1
    ys = 1 - (np.arange(height)[:, None] + 0.5 + jy) / height * 2
    xs, ys = np.broadcast_arrays(xs, ys)
    d = fwd + (xs * tw)[..., None] * right + (ys * th)[..., None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)

    inf = np.inf
    t_best = np.full(d.shape[:2], inf)
    nrm = np.zeros(d.shape)
    o = GBUFFER_EYE

    def take(t, n_of_hit):
        nonlocal t_best
        hit = (t > 1e-6) & (t < t_best)
        t_best = np.where(hit, t, t_best)
        nrm[hit] = n_of_hit(hit)

    # Floor y = 0 (normal +y) and back wall z = WALL_Z (normal +z).
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(d[..., 1] < 0, -o[1] / d[..., 1], inf)
        take(t_floor, lambda h: np.array([0.0, 1.0, 0.0]))
        t_wall = np.where(d[..., 2] < 0, (_WALL_Z - o[2]) / d[..., 2], inf)
        take(t_wall, lambda h: np.array([0.0, 0.0, 1.0]))
    for c, r in _SPHERES:
        oc = o - c
        b = d @ oc
        disc = b * b - (oc @ oc - r * r)
        t_s = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0.0)), inf)

        def sphere_normal(h, c=c, r=r, t_s=t_s):
            return (o + t_s[h][:, None] * d[h] - c) / r

        take(t_s, sphere_normal)
    if not np.isfinite(t_best).all():  # cannot happen with this camera; keep the contract loud
        raise AssertionError("gbuffer: some camera rays hit nothing")
    P = o + t_best[..., None] * d
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    return P.astype(dtype), nrm.astype(dtype)


def default_lights(m: int, dtype=np.float64) -> tuple[np.ndarray, np.ndarray]:
    """``m`` coloured point lights for the :func:`gbuffer` scene: ``(lpos, lint)``, each ``(m, 3)``.

    Positions on a ring of radius 3.5 at heights 2.5..4 in front of the back wall, evenly spaced
    in angle; colours cycle through hues (saturation 0.5), scaled so the summed intensity of all
    lights is about 1 per channel.
    """
    if m < 1:
        raise ValueError("need at least one light")
    k = np.arange(m)
    ang = np.pi * (0.15 + 0.7 * (k + 0.5) / m)  # front half-circle, towards the camera
    height = 2.5 + 1.5 * ((k * 0.618) % 1.0)
    lpos = np.stack([3.5 * np.cos(ang), height, -0.5 + 3.5 * np.sin(ang)], axis=-1)
    hue = (k / m + 0.08) % 1.0
    rgb = 0.5 + 0.5 * np.clip(np.abs((hue[:, None] * 6 + [0, 4, 2]) % 6 - 3) - 1, 0, 1)
    lint = rgb / rgb.sum(axis=0, keepdims=True).clip(min=1e-12) * 1.0
    return lpos.astype(dtype), lint.astype(dtype)


def default_material() -> dict:
    """A glossy plastic for the benchmarks: ``dict(ka, kd, ks, Ia)`` (RGB, float64)."""
    return {
        "ka": np.array([0.2, 0.2, 0.25]),
        "kd": np.array([0.6, 0.45, 0.35]),
        "ks": np.array([0.5, 0.5, 0.5]),
        "Ia": np.array([0.1, 0.1, 0.1]),
    }


# ------------------------------------------------------------------------------------------------
# Self-check and quick timing
# ------------------------------------------------------------------------------------------------


def _errors(x: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """(max abs error, max relative error with the denominator floored at 1e-3 * max|ref|)."""
    d = np.abs(x.astype(np.float64) - ref)
    floor = 1e-3 * float(np.abs(ref).max())
    return float(d.max()), float((d / np.maximum(np.abs(ref), floor)).max())


def _best_of(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(
    width: int = 1920,
    height: int = 1080,
    nlights: int = 4,
    exponents=(100.0, 1000.0),
    repeat: int = 3,
    threads: int | None = None,
) -> None:
    from shadelab.machine import cpu_model

    lib = build_c_reference()
    bi = lib.build_info
    # Loading the baseline must not switch the process to flush-to-zero (see build_c_reference).
    assert np.float32(1e-38) / np.float32(10) > 0, "FTZ/DAZ got enabled by loading the C library"
    print(f"compiler : {bi['compiler']}")
    print(f"flags    : {bi['flags']}")
    print(f"library  : {bi['path']}")
    print(
        f"cpu      : {cpu_model()}, os.cpu_count()={os.cpu_count()}, "
        f"OpenMP default threads={bi['default_threads']}, numpy {np.__version__}"
    )

    P32, N32 = gbuffer(width, height)
    P64, N64 = P32.astype(np.float64), N32.astype(np.float64)  # same inputs, exact upcast
    lpos, lint = default_lights(nlights)
    mat = default_material()
    eye = GBUFFER_EYE
    npx = width * height
    print(f"scene    : {width}x{height} = {npx} px, {nlights} lights, best of {repeat}\n")

    for nexp in exponents:
        args = dict(eye=eye, lpos=lpos, lint=lint, n=nexp, **mat)
        ref = shade_numpy(P64, N64, dtype=np.float64, **args)
        c32 = shade_c(lib, P32, N32, threads=threads, **args)
        cs32 = shade_c(lib, P32, N32, threads=threads, variant="scalar", **args)
        c64 = shade_c(lib, P64, N64, threads=threads, **args)
        np32 = shade_numpy(P32, N32, dtype=np.float32, **args)
        lit = ref - (mat["Ia"] * mat["ka"])
        spec_px = int(
            (
                np.abs(
                    shade_numpy(
                        P64, N64, dtype=np.float64, **{**args, "kd": 0.0 * mat["kd"], "Ia": 0.0 * mat["Ia"]}
                    )
                ).max(axis=-1)
                > 1e-3
            ).sum()
        )
        print(
            f"n = {nexp:g}: output range [{ref.min():.4f}, {ref.max():.4f}], "
            f"{spec_px} px with a visible highlight (spec > 1e-3), "
            f"{int((lit.max(axis=-1) <= 0).sum())} px unlit"
        )
        assert np.isfinite(c32).all() and np.isfinite(c64).all() and np.isfinite(np32).all()
        for name, x in (
            ("C f32 (simd)", c32),
            ("C f32 (scalar)", cs32),
            ("NumPy f32", np32),
            ("C f64 (simd)", c64),
        ):
            ea, er = _errors(x, ref)
            print(f"  {name:15s} vs float64 NumPy: max abs {ea:.3e}, max rel {er:.3e}")
        ea, er = _errors(c32, np32.astype(np.float64))
        print(f"  {'C f32 vs NumPy f32':33s}: max abs {ea:.3e}, max rel {er:.3e}")

        cases = [
            ("C f32 simd", lambda a=args: shade_c(lib, P32, N32, threads=threads, **a)),
            ("C f32 simd 1 thread", lambda a=args: shade_c(lib, P32, N32, threads=1, **a)),
            ("C f32 scalar", lambda a=args: shade_c(lib, P32, N32, threads=threads, variant="scalar", **a)),
            ("C f64 simd", lambda a=args: shade_c(lib, P64, N64, threads=threads, **a)),
            ("NumPy f32", lambda a=args: shade_numpy(P32, N32, dtype=np.float32, **a)),
        ]
        for name, fn in cases:
            t = _best_of(fn, repeat)
            print(f"  time {name:20s}: {t * 1e3:9.2f} ms  {npx / t / 1e6:9.2f} Mpx/s")
        print()


if __name__ == "__main__":
    main()
