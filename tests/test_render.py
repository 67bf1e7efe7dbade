"""Renderer: pixels equal the formula at the pixel's point and normal; Gouraud vs per-pixel; image I/O."""

from __future__ import annotations

import math

import numpy as np
import pytest

import shadelab
from shadelab.illumination import Material
from shadelab.render import (
    Mesh,
    OrthographicCamera,
    PerspectiveCamera,
    Plane,
    Scene,
    Sphere,
    read_exr,
    read_png,
    render,
    save_image,
    srgb_decode,
    srgb_encode,
    tonemap,
)


def _sphere_scene(model, camera=None, lights=None, shadows=False):
    return Scene(
        camera=camera or PerspectiveCamera(position=(0.3, 0.4, 4.0), look_at=(0, 0, 0), fov=30.0),
        objects=[Sphere(np.array([0.0, 0.0, 0.0]), 1.0, "m")],
        materials={"m": Material.of(model)},
        lights=lights or [shadelab.PointLight((2, 3, 4), (1.0, 0.8, 0.6)), shadelab.PointLight((-3, 1, 2), 0.4)],
        width=64,
        height=48,
        shadows=shadows,
        ambient=np.array([0.2, 0.2, 0.2]),
    )


def test_sphere_pixel_equals_the_formula_at_its_point_and_normal():
    model = shadelab.get_model("blinn", ka=0.1, kd=(0.6, 0.3, 0.2), ks=0.5, n=50)
    scene = _sphere_scene(model)
    img = render(scene)
    origins, dirs = scene.camera.rays(64, 48)
    checked = 0
    for (r, c) in [(24, 32), (20, 30), (30, 36), (15, 25), (28, 40)]:
        o, d = origins[r, c], dirs[r, c]
        # independent ray–sphere intersection: |o + t d|² = 1
        b = float(o @ d)
        disc = b * b - (float(o @ o) - 1.0)
        assert disc > 0
        t = -b - math.sqrt(disc)
        P = o + t * d
        N = P / np.linalg.norm(P)
        expected = shadelab.shade(model, P, N, scene.camera.eye, scene.lights, ambient=0.2)
        np.testing.assert_allclose(img[r, c], expected, rtol=1e-6, atol=1e-7)
        checked += 1
    assert checked == 5
    assert np.all(img[0, 0] == 0)  # the background


def test_orthographic_camera_uses_parallel_view_directions():
    model = shadelab.get_model("phong", kd=0.5, ks=0.5, n=20)
    cam = OrthographicCamera(position=(0, 0, 5), look_at=(0, 0, 0), view_height=3.0)
    scene = _sphere_scene(model, camera=cam)
    img = render(scene)
    origins, dirs = cam.rays(64, 48)
    o, d = origins[24, 32], dirs[24, 32]
    b = float(o @ d)
    t = -b - math.sqrt(b * b - (float(o @ o) - 1.0))
    P = o + t * d
    expected = shadelab.shade(model, P, P, None, scene.lights, ambient=0.2, view=-d)
    np.testing.assert_allclose(img[24, 32], expected, rtol=1e-6)


def _quad_scene(shading):
    # one square of two large triangles seen from above; a point light right above its centre
    # makes a sharp highlight in the middle, far from every vertex.
    verts = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    model = shadelab.get_model("blinn", ka=0.0, kd=0.2, ks=0.8, n=200)
    # 101 pixels over a view height of 2.02: pixel centres 0, 50, 100 fall exactly on x, z = −1, 0, 1
    cam = OrthographicCamera(position=(0, 5, 0), look_at=(0, 0, 0), up=(0, 0, -1), view_height=2.02)
    return Scene(cam, [Mesh(verts, faces, normals, "m")], {"m": Material.of(model)},
                 [shadelab.PointLight((0, 2, 0), 1.0)], width=101, height=101, shading=shading, shadows=False)


def test_gouraud_and_per_pixel_agree_at_vertices_and_differ_inside():
    pix = render(_quad_scene("pixel"))
    ver = render(_quad_scene("vertex"))
    corners = [(0, 0), (0, 100), (100, 0), (100, 100)]
    for r, c in corners:
        np.testing.assert_allclose(pix[r, c], ver[r, c], rtol=1e-5)
    # the highlight at the centre exists only per pixel; Gouraud interpolates the dim corners
    assert pix[50, 50, 0] > 0.9
    assert ver[50, 50, 0] < 0.2
    assert pix[50, 50, 0] > 5 * ver[50, 50, 0]


