"""Normal-map conventions, uv transforms, samplers, parallax occlusion mapping and specular
anti-aliasing, each against an independent reference: numpy decoding, analytic geometry, a real
displaced plane, a supersampled render."""

import numpy as np
import pytest

from sjena.scene import transforms as tf
from sjena.scene.model import (
    Camera,
    ColorSpace,
    Filter,
    Material,
    Node,
    NormalMapSpace,
    Parallax,
    Scene,
    SpotLight,
    Texture,
    Wrap,
)
from sjena.textures.procedural import encode_normals, normal_map_from_height

from ..helpers import angle_deg
from .small_scenes import quad_mesh, top_down_light, top_down_scene

SIZE = (48, 40)


def _ambient_light():
    """Ambient only: the colour is exactly Ma * La * colour map."""
    return SpotLight.aimed((0.0, 5.0, 0.0), (0.0, 0.0, 0.0), ambient=(1.0, 1.0, 1.0),
                           diffuse=(0.0,) * 3, specular=(0.0,) * 3, casts_shadows=False)


def _srgb_to_linear(c):
    c = np.asarray(c, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# ---------------------------------------------------------------------------------------------
# conventions


def test_two_channel_map_reconstructs_z(renderer):
    tilt = np.array([0.4, -0.3, 0.0])
    tilt[2] = np.sqrt(1 - tilt[0] ** 2 - tilt[1] ** 2)
    rg = encode_normals(np.broadcast_to(tilt, (4, 4, 3)))[..., :2]
    mat = Material(normal_map=Texture(rg, color_space="linear"))
    assert mat.normal_map_encoding.value == "xy"
    n_ws = renderer.render(top_down_scene(mat, top_down_light(), half=2.0), SIZE, aov="normal")
    # numpy reference: decode the stored red/green, rebuild z = sqrt(1 - x^2 - y^2)
    xy = rg[0, 0].astype(float) * 2 / 255 - 1
    n_ts = np.array([xy[0], xy[1], np.sqrt(1 - xy @ xy)])
    want = n_ts[0] * np.array([1.0, 0, 0]) + n_ts[1] * np.array([0, 0, -1.0]) + n_ts[2] * np.array(
        [0, 1.0, 0])
    assert angle_deg(n_ws.reshape(-1, 3), want[None]).max() < 0.05


def test_object_space_map_goes_through_the_normal_matrix(renderer):
    n_os = np.array([0.3, 0.8, -0.2])
    n_os /= np.linalg.norm(n_os)
    tex = Texture(encode_normals(np.broadcast_to(n_os, (4, 4, 3))), color_space="linear")
    mat = Material(normal_map=tex, normal_map_space="object")
    scene = top_down_scene(mat, top_down_light(), half=1.0)
    model = tf.rotation((1, 0, 0), 12.0) @ tf.scaling((1.5, 1.0, 0.7))
    scene.nodes[0].transform = model
    n_ws = renderer.render(scene, SIZE, aov="normal")
    covered = np.linalg.norm(n_ws, axis=-1) > 0.5
    decoded = tex.data[0, 0].astype(float) * 2 / 255 - 1
    want = np.linalg.inv(model[:3, :3]).T @ decoded
    assert covered.sum() > 200
    assert angle_deg(n_ws[covered], want[None]).max() < 0.05


def test_object_space_map_rejects_tangent_space_options():
    tex = Texture(np.full((2, 2, 3), 128, np.uint8), color_space="linear")
    with pytest.raises(ValueError, match="normal_map_strength"):
        Material(normal_map=tex, normal_map_space=NormalMapSpace.OBJECT, normal_map_strength=2)
    with pytest.raises(ValueError, match="normal_map_space: expected one of"):
        Material(normal_map=tex, normal_map_space="world")


def test_rotated_normal_map_transform_rotates_the_tilt_back(renderer):
    tilt = np.array([0.5, 0.0, 0.8])
    tex = Texture(encode_normals(np.broadcast_to(tilt, (4, 4, 3))), color_space="linear")
    # uv_tex = R(90 deg) uv: the mesh's +u runs along the texture's +y and the mesh's +v along
    # the texture's -x, so a tilt toward the texture's +x is a tilt toward the mesh's -v.
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    mat = Material(normal_map=tex, normal_map_transform=rot)
    n_ws = renderer.render(top_down_scene(mat, top_down_light(), half=2.0), SIZE, aov="normal")
    d = tex.data[0, 0].astype(float) * 2 / 255 - 1
    x_mesh, y_mesh = d[1], -d[0]
    want = x_mesh * np.array([1.0, 0, 0]) + y_mesh * np.array([0, 0, -1.0]) + d[2] * np.array(
        [0, 1.0, 0])
    assert angle_deg(n_ws.reshape(-1, 3), want[None]).max() < 0.05


# ---------------------------------------------------------------------------------------------
# samplers


def _left_right_texture(**kw):
    img = np.zeros((4, 4, 3), np.uint8)
    img[:, :2] = (200, 30, 30)  # left half (u < 0.5) red
    img[:, 2:] = (30, 30, 200)  # right half blue
    return Texture(img, mipmaps=False, **kw)


def _colour_columns(renderer, tex, uv_scale):
    mat = Material(ambient=(1, 1, 1), diffuse=(0, 0, 0), specular=(0, 0, 0), color_map=tex,
                   uv_scale=uv_scale)
    cam = Camera(eye=(0, 4, 0.0001), target=(0, 0, 0), up=(0, 0, -1), fov_y_deg=28.0)
    scene = Scene([Node(quad_mesh(1.0), mat)], [_ambient_light()], cam, background=(0, 0, 0))
    img = renderer.render(scene, (128, 128)).astype(int)
    covered = img.sum(axis=-1) > 0
    cols = np.flatnonzero(covered[64])
    return img[64, cols], cols


def test_mirrored_repeat_mirrors_every_other_tile(renderer):
    row, _ = _colour_columns(renderer, _left_right_texture(wrap=Wrap.MIRROR), (2.0, 2.0))
    # u runs 0..2 across the quad: red, blue | blue, red (mirrored), vs. REPEAT: red, blue, red,
    # blue.
    quarters = np.array_split(np.arange(len(row)), 4)
    red = [row[q[len(q) // 2]][0] > row[q[len(q) // 2]][2] for q in quarters]
    assert red == [True, False, False, True]
    row, _ = _colour_columns(renderer, _left_right_texture(wrap=Wrap.REPEAT), (2.0, 2.0))
    red = [row[q[len(q) // 2]][0] > row[q[len(q) // 2]][2] for q in quarters]
    assert red == [True, False, True, False]


def test_nearest_magnification_keeps_hard_texel_edges(renderer):
    nearest, _ = _colour_columns(renderer, _left_right_texture(mag_filter=Filter.NEAREST,
                                                               wrap=Wrap.CLAMP), (1.0, 1.0))
    linear, _ = _colour_columns(renderer, _left_right_texture(wrap=Wrap.CLAMP), (1.0, 1.0))
    assert len({tuple(c) for c in nearest}) == 2  # only the two texel colours
    assert len({tuple(c) for c in linear}) > 10  # a bilinear ramp between them


# ---------------------------------------------------------------------------------------------
# parallax occlusion mapping


def _gradient_texture(size=64):
    """sRGB colour map whose red is u and green is v: the colour says where it was sampled."""
    t = (np.arange(size) + 0.5) / size
    img = np.zeros((size, size, 3), np.uint8)
    img[..., 0] = np.rint(t[None, :] * 255)
    img[..., 1] = np.rint(t[::-1, None] * 255)
    img[..., 2] = 128
    return Texture(img, wrap=Wrap.CLAMP, mipmaps=False)


def _oblique_scene(material, y=0.0):
    cam = Camera(eye=(1.6, 2.2, 1.9), target=(0, 0, 0), fov_y_deg=35.0)
    node = Node(quad_mesh(1.0), material, tf.translation((0, y, 0)))
    return Scene([node], [_ambient_light()], cam, background=(0, 0, 0))


def _flat_material(**kw):
    return Material(ambient=(1, 1, 1), diffuse=(0, 0, 0), specular=(0, 0, 0),
                    color_map=_gradient_texture(), **kw)


def _interior(mask):
    """``mask`` without its border pixels (those with a 4-neighbour outside it)."""
    out = np.zeros_like(mask)
    out[1:-1, 1:-1] = (mask[1:-1, 1:-1] & mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2]
                       & mask[1:-1, 2:])
    return out


def test_parallax_on_a_constant_height_equals_the_lowered_plane(renderer):
    depth = 0.06  # texture widths; the quad is 2 m per uv unit, so 0.12 m
    height = Texture(np.zeros((8, 8), np.uint8), color_space=ColorSpace.LINEAR, wrap="clamp")
    pom = renderer.render(_oblique_scene(_flat_material(
        parallax=Parallax(depth=depth, height_map=height))), (96, 80)).astype(int)
    lowered = renderer.render(_oblique_scene(_flat_material(), y=-2.0 * depth),
                              (96, 80)).astype(int)
    plain = renderer.render(_oblique_scene(_flat_material()), (96, 80)).astype(int)
    # Compare where both show the surface, away from the silhouettes (which parallax keeps flat).
    inside = _interior((pom.sum(-1) > 0) & (lowered.sum(-1) > 0))
    assert inside.sum() > 2000
    diff = np.abs(pom - lowered)[inside]
    assert diff.max() <= 3 and diff.mean() < 0.5, (diff.max(), diff.mean())
    # and the shift is real: without parallax the picture is far off
    assert np.abs(plain - lowered)[inside].mean() > 5


def test_parallax_height_from_the_normal_maps_alpha(renderer):
    depth = 0.06
    rgba = np.zeros((8, 8, 4), np.uint8)
    rgba[..., :3] = (128, 128, 255)  # flat normals, height 0 in alpha
    flat_with_height = Texture(rgba, color_space=ColorSpace.LINEAR, wrap="clamp")
    pom = renderer.render(_oblique_scene(_flat_material(
        normal_map=flat_with_height, parallax=Parallax(depth=depth))), (96, 80)).astype(int)
    lowered = renderer.render(_oblique_scene(_flat_material(), y=-2.0 * depth),
                              (96, 80)).astype(int)
    inside = _interior((pom.sum(-1) > 0) & (lowered.sum(-1) > 0))
    assert inside.sum() > 2000
    assert np.abs(pom - lowered)[inside].mean() < 0.5


def test_parallax_on_a_ramp_equals_the_tilted_plane(renderer):
    depth = 0.05
    size = 256
    ramp = np.tile(np.rint((np.arange(size) + 0.5) / size * 255).astype(np.uint8), (size, 1))
    height = Texture(ramp, color_space=ColorSpace.LINEAR, wrap="clamp", mipmaps=False)
    pom = renderer.render(_oblique_scene(_flat_material(
        parallax=Parallax(depth=depth, height_map=height, min_steps=16, max_steps=64))),
        (96, 80)).astype(int)
    # The relief is the plane y = -2 depth (1 - u) through the quad's x range, u = (x + 1) / 2:
    # the quad rotated about the z axis through (1, 0, 0) and lowered at x = -1.
    drop = depth * 2.0  # metres at u = 0 (x = -1): the quad is 2 m per uv unit
    angle = np.degrees(np.arctan2(drop, 2.0))
    length = np.hypot(2.0, drop) / 2.0
    model = (tf.translation((1.0, 0.0, 0.0)) @ tf.rotation((0, 0, 1), angle)
             @ tf.translation((-length, 0.0, 0.0)) @ tf.scaling((length, 1.0, 1.0)))
    tilted = _oblique_scene(_flat_material())
    tilted.nodes[0].transform = model
    ref = renderer.render(tilted, (96, 80)).astype(int)
    inside = _interior((pom.sum(-1) > 0) & (ref.sum(-1) > 0))
    diff = np.abs(pom - ref)[inside]
    assert inside.sum() > 2000
    assert np.percentile(diff, 99) <= 4 and diff.mean() < 1.0, (diff.max(), diff.mean())


def _cliff_scene(self_shadow, elevation_deg):
    size = 64
    h = np.zeros((size, size), np.uint8)
    h[:, : size // 2] = 255  # u < 0.5 is the top (the polygon), u >= 0.5 the floor
    height = Texture(h, color_space=ColorSpace.LINEAR, wrap="clamp", mipmaps=False)
    mat = Material(ambient=(0.1, 0.1, 0.1), diffuse=(1, 1, 1), specular=(0, 0, 0),
                   parallax=Parallax(depth=0.05, height_map=height, self_shadow=self_shadow,
                                     shadow_steps=32))
    e = np.radians(elevation_deg)
    to_light = np.array([-np.cos(e), np.sin(e), 0.0])
    light = SpotLight.aimed(60.0 * to_light, (0, 0, 0), inner_cone_deg=5.0, outer_cone_deg=6.0,
                            ambient=(0.1,) * 3, diffuse=(1.0,) * 3, specular=(0.0,) * 3,
                            casts_shadows=False)
    cam = Camera(eye=(0, 8, 0.0001), target=(0, 0, 0), up=(0, 0, -1), fov_y_deg=15.0)
    return Scene([Node(quad_mesh(1.0), mat)], [light], cam, background=(0, 0, 0)), to_light


def test_parallax_self_shadow_falls_where_the_cliff_blocks_the_light(renderer):
    elevation = 20.0
    scene, to_light = _cliff_scene(True, elevation)
    w = h = 160
    img = renderer.render(scene, (w, h)).astype(float)
    lit_off = renderer.render(_cliff_scene(False, elevation)[0], (w, h)).astype(float)
    # Pixel columns to world x: the camera looks straight down, image right = +X.
    half_width = 8.0 * np.tan(np.radians(15.0 / 2))
    x = ((np.arange(w) + 0.5) / w * 2 - 1) * half_width
    rows = slice(h // 2 - 20, h // 2 + 20)
    dark = img[rows, :, 0].mean(axis=0) < 0.5 * lit_off[rows, :, 0].mean(axis=0)
    # The floor (depth 0.05 * 2 m = 0.1 m below the top) is in the cliff's shadow from the wall
    # at x = 0 to where a ray at the light's elevation clears the wall's top.
    depth_m = 0.05 * 2.0
    end = depth_m * abs(to_light[0]) / to_light[1]
    shadowed = x[dark]
    assert shadowed.size > 5
    pixel = 2 * half_width / w
    assert abs(shadowed.min() - 0.0) < 2 * pixel, shadowed.min()
    # The light fades over the last shadow_softness (5 %) of the relief; the 32 march samples
    # and the one-texel bilinear wall add up to a texel and a step more.
    assert abs(shadowed.max() - end) < 0.05 * end + 2.0 / 64 + 2 * pixel, (shadowed.max(), end)
    assert np.all(np.diff(np.flatnonzero(dark)) == 1)  # one band
    floor = lit_off[rows, :, 0].mean(axis=0)
    assert not (floor[floor > 0] < 0.5 * floor.max()).any()  # no shadow without self_shadow


def test_normal_mapping_off_turns_parallax_off(renderer):
    height = Texture(np.zeros((8, 8), np.uint8), color_space=ColorSpace.LINEAR, wrap="clamp")
    on = _oblique_scene(_flat_material(parallax=Parallax(depth=0.06, height_map=height)))
    plain = renderer.render(_oblique_scene(_flat_material()), (64, 48))
    assert np.array_equal(renderer.render(on, (64, 48), normal_mapping=False), plain)


def test_parallax_needs_a_height_source():
    with pytest.raises(ValueError, match="four-channel normal map"):
        Material(parallax=Parallax())
    with pytest.raises(ValueError, match="parallax.max_steps"):
        Parallax(min_steps=16, max_steps=8)


# ---------------------------------------------------------------------------------------------
# specular anti-aliasing


def _bumpy_normal_map(size=64, seed=3):
    """A tileable height field of random sinusoids (slopes roughly Gaussian), as a normal map."""
    rng = np.random.default_rng(seed)
    t = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(t, t)
    h = np.zeros((size, size))
    for _ in range(24):
        kx, ky = rng.integers(-6, 7, size=2)
        if kx == 0 and ky == 0:
            continue
        h += np.sin(2 * np.pi * (kx * u + ky * v) + rng.uniform(0, 2 * np.pi)) / np.hypot(kx, ky)
    h = (h - h.min()) / (h.max() - h.min())
    return Texture(normal_map_from_height(h, depth=0.06), color_space=ColorSpace.LINEAR)


def _distant_plane(specular_aa):
    mat = Material(ambient=(0.2,) * 3, diffuse=(0.25,) * 3, specular=(1.0,) * 3, shininess=96.0,
                   normal_map=_bumpy_normal_map(), uv_scale=(12.0, 12.0), specular_aa=specular_aa)
    plane = Node(quad_mesh(6.0), mat)
    cam = Camera(eye=(0.0, 2.5, 9.0), target=(0.0, 0.0, 0.0), fov_y_deg=30.0, near=0.5, far=40)
    # The light faces the camera across the plane: the highlight lies on the plane's distant,
    # most minified part, where mip-averaged (flattened) normals concentrate it too brightly.
    light = SpotLight.aimed((0.0, 3.5, -9.0), (0.0, 0.0, 0.0), inner_cone_deg=60.0,
                            outer_cone_deg=70.0, ambient=(0.05,) * 3, diffuse=(0.6,) * 3,
                            specular=(0.6,) * 3, casts_shadows=False)
    return Scene([plane], [light], cam, background=(0, 0, 0))


def _mean_linear(img):
    return _srgb_to_linear(img).mean()


@pytest.fixture(scope="module")
def specular_aa_numbers(renderer):
    small = (80, 60)
    k = 8
    ref_img = renderer.render(_distant_plane(True), (small[0] * k, small[1] * k))
    ref = _mean_linear(ref_img)
    with_aa = _mean_linear(renderer.render(_distant_plane(True), small))
    without = _mean_linear(renderer.render(_distant_plane(False), small))
    return ref, with_aa, without


def test_specular_aa_keeps_distant_brightness_within_5_percent(specular_aa_numbers):
    ref, with_aa, without = specular_aa_numbers
    assert abs(with_aa / ref - 1) < 0.05, (with_aa, ref)
    assert abs(without / ref - 1) > 0.10, (without, ref)  # the problem it solves is real


@pytest.mark.parametrize("mirror", [1.0, -1.0])
def test_vertex_normals_take_the_inverse_transpose_under_skew_scale_and_mirror(renderer, mirror):
    """The normal AOV of a sphere scaled unevenly (and mirrored) equals the embree reference's
    shading normals, which it transforms by inv(M)^T in numpy (the renderer derives the normal
    matrix from the model matrix on the GPU)."""
    from sjena.geometry.primitives import uv_sphere
    from sjena.reference import raycast as rc
    from sjena.reference.metrics import scored_mask
    from sjena.scene.model import Camera, Node, Scene, SpotLight

    model = (tf.rotation((0.3, 1, 0.2), 35.0) @ tf.scaling((1.6 * mirror, 0.9, 0.5))
             @ tf.rotation((1, 0, 0), 20.0))
    light = SpotLight.aimed((3, 4, 2), (0, 0, 0), outer_cone_deg=60, casts_shadows=False)
    scene = Scene([Node(uv_sphere(1.0, 48, 24), Material(), model)], [light],
                  Camera(eye=(0.5, 1.0, 4.0), target=(0, 0, 0)))
    w, h = 96, 80
    n_gl = renderer.render(scene, (w, h), aov="normal")
    ref = rc.visibility(scene, w, h, 0)
    inside = scored_mask(ref, n_dot_l_min=-2.0)  # hit, away from the silhouette
    assert inside.sum() > 1500
    # Up to a degree apart: the GPU interpolates the transformed normals before normalising,
    # the reference after (a wrong matrix is tens of degrees off, a wrong sign 180).
    angle = angle_deg(n_gl[inside], ref["normal_ws"][inside])
    assert angle.max() < 2.0 and angle.mean() < 0.25, (angle.max(), angle.mean())
