"""The light pass of the shade kernels' tiles, shared by every generated kernel module.

:func:`light_tile` writes one light's unit direction and weight at every point of a tile into the
tile buffer, once per light and tile, before the formula's loop reads them: the formula's loop then
has no light-kind branch (LLVM turned the kind test of :func:`~shadelab.illumination.lights.light_vector`
into masked loads and selects inside it), and this code is compiled once per process and precision
instead of once per light slot of every model's kernel. The kernels call it with constant offsets;
LLVM inlines it there.
"""

from __future__ import annotations

import types

import numpy as np
from numba.extending import register_jitable

from shadelab.illumination.lights import KIND_DIRECTIONAL, KIND_POINT, KIND_POINT_FALLOFF, light_vector

__all__ = ["light_tile_with"]

#: the tile size :func:`light_tile` is written with; its variants (:func:`light_tile_with`) replace it
TILE = 128


@register_jitable
def light_tile(lbuf, pbuf, cnt, i0, j, kind, lvec, vis, use_vis):
    """Light ``j`` at the ``cnt`` points of the tile starting at point ``i0``.

    Reads the points from ``pbuf`` (x, y, z blocks of ``TILE`` points: the tile size of the variant,
    :func:`light_tile_with`) and writes the unit direction to the light
    to ``lbuf`` (x, y, z blocks) and its weight, visibility × attenuation, to ``lbuf``'s fourth block.
    ``vis`` is ``(points × lights)`` flat when ``use_vis``. One loop per light kind: the kind is a
    constant inside each loop. (The buffers are views of the kernel's tile buffer: indices that are
    constants plus the loop counter let LLVM bound every access and vectorise the loops.)
    """
    nlights = kind.shape[0]
    if use_vis:
        for i in range(cnt):
            lbuf[3 * TILE + i] = vis[np.uint64((i0 + i) * nlights + j)]
    else:
        for i in range(cnt):
            lbuf[3 * TILE + i] = 1.0
    qx = lvec[j, 0]
    qy = lvec[j, 1]
    qz = lvec[j, 2]
    k = kind[j]
    if k == KIND_DIRECTIONAL:
        for i in range(cnt):
            lx, ly, lz, att = light_vector(KIND_DIRECTIONAL, qx, qy, qz, pbuf[i], pbuf[TILE + i], pbuf[2 * TILE + i])
            lbuf[i] = lx
            lbuf[TILE + i] = ly
            lbuf[2 * TILE + i] = lz
            lbuf[3 * TILE + i] *= att
    elif k == KIND_POINT_FALLOFF:
        for i in range(cnt):
            lx, ly, lz, att = light_vector(KIND_POINT_FALLOFF, qx, qy, qz, pbuf[i], pbuf[TILE + i], pbuf[2 * TILE + i])
            lbuf[i] = lx
            lbuf[TILE + i] = ly
            lbuf[2 * TILE + i] = lz
            lbuf[3 * TILE + i] *= att
    else:  # a point light (the reference treats any other kind as one)
        for i in range(cnt):
            lx, ly, lz, att = light_vector(KIND_POINT, qx, qy, qz, pbuf[i], pbuf[TILE + i], pbuf[2 * TILE + i])
            lbuf[i] = lx
            lbuf[TILE + i] = ly
            lbuf[2 * TILE + i] = lz
            lbuf[3 * TILE + i] *= att


_variants: dict[int, object] = {}


def light_tile_with(tile: int):
    """:func:`light_tile` for tiles of ``tile`` points: the same code with ``TILE`` a constant of its own
    globals (a constant, not an argument: LLVM then bounds every access and vectorises the loops), made
    once per size and callable from compiled code."""
    fn = _variants.get(tile)
    if fn is None:
        fn = types.FunctionType(light_tile.__code__, {**light_tile.__globals__, "TILE": int(tile)},
                                "light_tile", light_tile.__defaults__, light_tile.__closure__)
        fn.__qualname__ = f"light_tile_{tile}"
        fn.__module__ = light_tile.__module__
        fn.__doc__ = light_tile.__doc__
        register_jitable(fn)
        _variants[tile] = fn
    return fn