def test_hard_shadows_darken_the_plane_below_a_sphere():
    model = shadelab.get_model("lambert", ka=0.0, kd=0.8)
    scene = Scene(
        camera=PerspectiveCamera(position=(0, 4, 0.01), look_at=(0, 0, 0), up=(0, 0, -1), fov=60),
        objects=[Sphere(np.array([0.0, 1.0, 0.0]), 0.3, "m"), Plane(np.zeros(3), np.array([0, 1.0, 0]), "m", 3.0)],
        materials={"m": Material.of(model)},
        lights=[shadelab.DirectionalLight((1, 1, 0), 1.0)],
        width=41, height=41, shadows=True,
    )
    lit = render(scene, shadows=False)
    shadowed = render(scene, shadows=True)
    # the shadow falls at x = −1 on the plane (light from +x at 45°)
    diff = lit[..., 0] - shadowed[..., 0]
    assert diff.max() > 0.5
    assert np.all(diff >= -1e-7)  # shadows only remove light


def test_tone_mapping_and_srgb():
    x = np.array([0.0, 0.5, 1.0, 3.0])
    np.testing.assert_allclose(tonemap(x, "clamp"), [0, 0.5, 1, 1])
    np.testing.assert_allclose(tonemap(x, "reinhard"), [0, 1 / 3, 0.5, 0.75])
    np.testing.assert_allclose(tonemap(x, "clamp", exposure=1.0), [0, 1, 1, 1])
    # IEC 61966-2-1 reference points
    np.testing.assert_allclose(srgb_encode(np.array([0.0031308, 0.18, 1.0])), [0.040449936, 0.461356129, 1.0],
                               rtol=1e-6)
    y = np.linspace(0, 1, 11)
    np.testing.assert_allclose(srgb_decode(srgb_encode(y)), y, atol=1e-12)


@pytest.mark.parametrize("bits", [8, 16])
def test_png_round_trip(tmp_path, bits):
    hdr = np.random.default_rng(0).uniform(0, 1, size=(5, 7, 3)).astype(np.float32)
    path = tmp_path / "x.png"
    save_image(path, hdr, bits=bits)
    back = read_png(path)
    assert back.dtype == (np.uint16 if bits == 16 else np.uint8)
    scale = 65535 if bits == 16 else 255
    np.testing.assert_allclose(back / scale, srgb_encode(hdr), atol=0.5 / scale + 1e-7)


def test_exr_round_trip_keeps_linear_values(tmp_path):
    hdr = np.random.default_rng(0).uniform(0, 20, size=(6, 4, 3)).astype(np.float32)
    path = tmp_path / "x.exr"
    save_image(path, hdr)
    np.testing.assert_array_equal(read_exr(path), hdr)
    assert [p.name for p in tmp_path.iterdir()] == ["x.exr"]  # no temporary left behind


def test_render_is_linear_in_light_intensity():
    model = shadelab.get_model("blinn_normalized", kd=0.5, ks=0.5, n=30, ka=0.0)
    a = render(_sphere_scene(model, lights=[shadelab.PointLight((2, 3, 4), 1.0)]))
    b = render(_sphere_scene(model, lights=[shadelab.PointLight((2, 3, 4), 3.0)]))
    np.testing.assert_allclose(b, 3 * a, rtol=1e-5, atol=1e-7)


def test_default_scene_renders_three_exponents():
    scene = shadelab.default_scene()
    ns = sorted(float(m.model.values["n"][0]) for m in scene.materials.values() if "n" in m.model.values)
    assert ns == [10.0, 100.0, 1000.0]
    assert len(scene.lights) == 3
    img = render(scene, width=96, height=54)
    assert img.shape == (54, 96, 3) and img.dtype == np.float32
    assert np.all(np.isfinite(img)) and img.max() > 0.5


