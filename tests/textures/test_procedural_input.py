"""Bad input to the procedural textures (sjena.textures.procedural): one InputError naming the
argument, never a raw numpy traceback, a silently wrong array or a process killed for memory."""

import numpy as np
import pytest

from sjena import InputError
from sjena.textures import procedural as P

# One triangle in the xy plane, facing +z, uvs = xy.
TRI_P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
TRI_N = np.tile([0.0, 0.0, 1.0], (3, 1))
TRI_UV = TRI_P[:, :2].copy()
TRI_IDX = np.array([[0, 1, 2]])
FLAT = np.tile([0.0, 0.0, 1.0], (4, 4, 1))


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
