"""The light loops of the shade frames: one light's direction and weight at every point of a tile.

Before a model's formula runs over a tile (its light pass), the frame writes each light's unit
direction and weight (visibility × attenuation) at the tile's points into the tile buffer, once per
light and tile: the formula's loop then has no light-kind branch (LLVM turned the kind test of
:func:`~shadelab.illumination.lights.light_vector` into masked loads and selects inside it). The loops
are written into the frame's own source (:func:`light_tile_source`), one loop per light kind, each
calling the one :func:`~shadelab.illumination.lights.light_vector` with the kind a constant.

Source, not a function the frame calls: a compiled helper takes the frame's arrays as arguments, and
each array argument costs an atomic reference-count increment and decrement a call (Numba's runtime),
seven a pair of lights a tile. On two threads those atomics hit the cache lines of the arrays both
threads share: measured 2026-12-21 (AMD EPYC, 1080p float32, one thread) they were 10 % of the
no-specular kernel's time.
"""

from __future__ import annotations

__all__ = ["light_tile_source"]


def light_tile_source(slot: str, j: str, ft: str, sfx: str, indent: int) -> str:
    """Loops that write light ``j`` (an index expression of the frame) at the ``cnt`` points of the tile
    starting at point ``i0``: its unit direction into the x, y, z blocks of tile slot ``slot`` ("a" or
    "b": buffers ``O_AX`` … ``O_AW``) and its weight, visibility × attenuation, into the fourth.

    The points are read from the tile's ``O_PX`` … blocks; ``vis`` is ``(points × lights)`` flat when
    ``use_vis``; ``ft``/``sfx`` the frame's float type and formula suffix (float32: ``light_vector_f32``,
    the float32 variant). The buffers are constant offsets into the frame's one tile buffer plus the
    loop counter: LLVM bounds every access and vectorises the loops.
    """
    S = slot.upper()
    stores = [f"buf[O_{S}X + i] = lx", f"buf[O_{S}Y + i] = ly", f"buf[O_{S}Z + i] = lz",
              f"buf[O_{S}W + i] = buf[O_{S}W + i] * att"]

    def per_kind(kind: str) -> list[str]:
        return ["    for i in range(cnt):",
                f"        lx, ly, lz, att = light_vector{sfx}({kind}, qx, qy, qz, buf[O_PX + i], buf[O_PY + i], "
                "buf[O_PZ + i])",
                *("        " + s for s in stores)]

    lines = ["if use_vis:",
             "    for i in range(cnt):",
             f"        buf[O_{S}W + i] = {ft}(vis[np.uint64((i0 + i) * nlights + {j})])",
             "else:",
             "    for i in range(cnt):",
             f"        buf[O_{S}W + i] = ONE{sfx}",
             f"qx = {ft}(lvec[{j}, 0])", f"qy = {ft}(lvec[{j}, 1])", f"qz = {ft}(lvec[{j}, 2])",
             f"kj = kind[{j}]",
             "if kj == KIND_DIRECTIONAL:", *per_kind("KIND_DIRECTIONAL"),
             "elif kj == KIND_POINT_FALLOFF:", *per_kind("KIND_POINT_FALLOFF"),
             "else:  # a point light (the reference treats any other kind as one)", *per_kind("KIND_POINT")]
    return "\n".join(" " * indent + line for line in lines)
