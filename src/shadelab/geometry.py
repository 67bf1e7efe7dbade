"""Vector helpers and frames (DESIGN.md §2).

Conventions: vectors are arrays of shape ``(..., 3)`` with components on the last axis and broadcast
everywhere; every direction points *away* from the surface point (``N`` normal, ``L`` to the light,
``V`` to the viewer); ``H = normalize(L + V)``; ``R = 2 (N·L) N − L``.

Each helper exists twice in form but once in substance: the component formulas (``dot3``,
``normalize3``, ``half3``, ``reflect3``) are :func:`~shadelab.mathops.formula` functions used by the
models and the compiled kernels, and the array helpers below call them on the components.
"""

from __future__ import annotations

import numpy as np

from shadelab.mathops import formula, select

# --- component formulas (used inside models and kernels) -------------------------------------------


@formula
def dot3(ax, ay, az, bx, by, bz):
    """``a · b`` from components."""
    return ax * bx + ay * by + az * bz


@formula
def normalize3(x, y, z):
    """``v / |v|`` from components; a zero-length vector stays zero.

    Guard: ``1 / sqrt(0)`` would be inf and ``0 · inf`` NaN, so the squared length is floored at 1e-30
    (a vector shorter than 1e-15 is scaled by 1e15 rather than normalised, and a zero vector stays zero;
    1e-30 and 1e15 are normal float32 numbers). Floored before the square root, so that ``1/sqrt`` is one
    reciprocal square root: in the float32 kernels (``arcp``) the hardware estimate and a Newton step,
    where a floor on the length needed a square root, a comparison and a division.
    """
    inv = 1.0 / np.sqrt(np.maximum(x * x + y * y + z * z, 1e-30))
    return x * inv, y * inv, z * inv


@formula
def half3(lx, ly, lz, vx, vy, vz):
    """Half vector ``H = normalize(L + V)``; ``L = −V`` gives the zero vector (every cosine with H is 0)."""
    return normalize3(lx + vx, ly + vy, lz + vz)


@formula
def reflect3(nx, ny, nz, lx, ly, lz):
    """Mirror direction of ``L`` about ``N``: ``R = 2 (N·L) N − L`` (N of unit length)."""
    t = 2.0 * dot3(nx, ny, nz, lx, ly, lz)
    return t * nx - lx, t * ny - ly, t * nz - lz


# --- array helpers ---------------------------------------------------------------------------------


def _split(v):
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"expected vectors of shape (..., 3), got {v.shape}")
    return v[..., 0], v[..., 1], v[..., 2]


def dot(a, b):
    """``a · b`` over the last axis: shape ``(...)``."""
    return dot3(*_split(a), *_split(b))


def norm(v):
    """Euclidean length over the last axis."""
    return np.sqrt(dot(v, v))


def normalize(v):
    """Unit vectors; zero-length vectors stay zero (never NaN)."""
    return np.stack(normalize3(*_split(v)), axis=-1)


def half_vector(L, V):
    """``normalize(L + V)``; zero where ``L = −V``."""
    return np.stack(half3(*_split(L), *_split(V)), axis=-1)


def reflect(L, N):
    """Mirror direction ``R = 2 (N·L) N − L`` of ``L`` about the unit normal ``N``."""
    return np.stack(reflect3(*_split(N), *_split(L)), axis=-1)


def cross(a, b):
    """``a × b`` over the last axis."""
    return np.cross(np.asarray(a, dtype=float), np.asarray(b, dtype=float))


@formula
def frame3(nx, ny, nz):
    """Orthonormal tangent ``T`` and bitangent ``B`` for a unit normal, branch-free.

    Duff et al. 2017, "Building an Orthonormal Basis, Revisited", JCGT 6(1). The sign flip at
    ``nz = 0`` makes the frame discontinuous across the equator of a sphere (inherent to any
    continuous-free construction); anisotropic highlights show that seam.
    """
    s = select(nz >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + nz)
    b = nx * ny * a
    return (1.0 + s * nx * nx * a, s * b, -s * nx), (b, s + ny * ny * a, -ny)


def frame(N):
    """Tangent and bitangent arrays ``(T, B)`` for unit normals ``N`` (Duff et al. 2017)."""
    t, b = frame3(*_split(N))
    return np.stack(t, axis=-1), np.stack(b, axis=-1)


def to_local(v, N):
    """Express directions ``v`` in the frame ``(T, B, N)`` of the unit normals ``N``."""
    T, B = frame(N)
    return np.stack([dot(v, T), dot(v, B), dot(v, N)], axis=-1)


def spherical_direction(theta, phi):
    """Unit vector at polar angle ``theta`` from +z and azimuth ``phi`` from +x (local frame)."""
    theta, phi = np.broadcast_arrays(np.asarray(theta, dtype=float), np.asarray(phi, dtype=float))
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)
