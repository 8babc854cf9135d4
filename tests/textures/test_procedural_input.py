"""Bad input to the procedural primitives, the tangent helpers, the procedural textures and the
height-map helpers: one InputError naming the argument, never a raw numpy / PIL / pypng
traceback, a silently wrong array or a process killed for memory."""

import numpy as np
import pytest

from sjena import InputError
from sjena.geometry import primitives
from sjena.geometry.tangents import generate_tangents, split_mirrored_vertices
from sjena.textures import heightmap as HM
from sjena.textures import procedural as P

# One triangle in the xy plane, facing +z, uvs = xy.
TRI_P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
TRI_N = np.tile([0.0, 0.0, 1.0], (3, 1))
TRI_UV = TRI_P[:, :2].copy()
TRI_IDX = np.array([[0, 1, 2]])
FLAT = np.tile([0.0, 0.0, 1.0], (4, 4, 1))


# --------------------------------------------------------------------------------------------
# primitives: the vertex count is bounded, not only each count


@pytest.mark.parametrize(("make", "message"), [
    (lambda: primitives.plane(subdivisions=(16384, 16384)),
     "subdivisions: 16384x16384 = 268,468,225 vertices; at most 16,777,216"),
    (lambda: primitives.plane(subdivisions=4096), "subdivisions: 4096x4096 = 16,785,409"),
    (lambda: primitives.uv_sphere(segments=16384, rings=16384), "segments, rings: 16384x16384"),
    (lambda: primitives.torus(segments=8192, sides=4096), "segments, sides: 8192x4096"),
    (lambda: primitives.plane(size=[1.0, [2.0]]), "size: expected one or two numbers"),
])
def test_primitive_sizes_are_bounded(make, message):
    with pytest.raises(InputError, match="^" + message):
        make()


def test_each_count_may_still_reach_its_own_limit():
    assert len(primitives.plane(subdivisions=(16384, 1)).positions) == 16385 * 2


# --------------------------------------------------------------------------------------------
# tangents


def _big(a):
    return np.asarray(a, np.float64) * 1e39


@pytest.mark.parametrize(("args", "message"), [
    ((_big(TRI_P), TRI_N, TRI_UV, TRI_IDX), "positions: values must lie within"),
    ((TRI_P, _big(TRI_N), TRI_UV, TRI_IDX), "normals: values must lie within"),
    ((TRI_P, TRI_N, _big(TRI_UV), TRI_IDX), "uvs: values must lie within"),
    ((TRI_P > 0, TRI_N, TRI_UV, TRI_IDX), "positions: expected .* values, got dtype bool"),
    ((TRI_P, TRI_N, TRI_UV.astype(str), TRI_IDX), "uvs: expected .* values, got dtype <U"),
])
@pytest.mark.parametrize("fn", [generate_tangents, split_mirrored_vertices])
def test_tangent_inputs_are_numbers_in_range(fn, args, message):
    # Before: split_mirrored_vertices returned all-inf float32 arrays, and bools were 0 / 1.
    with pytest.raises(InputError, match="^" + message):
        fn(*args)


@pytest.mark.parametrize("value", ["no", 1, None])
def test_return_source_must_be_a_bool(value):
    with pytest.raises(InputError, match="^return_source: expected True or False"):
        split_mirrored_vertices(TRI_P, TRI_N, TRI_UV, TRI_IDX, return_source=value)
    assert len(split_mirrored_vertices(TRI_P, TRI_N, TRI_UV, TRI_IDX, return_source=True)) == 5


# --------------------------------------------------------------------------------------------
# procedural textures


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"wrap": "no"}, "wrap: expected True or False, got 'no'"),
    ({"wrap": None}, "wrap: expected True or False, got None"),
    ({"height": np.zeros((4, 4)) > 0}, "height: expected .* values, got dtype bool"),
    ({"height": [["1", "2"], ["3", "4"]]}, "height: expected .* values, got dtype <U1"),
    ({"height": np.where(np.eye(8) > 0, 1e308, -1e308)}, "height: slopes overflow float64"),
    ({"height": np.eye(8), "depth": 1e308}, "height: slopes overflow float64"),
])
def test_normal_map_from_height_float_arguments(kwargs, message):
    kwargs = {"height": np.zeros((4, 4)), **kwargs}
    with pytest.raises(InputError, match="^" + message):
        P.normal_map_from_height_float(**kwargs)


def test_steep_finite_slopes_give_unit_normals():
    # Slopes of 1e304 square to infinity: the normals must still be unit, not 0 or NaN.
    n = P.normal_map_from_height_float(np.eye(8), depth=1e300)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-6)


def test_decode_normals_rejects_an_empty_map_as_encode_does():
    with pytest.raises(InputError, match=r"^normals_ts: is empty \(shape \(0, 4, 3\)\)"):
        P.encode_normals(np.zeros((0, 4, 3)))
    with pytest.raises(InputError, match=r"^rgb: is empty \(shape \(0, 4, 3\)\)"):
        P.decode_normals(np.zeros((0, 4, 3), np.uint8))