def test_mesh_shadow_terminator_is_smooth(monkeypatch):
    """examples/mesh.toml's torus (smooth vertex normals): pixels whose interpolated normal faces the
    key light but that the light does not reach. From the flat triangles the shadow rays hit the
    neighbouring triangles near the terminator (counted here: the stair steps); started on the smooth
    surface (Hanika 2021, ``Mesh.shadow_origin``) they do not."""
    from pathlib import Path

    from shadelab.render.gbuffer import raycast
    from shadelab.render.objects import Mesh

    scene = shadelab.load_scene(Path(__file__).parents[1] / "examples" / "mesh.toml")
    key = scene.lights[0]

    def self_shadowed():
        g = raycast(scene, width=240, height=160)
        on = g.mask & (g.material_id == list(scene.materials).index("copper"))
        to_light = key.position - g.points
        to_light /= np.maximum(np.linalg.norm(to_light, axis=-1, keepdims=True), 1e-12)
        nl = np.einsum("...i,...i", g.normals, to_light)
        return [int((on & (nl > threshold) & (g.visibility[..., 0] == 0)).sum()) for threshold in (0.0, 0.05)]

    lifted = self_shadowed()
    monkeypatch.setattr(Mesh, "shadow_origin", lambda self, P, tri, u, v: P)
    flat = self_shadowed()
    assert flat[0] > 30 and flat[1] > 10  # the artefact is there without the lift
    assert lifted[0] <= flat[0] // 10 and lifted[1] == 0


def test_the_size_limit_applies_to_the_image_not_to_its_supersampled_frame(monkeypatch):
    # found by the memory benchmark: a 7680×4320 render at spp 4 was refused as 15360×8640; the frame
    # is cast band by band, so the image (and each band) must fit, not the supersampled frame
    from shadelab.render import camera, gbuffer

    scene = shadelab.default_scene()
    ref = shadelab.render(scene, width=64, height=36, spp=4, band_rows=8)
    monkeypatch.setattr(camera, "MAX_PIXELS", 64 * 36)
    monkeypatch.setattr(gbuffer, "MAX_PIXELS", 64 * 36)
    np.testing.assert_array_equal(shadelab.render(scene, width=64, height=36, spp=4, band_rows=8), ref)
    with pytest.raises(shadelab.ShadelabError, match=r"image size 65×36 exceeds the limit of 2304 pixels"):
        shadelab.render(scene, width=65, height=36, spp=4, band_rows=8)
    with pytest.raises(shadelab.ShadelabError, match=r"a band of 128×64 pixels exceeds the limit of 2304"):
        shadelab.render(scene, width=64, height=36, spp=4, band_rows=64)


@pytest.mark.parametrize("dtype", [None, np.float32])
def test_a_gbuffer_shades_each_material_on_its_pixels_and_the_background_elsewhere(dtype):
    """shade_gbuffer against shading each material's pixels here, selected with boolean masks, and the
    background colour on the others: bit for bit, with shadows (per-pixel visibility) and two materials."""
    from shadelab.render.gbuffer import raycast, shade_gbuffer

    scene = Scene(
        camera=PerspectiveCamera(position=(0, 3, 3), look_at=(0, 0, 0), fov=50),
        objects=[Sphere(np.array([0.0, 0.6, 0.0]), 0.6, "ball"),
                 Plane(np.zeros(3), np.array([0, 1.0, 0]), "floor", 2.0)],
        materials={"ball": Material.of(shadelab.get_model("blinn", kd=0.3, ks=0.5, n=40.0)),
                   "floor": Material.of(shadelab.get_model("lambert", kd=0.7))},
        lights=[shadelab.PointLight((2, 3, 1), 1.0), shadelab.DirectionalLight((-1, 2, 1), 0.5)],
        width=48, height=32, shadows=True, background=(0.1, 0.2, 0.3),
    )
    g = raycast(scene)
    expected = np.empty(g.shape + (3,))
    expected[...] = (0.1, 0.2, 0.3)
    for i, name in enumerate(g.materials):
        m = g.material_id == i
        mat = scene.materials[name]
        expected[m] = shadelab.shade(mat.model, g.points[m], g.normals[m], lights=scene.lights, ambient=scene.ambient,
                                     ka=mat.ka, visibility=g.visibility[m], view=g.view[m], dtype=dtype)
    got = shade_gbuffer(g, scene, dtype=dtype)
    assert got.dtype == np.float64 and got.shape == (32, 48, 3)
    assert (g.material_id == -1).any() and all((g.material_id == i).any() for i in range(2))
    np.testing.assert_array_equal(got, expected)
