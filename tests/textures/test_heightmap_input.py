"""Bad input to the height-map helpers (sjena.textures.heightmap): one InputError naming the
argument or the file, never a raw numpy / PIL / pypng traceback or a silently wrong array."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.textures import heightmap as HM

FLAT = np.tile([0.0, 0.0, 1.0], (4, 4, 1))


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
