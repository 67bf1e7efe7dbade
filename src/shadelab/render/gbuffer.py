"""The seam between geometry and shading: ray cast a scene into a G-buffer, shade a G-buffer.

:func:`raycast` finds, per pixel, the nearest surface and everything the integral formula needs
there; :func:`shade_gbuffer` evaluates :func:`shadelab.shade` once per material on those pixels. The
renderer, the image loss of the fitting and the image metrics all use this one path (DESIGN.md §3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shadelab import geometry
from shadelab.errors import ShadelabError
from shadelab.illumination.lights import PointLight
from shadelab.illumination.shading import shade
from shadelab.render.camera import MAX_PIXELS, check_dims, check_size
from shadelab.render.objects import Mesh, Plane, Sphere

SHADINGS = ("pixel", "vertex")
SHADOW_OFFSET = 1e-4  # scene units; secondary rays start this far off the surface


@dataclass
class GBuffer:
    """Per-pixel surface data of a frame (or of a band of rows of it).

    Arrays have the frame's ``(rows, width)`` shape in front; pixels where ``mask`` is False (the
    background) hold zeros and ids of −1.

    Attributes
    ----------
    points, normals, view : (rows, width, 3) float64
        Hit point, unit shading normal (facing the camera for two-sided planes), unit direction to
        the viewer.
    object_id : (rows, width) int
        Index into ``objects`` (−1: background).
    material_id : (rows, width) int
        Index into ``materials`` (the scene's material names; −1: background).
    visibility : (rows, width, n_lights) float64 or None
        Hard-shadow factors (1: the light is visible), None when shadows are off.
    mask : (rows, width) bool
        Coverage: the pixel shows an object.
    tri, u, v : (rows, width) or None
        Mesh hits (per-vertex shading): triangle index and barycentric coordinates.
    objects : list
        The objects cast against (meshes when ``shading == "vertex"``).
    materials : list of str
        Material names in id order.
    shading : str
        ``"pixel"`` or ``"vertex"``.
    rows : slice
        The rows of the full frame this buffer covers.
    """

    points: np.ndarray
    normals: np.ndarray
    view: np.ndarray
    object_id: np.ndarray
    material_id: np.ndarray
    visibility: np.ndarray | None
    mask: np.ndarray
    objects: list
    materials: list
    shading: str = "pixel"
    rows: slice | None = None
    tri: np.ndarray | None = None
    u: np.ndarray | None = None
    v: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape

    def object_mask(self, name_or_index) -> np.ndarray:
        """Pixels of one object (an index into ``objects``) or one material (a material name)."""
        if isinstance(name_or_index, str):
            if name_or_index not in self.materials:
                raise ShadelabError(f"no material {name_or_index!r} in this G-buffer")
            return self.material_id == self.materials.index(name_or_index)
        return self.object_id == int(name_or_index)


def visibility(points, normals, lights, objects) -> np.ndarray:
    """Hard-shadow factors ``(..., n_lights)``: 1 where the light is visible from the point."""
    P = np.asarray(points, dtype=float)
    vis = np.ones(P.shape[:-1] + (len(lights),))
    for j, light in enumerate(lights):
        if isinstance(light, PointLight):
            to_l = light.position - P
            dist = np.linalg.norm(to_l, axis=-1)
            d = to_l / np.maximum(dist, 1e-12)[..., None]
        else:
            d = np.broadcast_to(light.direction, P.shape)
            dist = np.full(P.shape[:-1], np.inf)
        # offset along the normal on the light's side, so the ray does not hit its own surface
        side = np.sign(np.einsum("...i,...i", normals, d))[..., None]
        o = P + SHADOW_OFFSET * side * normals
        blocked = np.zeros(P.shape[:-1], dtype=bool)
        for obj in objects:
            blocked |= np.isfinite(obj.intersect(o, d, dist).t)
        vis[..., j] = ~blocked
    return vis


def _surface_normal(obj, P, d, hit, k_mask):
    if isinstance(obj, Sphere):
        return obj.normal(P)
    if isinstance(obj, Plane):
        n = np.broadcast_to(obj.normal, P.shape)
        # two-sided plane: shade the side that faces the ray
        flip = np.einsum("...i,...i", n, d) > 0
        return np.where(flip[..., None], -n, n)
    return geometry.normalize(obj.interpolate(obj.vertex_normals, hit.tri[k_mask], hit.u[k_mask], hit.v[k_mask]))


def scene_objects(scene, shading: str) -> list:
    """The objects to cast against: analytic ones, or meshes (icospheres, gridded planes) for per-vertex
    (Gouraud) shading."""
    if shading not in SHADINGS:
        raise ShadelabError(f"unknown shading {shading!r}; choose one of: {', '.join(SHADINGS)}")
    return [o.to_mesh() for o in scene.objects] if shading == "vertex" else list(scene.objects)


def raycast(scene, *, width=None, height=None, shading=None, shadows=None, rows: slice | None = None,
            objects: list | None = None) -> GBuffer:
    """Ray cast ``scene`` into a :class:`GBuffer` of ``height × width`` pixels (or the band ``rows``).

    ``width``, ``height``, ``shading`` and ``shadows`` default to the scene's settings. ``objects``:
    the result of :func:`scene_objects`, to reuse meshes across bands. With ``rows``, the frame may be
    larger than an image held whole (a supersampled frame, cast band by band): the band is what must fit.
    """
    if rows is None:
        w, h = check_size(width or scene.width, height or scene.height)
        rows = slice(0, h)
    else:
        w, h = check_dims(width or scene.width, height or scene.height)
        rows = slice(*slice(rows.start, rows.stop).indices(h)[:2])
        if w * (rows.stop - rows.start) > MAX_PIXELS:
            raise ShadelabError(f"a band of {w}×{rows.stop - rows.start} pixels exceeds the limit of {MAX_PIXELS}")
    shading = shading or scene.shading
    shadows = scene.shadows if shadows is None else shadows
    objects = scene_objects(scene, shading) if objects is None else objects
    lights = list(scene.lights)
    names = list(scene.materials)
    origins, dirs = scene.camera.rays(w, h, rows=rows)
    o = np.ascontiguousarray(origins).reshape(-1, 3)
    d = np.ascontiguousarray(dirs).reshape(-1, 3)
    n = len(d)
    best = np.full(n, np.inf)
    which = np.full(n, -1)
    hits = []
    for k, obj in enumerate(objects):
        hit = obj.intersect(o, d)
        closer = hit.t < best
        best = np.where(closer, hit.t, best)
        which[closer] = k
        hits.append(hit)
    mask = which >= 0
    P = np.zeros((n, 3))
    N = np.zeros((n, 3))
    V = np.zeros((n, 3))
    mat = np.full(n, -1)
    tri = u = v = None
    if shading == "vertex":
        tri, u, v = np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n)
    P[mask] = o[mask] + best[mask, None] * d[mask]
    V[mask] = geometry.normalize(-d[mask])
    for k, obj in enumerate(objects):
        m = which == k
        if not m.any():
            continue
        mat[m] = names.index(obj.material)
        N[m] = _surface_normal(obj, P[m], d[m], hits[k], m)
        if tri is not None:
            tri[m], u[m], v[m] = hits[k].tri[m], hits[k].u[m], hits[k].v[m]
    vis = None
    if shadows and lights:
        S = P.copy()  # shadow-ray origins: mesh hits lifted onto their smooth surface
        for k, obj in enumerate(objects):
            m = which == k
            if m.any() and isinstance(obj, Mesh):
                S[m] = obj.shadow_origin(P[m], hits[k].tri[m], hits[k].u[m], hits[k].v[m])
        vis = np.ones((n, len(lights)))
        vis[mask] = visibility(S[mask], N[mask], lights, objects)
    shape = (rows.stop - rows.start, w)

    def grid(a):
        return None if a is None else a.reshape(shape + a.shape[1:])

    return GBuffer(grid(P), grid(N), grid(V), grid(which), grid(mat), grid(vis), grid(mask), objects, names,
                   shading, rows, grid(tri), grid(u), grid(v))


def vertex_colors(scene, objects, materials=None, *, backend: str = "auto", dtype=None) -> dict:
    """Per-vertex (Gouraud) colours of each mesh of ``objects``: the integral formula at its vertices."""
    materials = scene.materials if materials is None else materials
    lights = list(scene.lights)
    eye = scene.camera.eye
    forward = None
    if eye is None:
        _, dirs = scene.camera.rays(1, 1)
        forward = dirs[0, 0]
    colors = {}
    for k, obj in enumerate(objects):
        P, N = obj.vertices, obj.vertex_normals
        V = geometry.normalize(eye - P) if eye is not None else np.broadcast_to(-forward, P.shape)
        vis = visibility(P, N, lights, objects) if scene.shadows and lights else None
        mat = materials[obj.material]
        colors[k] = shade(mat.model, P, N, lights=lights, ambient=scene.ambient, ka=mat.ka, visibility=vis,
                          view=V, backend=backend, dtype=dtype)
    return colors


def shade_gbuffer(gbuffer: GBuffer, scene, materials=None, *, backend: str = "auto", dtype=None,
                  vertex_colors_: dict | None = None) -> np.ndarray:
    """Linear HDR RGB ``(rows, width, 3)`` of a G-buffer: :func:`shadelab.shade` per material on its
    pixels, the scene's background elsewhere.

    ``materials`` (name → Material) replaces the scene's materials (e.g. another model, fitted
    parameters, a measured BRDF) without ray casting again. Per-vertex G-buffers interpolate the
    colours of :func:`vertex_colors` (computed here unless given).
    """
    materials = scene.materials if materials is None else materials
    g = gbuffer
    out = np.empty(g.shape + (3,))
    out[...] = np.asarray(scene.background, dtype=float)
    lights = list(scene.lights)
    if g.shading == "vertex":
        colors = vertex_colors_ if vertex_colors_ is not None else vertex_colors(
            scene, g.objects, materials, backend=backend, dtype=dtype)
        for k, obj in enumerate(g.objects):
            m = g.object_id == k
            if m.any():
                out[m] = obj.interpolate(colors[k], g.tri[m], g.u[m], g.v[m])
        return out
    # a material's pixels by their flat indices, gathered with take and written back as 24-byte rows: boolean
    # masks of the (rows, width, 3) arrays took 60-70 % of this function at 384-768 pixels wide (2026-12-22)
    ids = g.material_id.reshape(-1)
    rows_out = out.reshape(-1, 3).view(_ROW3).reshape(-1)
    for i, name in enumerate(g.materials):
        idx = np.flatnonzero(ids == i)
        if not idx.size:
            continue
        mat = materials[name]
        vis = None if g.visibility is None else _gather(g.visibility, idx)
        rgb = shade(mat.model, _gather(g.points, idx), _gather(g.normals, idx), lights=lights, ambient=scene.ambient,
                    ka=mat.ka, visibility=vis, view=_gather(g.view, idx), backend=backend, dtype=dtype)
        rows_out[idx] = np.ascontiguousarray(rgb, dtype=np.float64).view(_ROW3).reshape(-1)
    return out


#: an RGB float64 pixel as one element (a scatter of whole pixels)
_ROW3 = np.dtype((np.void, 24))


def _gather(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The pixels ``idx`` (flat indices) of a per-pixel array ``(rows, width, k)``: ``(len(idx), k)``."""
    return np.take(a.reshape(a.shape[0] * a.shape[1], a.shape[-1]), idx, axis=0)  # (-1, 0): ambiguous
