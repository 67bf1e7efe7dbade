"""Throughput of Mitsuba 3's GGX rough conductor, as an outside yardstick for shadelab's kernels.

``time_mitsuba_ggx()`` evaluates Mitsuba's ``roughconductor`` BSDF (GGX, isotropic ``alpha``,
default perfect-reflector Fresnel eta = 0, k = 1) on ``n_pairs`` direction pairs in ONE vectorised
``BSDF.eval`` call over Dr.Jit arrays, variant ``llvm_ad_rgb`` (JIT-compiled to SIMD CPU code by
LLVM, run on Dr.Jit's thread pool). The first call, which traces and JIT-compiles the kernel, is a
warm-up and is reported separately; the best of ``repeats`` further calls is the result. Each call
is forced to completion with ``dr.eval`` + ``dr.sync_thread``, so the timing covers tracing, kernel
launch and the computation, not the NumPy input generation or the transfer of the inputs.

Directions are drawn in NumPy from a fixed seed (cosine-weighted hemisphere, local frame N = +z,
float32): ``V`` (towards the viewer) becomes Mitsuba's ``si.wi`` and ``L`` (towards the light) the
``wo`` argument. Mitsuba's eval includes the cosine of ``wo``; the benchmark measures eval as is.

Mitsuba is optional and not a shadelab dependency. When it cannot be imported, or its LLVM backend
cannot start, ``MitsubaUnavailable`` is raised so a benchmark driver can skip. Requirements:

- ``pip install mitsuba==3.9.1 drjit==1.5.0`` (best in its own virtual environment);
- a shared libLLVM 19 on the machine. On Debian 12: ``apt-get install -y libllvm19``. When
  ``DRJIT_LIBLLVM_PATH`` is not set, :func:`_load_mitsuba` points it at the system's libLLVM 19 if there
  is one, because Dr.Jit's own search takes the newest it finds and Debian's Chromium brings LLVM 15,
  whose code generator aborts on Mitsuba 3.9.1's GGX kernel (``X86ISD::WrapperRIP`` "cannot select";
  seen 2026-12-16). A wrong ``DRJIT_LIBLLVM_PATH`` disables the backend: there is no fall-back search.

Run it directly for a one-line JSON report::

    python benchmarks/mitsuba_ggx.py --n-pairs 1000000 --repeats 5
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import time

import numpy as np

VARIANT = "llvm_ad_rgb"


class MitsubaUnavailable(RuntimeError):
    """Mitsuba (or its LLVM backend) cannot be used here; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def cosine_hemisphere(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` float32 unit vectors, cosine-weighted on the upper hemisphere (z > 0), shape (n, 3)."""
    u1 = rng.random(n)
    u2 = rng.random(n)
    r = np.sqrt(u1)
    phi = 2.0 * np.pi * u2
    # max(.., 1e-7): keeps z strictly positive (above the horizon) for u1 == 1 after rounding.
    z = np.sqrt(np.maximum(1.0 - u1, 1e-7))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1).astype(np.float32)


def direction_pairs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic (V, L) pairs, each (n, 3) float32, both cosine-weighted on the hemisphere."""
    rng = np.random.default_rng(seed)
    return cosine_hemisphere(n, rng), cosine_hemisphere(n, rng)


def _prefer_llvm19() -> None:
    """Point Dr.Jit at the system's libLLVM 19 unless the user chose a library (see the module notes)."""
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    found = sorted(glob.glob("/usr/lib/*/libLLVM.so.19*") + glob.glob("/usr/lib/*/libLLVM-19.so*"))
    if found:
        os.environ["DRJIT_LIBLLVM_PATH"] = found[0]


def _load_mitsuba():
    """Import Mitsuba and switch to the LLVM variant, or raise MitsubaUnavailable."""
    _prefer_llvm19()
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError as exc:  # not installed (it is an optional, separate install)
        raise MitsubaUnavailable(
            f"mitsuba/drjit not importable ({exc}); install with: pip install mitsuba==3.9.1 drjit==1.5.0"
        ) from exc
    if VARIANT not in mi.variants():
        raise MitsubaUnavailable(f"this Mitsuba build has no '{VARIANT}' variant (has {mi.variants()})")
    if not dr.has_backend(dr.JitBackend.LLVM):
        raise MitsubaUnavailable(
            "Dr.Jit's LLVM backend could not start: no usable libLLVM shared library. On Debian: "
            "apt-get install -y libllvm19; or set DRJIT_LIBLLVM_PATH to a libLLVM.so file"
        )
    try:
        mi.set_variant(VARIANT)
    except (ImportError, RuntimeError) as exc:
        raise MitsubaUnavailable(f"mi.set_variant('{VARIANT}') failed: {exc}") from exc
    return mi, dr


def mitsuba_ggx_eval(
    n_pairs: int = 1_000_000,
    alpha: float = 0.3,
    seed: int = 0,
    eta: tuple[float, float, float] | None = None,
    k: tuple[float, float, float] | None = None,
    distribution: str = "ggx",
):
    """``(call, info)``: ``call()`` runs one vectorised Mitsuba ``eval`` of the BSDF over ``n_pairs``
    pairs, forced to completion, and returns the result; ``info`` names the versions, the variant, the
    thread count and the plugin.

    ``distribution``: ``"ggx"`` or ``"beckmann"`` (Mitsuba's Smith G1 of Beckmann is Walter et al.
    2007's rational approximation). Without ``eta``/``k`` the BSDF is Mitsuba's default perfect
    reflector (F = 1, Fresnel folded away by the JIT); with both, an RGB conductor whose complex
    Fresnel term is evaluated per channel. Raises ``MitsubaUnavailable`` when Mitsuba or its LLVM
    backend is missing.
    """
    if n_pairs < 1:
        raise ValueError("n_pairs must be >= 1")
    mi, dr = _load_mitsuba()

    V, L = direction_pairs(n_pairs, seed)
    if distribution not in ("ggx", "beckmann"):
        raise ValueError(f"distribution must be 'ggx' or 'beckmann', got {distribution!r}")
    plugin = {"type": "roughconductor", "distribution": distribution, "alpha": float(alpha)}
    if (eta is None) != (k is None):
        raise ValueError("give both eta and k, or neither")
    if eta is not None:
        plugin["eta"] = {"type": "rgb", "value": [float(x) for x in eta]}
        plugin["k"] = {"type": "rgb", "value": [float(x) for x in k]}
    bsdf = mi.load_dict(plugin)
    ctx = mi.BSDFContext()
    si = dr.zeros(mi.SurfaceInteraction3f, n_pairs)
    si.wi = mi.Vector3f(V[:, 0], V[:, 1], V[:, 2])
    wo = mi.Vector3f(L[:, 0], L[:, 1], L[:, 2])
    dr.eval(si, wo)  # inputs materialised outside the timed region
    dr.sync_thread()

    def call():
        value = bsdf.eval(ctx, si, wo)
        dr.eval(value)
        dr.sync_thread()
        return value

    llvm = dr.detail.llvm_version() if hasattr(dr.detail, "llvm_version") else None
    info = {"mitsuba_version": mi.__version__, "drjit_version": dr.__version__, "variant": VARIANT,
            "threads": int(dr.thread_count()), "llvm_version": ".".join(map(str, llvm)) if llvm else None,
            "n_pairs": n_pairs, "alpha": alpha, "plugin": plugin}
    return call, info


def time_mitsuba_ggx(
    n_pairs: int = 1_000_000,
    alpha: float = 0.3,
    repeats: int = 5,
    seed: int = 0,
    eta: tuple[float, float, float] | None = None,
    k: tuple[float, float, float] | None = None,
    distribution: str = "ggx",
) -> dict:
    """Best-of-``repeats`` wall time of one vectorised Mitsuba ``eval`` (:func:`mitsuba_ggx_eval`).

    Returns ``seconds`` (best), ``pairs_per_s``, ``warmup_seconds`` (first call, including JIT
    compilation or a kernel-cache load), ``all_seconds``, ``repeats`` and ``mean_eval`` (mean of the red
    channel, a check that something was computed), with the ``info`` of :func:`mitsuba_ggx_eval`.
    Raises ``MitsubaUnavailable`` when Mitsuba or its LLVM backend is missing.
    """
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    call, info = mitsuba_ggx_eval(n_pairs, alpha, seed, eta, k, distribution)

    def one_call():
        t0 = time.perf_counter()
        value = call()
        return time.perf_counter() - t0, value

    warmup, value = one_call()
    mean_eval = float(np.asarray(value[0], dtype=np.float64).mean())
    times = [one_call()[0] for _ in range(repeats)]
    best = min(times)
    return {**info, "seconds": best, "pairs_per_s": n_pairs / best, "warmup_seconds": warmup,
            "all_seconds": times, "repeats": repeats, "mean_eval": mean_eval}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-pairs", type=int, default=1_000_000)
    parser.add_argument("--alpha", type=float, default=0.3)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--conductor", action="store_true", help="eta=(0.2,0.9,1.1), k=(3.9,2.4,2.2)")
    parser.add_argument("--distribution", choices=("ggx", "beckmann"), default="ggx")
    args = parser.parse_args(argv)
    fresnel = {"eta": (0.2, 0.9, 1.1), "k": (3.9, 2.4, 2.2)} if args.conductor else {}
    try:
        result = time_mitsuba_ggx(args.n_pairs, args.alpha, args.repeats, distribution=args.distribution,
                                  **fresnel)
    except MitsubaUnavailable as exc:
        print(json.dumps({"skipped": exc.reason}))
        return 0
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