def test_encode_normals_of_huge_vectors_keeps_their_direction():
    # Squaring 1e200 overflows; before, such a normal became (0, 0, 0) and encoded as grey.
    assert tuple(P.encode_normals(FLAT[:1, :1] * 1e200)[0, 0]) == (128, 128, 255)


@pytest.mark.parametrize("color", [(True, False, True), np.array([True, False, True]),
                                   (0.5, 0.5, 0.5), (1.5, 2, 3), "red", (1, 2), (1, 2, 256),
                                   (-1, 0, 0), (float("nan"), 0, 0)])
def test_checker_colours_are_8_bit_integers(color):
    with pytest.raises(InputError, match=r"^color_a: expected 3 integers in \[0, 255\]"):
        P.checker(8, 2, color_a=color)


def test_checker_takes_whole_numbers_of_any_type():
    tex = P.checker(8, 2, color_a=(230.0, np.uint8(10), np.int64(20)))
    assert tuple(tex.data[0, 0]) == (230, 10, 20)


@pytest.mark.parametrize(("normal", "message"), [
    ((True, False, True), "normal_ts: expected 3 numbers"),
    (np.array([True, False, True]), "normal_ts: expected 3 numbers"),
    ((0, 0, 0), "normal_ts: must not be the zero vector"),
    ((0, float("nan"), 1), "normal_ts: contains NaN or infinity"),
    ((0, 1), "normal_ts: expected 3 numbers, got 2"),
])
def test_constant_normal_map_names_normal_ts(normal, message):
    with pytest.raises(InputError, match="^" + message):
        P.constant_normal_map(normal)


# --------------------------------------------------------------------------------------------
# height-map helpers


@pytest.mark.parametrize("strength", ["a", None, True, -1.0, float("nan"), 1e7])
def test_normals_from_height_strength(strength):
    with pytest.raises(InputError, match=r"^strength: expected a number in \[0, 1e\+06\] "
                                         r"\(texels\), got "):
        HM.normals_from_height(np.zeros((4, 4)), strength)


@pytest.mark.parametrize(("normals", "message"), [
    (np.zeros((4, 4, 2)), r"normals_ts: expected a \(N, N, 3\) array, got shape \(4, 4, 2\)"),
    (np.zeros((4, 4)), r"normals_ts: expected a \(N, N, 3\) array, got shape \(4, 4\)"),
    (np.zeros((0, 4, 3)), r"normals_ts: is empty"),
    (np.full((4, 4, 3), np.nan), "normals_ts: contains NaN or infinity"),
    (np.zeros((4, 4, 3)), "normals_ts: contains zero-length normals"),
])
def test_height_from_normals_checks_the_field(normals, message):
    with pytest.raises(InputError, match="^" + message):
        HM.height_from_normals(normals)


def test_height_from_an_image_without_a_channel_axis_is_grey():
    grey = np.arange(16, dtype=np.uint8).reshape(4, 4)
    np.testing.assert_array_equal(HM.height_from_image(grey), grey / 255.0)
    with pytest.raises(InputError, match="^img: expected unsigned integer values, got dtype "
                                         "float64"):
        HM.height_from_image(np.zeros((4, 4, 1)))
    with pytest.raises(InputError, match="^img: expected uint8 or uint16 pixels, got uint32"):
        HM.height_from_image(np.zeros((4, 4, 1), np.uint32))


def test_normals_from_a_2d_image_name_the_file():
    with pytest.raises(InputError, match=r"^n.png: expected an 8-bit RGB normal map, got 1 "
                                         r"channel\(s\) of uint8"):
        HM.normals_from_image(np.zeros((4, 4), np.uint8), "gl", "n.png")


@pytest.mark.parametrize(("height", "message"), [
    (np.zeros((3, 3)), r"height: expected a \(4, 4\) array, got shape \(3, 3\)"),
    (np.full((4, 4), np.nan), "height: contains NaN or infinity"),
    (np.full((4, 4), 2.0), r"height: expected heights in \[0, 1\], got \[2, 2\]"),
])
def test_encode_normal_png_height_matches_the_normals(height, message):
    with pytest.raises(InputError, match="^" + message):
        HM.encode_normal_png(FLAT, "gl", height)


@pytest.mark.parametrize(("height", "message"), [
    (np.zeros((4, 4, 3)), r"height: expected a \(N, N\) array, got shape \(4, 4, 3\)"),
    (np.full((4, 4), np.nan), "height: contains NaN or infinity"),
    (np.full((4, 4), -0.5), r"height: expected heights in \[0, 1\], got \[-0.5, -0.5\]"),
    (np.zeros((4, 4)) > 0, "height: expected .* values, got dtype bool"),
])
def test_encode_height_png_checks_the_heights(height, message):
    with pytest.raises(InputError, match="^" + message):
        HM.encode_height_png(height)
