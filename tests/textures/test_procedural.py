"""Tests of the procedural textures and the normal-map encode/decode conventions.

Texel (r, c) of an H x W image sits at u = (c + 0.5) / W, v = 1 - (r + 0.5) / H (row 0 at the top).
Expected normals below are worked out by hand from the surface z = depth * h(u, v), whose normal
is proportional to (-dz/du, -dz/dv, 1).
"""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.scene.model import ColorSpace, Material, NormalMapConvention, Texture
from sjena.textures import procedural as P


def uv_grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    u = (np.arange(w) + 0.5) / w
    v = 1.0 - (np.arange(h) + 0.5) / h
    return np.broadcast_to(u[None, :], (h, w)), np.broadcast_to(v[:, None], (h, w))


def seam_is_smooth(img: np.ndarray, axis: int) -> tuple[float, float, float]:
    """(max |wrapped difference|, max and 99th percentile of |interior differences|)."""
    a = img.astype(np.float64)
    first = np.take(a, 0, axis=axis)
    last = np.take(a, -1, axis=axis)
    wrapped = np.abs(first - last)
    interior = np.abs(np.diff(a, axis=axis))
    return float(wrapped.max()), float(interior.max()), float(np.percentile(interior, 99))


def assert_seam_continues(img: np.ndarray, axis: int, eps: float) -> None:
    """Line by line, the step across the wrap (last -> first) is no larger than twice the steps
    just inside it (second-last -> last, first -> second) plus ``eps``: a smooth periodic image
    passes, a seam (even a small noise offset where the field is otherwise flat) fails."""
    a = img.astype(np.float64)
    first, second = np.take(a, 0, axis=axis), np.take(a, 1, axis=axis)
    last, penult = np.take(a, -1, axis=axis), np.take(a, -2, axis=axis)
    seam = np.abs(first - last)
    inside = np.maximum(np.abs(second - first), np.abs(last - penult))
    bad = seam > 2 * inside + eps
    assert not bad.any(), f"{bad.sum()} lines jump at the seam, worst {seam[bad].max():.4g}"


# --------------------------------------------------------------------------------------------
# bricks


def test_brick_height_shape_dtype_range():
    h = P.brick_height(128, seed=3)
    assert h.shape == (128, 128)
    assert h.dtype == np.float32
    assert h.min() == 0.0  # mortar grooves sit exactly at 0
    assert 0.9 < h.max() <= 1.0  # brick faces at ~1
    # Both mortar and brick face cover a real share of the texture.
    assert 0.1 < (h == 0).mean() < 0.7
    assert (h > 0.85).mean() > 0.05


def test_brick_height_bevel_is_a_ramp_not_a_step():
    h = P.brick_height(256, bevel=0.03)
    # A 0.03-wide ramp spans ~7.7 texels at 256: many intermediate heights, no jumps near 1.
    assert ((h > 0.1) & (h < 0.8)).mean() > 0.05
    assert np.abs(np.diff(h, axis=1)).max() < 0.35
    sharp = P.brick_height(256, bevel=0.0)
    assert np.abs(np.diff(sharp, axis=1)).max() > 0.5


def test_running_bond_offsets_alternate_rows_by_half_a_brick():
    size, rows, cols = 256, 8, 4
    h = P.brick_height(size, rows=rows, cols=cols, mortar=0.04)
    course = size // rows
    brick_w = size // cols

    def joint_centres(row: int) -> np.ndarray:
        line = h[row] == 0
        # centres of runs of mortar texels along the line
        edges = np.flatnonzero(np.diff(np.r_[False, line, False].astype(int)))
        starts, ends = edges[::2], edges[1::2]
        return (starts + ends - 1) / 2.0

    even = joint_centres(course // 2)  # middle of course 0 (top)
    odd = joint_centres(course + course // 2)  # middle of course 1
    # Course 0 has head joints straddling u = 0, 1/4, 1/2, 3/4 (so the runs at the image edges
    # are cut in half); course 1 has them at 1/8, 3/8, 5/8, 7/8 of the width.
    interior_even = even[(even > 2) & (even < size - 3)]
    np.testing.assert_allclose(interior_even, np.arange(1, cols) * brick_w - 0.5, atol=0.6)
    np.testing.assert_allclose(odd, (np.arange(cols) + 0.5) * brick_w - 0.5, atol=0.6)
    # The top row lies in a bed joint (the seam is mortar).
    assert (h[0] == 0).all() and (h[-1] == 0).all()


@pytest.mark.parametrize("axis", [0, 1])
def test_brick_height_tiles(axis):
    h = P.brick_height(256, seed=5)
    wrapped, interior_max, _ = seam_is_smooth(h, axis)
    assert wrapped <= interior_max
    # The seam must be no rougher than the interior *in the same place*: shift the image so the
    # seam lands in the middle and check the middle line against its neighbours.
    rolled = np.roll(h, h.shape[axis] // 2 + 1, axis=axis)
    w2, _, _ = seam_is_smooth(rolled, axis)
    assert w2 <= interior_max
    # Line by line: odd courses are cut mid-face by the left/right seam, where only the smooth
    # roughness noise varies, so any offset of that noise at the seam shows here.
    assert_seam_continues(h, axis, eps=2e-3)
    assert_seam_continues(rolled, axis, eps=2e-3)


@pytest.mark.parametrize("axis", [0, 1])
def test_brick_color_tiles(axis):
    c = P.brick_color(256, seed=5)
    for k in range(3):
        wrapped, interior_max, _ = seam_is_smooth(c[..., k], axis)
        assert wrapped <= interior_max
        # +2: 8-bit rounding on both sides of the seam
        assert_seam_continues(c[..., k], axis, eps=2.0)
    # Every other course is split by the left/right seam: the same brick must continue across it
    # (same per-brick tone), so the mean colour step across the seam is interior-sized.
    a = c.astype(np.float64)
    across = np.abs(np.take(a, 0, axis=axis) - np.take(a, -1, axis=axis)).mean()
    inside = np.abs(np.diff(a, axis=axis)).mean()
    assert across <= 3 * inside + 1.0


def test_brick_faces_vary_per_brick_and_are_smooth():
    # 8 courses of 32 texels, 4 bricks of 64 texels at 256: the flat face of each brick lies
    # within +-2 rows and +-15 columns of its centre (mortar 0.02 + bevel 0.03 from each edge).
    size = 256
    h = P.brick_height(size, rows=8, cols=4, mortar=0.04, bevel=0.03, seed=1)
    means = []
    for i in range(8):
        rc = i * 32 + 16
        for j in range(4):
            cc = j * 64 + 32 + 32 * (i % 2)  # odd courses shifted by half a brick
            patch = np.take(h[rc - 2:rc + 3], np.arange(cc - 15, cc + 16) % size, axis=1)
            assert patch.min() > 0.85  # the face is near 1
            # roughness is smooth noise, not per-texel speckle
            assert np.abs(np.diff(patch, axis=1)).max() < 0.01
            assert np.abs(np.diff(patch, axis=0)).max() < 0.01
            means.append(patch.mean())
    assert np.std(means) > 0.005  # bricks sit at different levels


def test_odd_course_split_by_seam_is_one_brick():
    # Course 1 is shifted by half a brick, so its first and last half-bricks are the same brick.
    c = P.brick_color(256, rows=8, cols=4, seed=11).astype(np.float64)
    band = c[32 + 10:64 - 10]  # inside course 1, away from bed joints
    left = band[:, 3:20].mean(axis=(0, 1))
    right = band[:, -20:-3].mean(axis=(0, 1))
    np.testing.assert_allclose(left, right, atol=12)


def test_brick_color_layout_matches_height():
    size = 256
    h = P.brick_height(size, seed=2)
    c = P.brick_color(size, seed=2).astype(np.int32)
    assert c.shape == (size, size, 3)
    mortar = c[h == 0]
    brick = c[h > 0.8]
    # Mortar: light grey (bright, nearly neutral).
    assert mortar.mean() > 170
    assert np.abs(mortar[:, 0] - mortar[:, 2]).mean() < 20
    # Brick faces: red-brown, red clearly above green and blue.
    assert (brick[:, 0] > brick[:, 1] + 30).mean() > 0.95
    assert (brick[:, 1] >= brick[:, 2] - 5).mean() > 0.9
    # Per-brick variety: the brick tones are not all the same.
    assert brick[:, 0].std() > 8


def test_brick_color_dtype():
    c = P.brick_color(64)
    assert c.dtype == np.uint8 and c.shape == (64, 64, 3)


def test_determinism_and_seeds():
    np.testing.assert_array_equal(P.brick_height(64, seed=7), P.brick_height(64, seed=7))
    np.testing.assert_array_equal(P.brick_color(64, seed=7), P.brick_color(64, seed=7))
    assert not np.array_equal(P.brick_height(64, seed=7), P.brick_height(64, seed=8))
    assert not np.array_equal(P.brick_color(64, seed=7), P.brick_color(64, seed=8))
    # The seed changes the surface detail, not the brick layout.
    assert np.array_equal(P.brick_height(64, seed=7) == 0, P.brick_height(64, seed=8) == 0)


def test_brick_argument_errors():
    with pytest.raises(InputError, match="rows"):
        P.brick_height(64, rows=7)
    with pytest.raises(InputError, match="mortar"):
        P.brick_height(64, mortar=0.5)
    with pytest.raises(InputError, match="bevel"):
        P.brick_height(64, bevel=0.2)
    with pytest.raises(InputError, match="seed"):
        P.brick_color(64, seed=1.5)
    with pytest.raises(InputError, match="size"):
        P.brick_color(2)


# --------------------------------------------------------------------------------------------
# normal map from height: analytic fields


def test_ramp_along_u_gives_exact_tilt():
    a, depth = 0.8, 0.5
    u, _ = uv_grid(16, 16)
    n = P.normal_map_from_height_float(a * u, depth=depth, wrap=False)
    # z = depth * a * u: dz/du = 0.4, dz/dv = 0 -> n = (-0.4, 0, 1) / sqrt(1.16).
    expected = np.array([-0.4, 0.0, 1.0]) / np.sqrt(1.16)
    assert n.dtype == np.float32 and n.shape == (16, 16, 3)
    np.testing.assert_allclose(n.reshape(-1, 3), np.tile(expected, (256, 1)), atol=1e-6)


def test_ramp_along_v_tilts_toward_minus_v():
    # Height increasing toward the TOP row (v grows toward row 0). The slope rises in +v, so the
    # surface faces back toward -v: y < 0, and the GL-encoded green is below 128.
    b, depth = 0.6, 0.5
    _, v = uv_grid(16, 16)
    n = P.normal_map_from_height_float(b * v, depth=depth, wrap=False)
    # dz/dv = 0.3 -> n = (0, -0.3, 1) / sqrt(1.09)
    expected = np.array([0.0, -0.3, 1.0]) / np.sqrt(1.09)
    np.testing.assert_allclose(n.reshape(-1, 3), np.tile(expected, (256, 1)), atol=1e-6)
    rgb = P.normal_map_from_height(b * v, depth=depth, convention="gl", wrap=False)
    assert (rgb[..., 1] < 128).all()
    assert (rgb[..., 0] == 128).all()
    # ... and a height that grows down the image (toward the bottom row) tilts it toward +v.
    rgb_down = P.normal_map_from_height(-b * v, depth=depth, wrap=False)
    assert (rgb_down[..., 1] > 128).all()


def test_ramp_on_non_square_map_uses_uv_units():
    # h = v on a 32-row x 64-column map: dh/dv = 1 in uv units whatever the aspect ratio, so the
    # tilt equals the square case (u and v are treated as the same unit).
    _, v = uv_grid(32, 64)
    n = P.normal_map_from_height_float(v, depth=0.25, wrap=False)
    expected = np.array([0.0, -0.25, 1.0]) / np.sqrt(1.0625)
    np.testing.assert_allclose(n.reshape(-1, 3), np.tile(expected, (32 * 64, 1)), atol=1e-6)


def test_depth_zero_is_flat():
    h = P.brick_height(32)
    rgb = P.normal_map_from_height(h, depth=0.0)
    assert (rgb == np.array([128, 128, 255], dtype=np.uint8)).all()


@pytest.mark.parametrize("wrap", [True, False])
def test_sinusoid_matches_analytic_derivative(wrap):
    H = W = 128
    ku, kv, depth = 3, 2, 0.05
    u, v = uv_grid(H, W)
    h = np.sin(2 * np.pi * ku * u) + 0.5 * np.cos(2 * np.pi * kv * v)
    dh_du = 2 * np.pi * ku * np.cos(2 * np.pi * ku * u)
    dh_dv = -np.pi * kv * np.sin(2 * np.pi * kv * v)
    n = P.normal_map_from_height_float(h, depth=depth, wrap=wrap).astype(np.float64)
    # Recover the slopes from the normal: n ~ (-dz/du, -dz/dv, 1).
    slope_u = -n[..., 0] / n[..., 2]
    slope_v = -n[..., 1] / n[..., 2]
    # Central differences of sin(k x) underestimate by sin(k dx)/(k dx) ~ 1 - (k dx)^2 / 6.
    rel_u = (2 * np.pi * ku / W) ** 2 / 6
    rel_v = (2 * np.pi * kv / H) ** 2 / 6
    tol_u = 1.5 * rel_u * depth * 2 * np.pi * ku + 1e-6
    tol_v = 1.5 * rel_v * depth * np.pi * kv + 1e-6
    inner = (slice(1, -1), slice(1, -1))
    np.testing.assert_allclose(slope_u[inner], depth * dh_du[inner], rtol=0, atol=tol_u)
    np.testing.assert_allclose(slope_v[inner], depth * dh_dv[inner], rtol=0, atol=tol_v)
    if wrap:
        # Wrapping treats the periodic field as periodic: the edges are as accurate as inside.
        np.testing.assert_allclose(slope_u, depth * dh_du, rtol=0, atol=tol_u)
        np.testing.assert_allclose(slope_v, depth * dh_dv, rtol=0, atol=tol_v)
    else:
        # One-sided at the edges: the forward / backward difference of neighbouring texels,
        # in uv units (one texel is 1/W in u, 1/H in v; v falls as the row index grows).
        np.testing.assert_allclose(slope_u[:, 0], depth * (h[:, 1] - h[:, 0]) * W, atol=1e-6)
        np.testing.assert_allclose(slope_u[:, -1], depth * (h[:, -1] - h[:, -2]) * W, atol=1e-6)
        np.testing.assert_allclose(slope_v[0], -depth * (h[1] - h[0]) * H, atol=1e-6)
        np.testing.assert_allclose(slope_v[-1], -depth * (h[-1] - h[-2]) * H, atol=1e-6)


def test_wrap_uses_the_opposite_edge():
    # A single bump in the first column: with wrap, the last column sees it (height rising to
    # the right -> tilt toward -u, red < 128); without wrap the last column stays flat.
    h = np.zeros((8, 8))
    h[:, 0] = 1.0
    wrapped = P.normal_map_from_height_float(h, depth=0.1, wrap=True)
    clamped = P.normal_map_from_height_float(h, depth=0.1, wrap=False)
    assert (wrapped[:, -1, 0] < -0.1).all()
    np.testing.assert_allclose(clamped[:, -1], np.tile([0, 0, 1], (8, 1)), atol=1e-7)


# --------------------------------------------------------------------------------------------
# encoding conventions


def test_dx_flips_only_green():
    h = P.brick_height(64, seed=1)
    gl = P.normal_map_from_height(h, depth=0.05, convention="gl").astype(np.int32)
    dx = P.normal_map_from_height(h, depth=0.05, convention=NormalMapConvention.DX)
    dx = dx.astype(np.int32)
    np.testing.assert_array_equal(gl[..., 0], dx[..., 0])
    np.testing.assert_array_equal(gl[..., 2], dx[..., 2])
    # 255 - g, up to a rounding tie (x.5 rounds to even on both sides).
    assert np.abs(dx[..., 1] - (255 - gl[..., 1])).max() <= 1
    assert (gl[..., 1] != dx[..., 1]).any()
    # Both decode to the same vectors under their own convention.
    np.testing.assert_allclose(P.decode_normals(gl.astype(np.uint8), "gl"),
                               P.decode_normals(dx.astype(np.uint8), "dx"), atol=1.5 / 127)


def test_encode_known_values():
    n = np.array([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]])
    np.testing.assert_array_equal(P.encode_normals(n, "gl"),
                                  [[[128, 128, 255], [255, 128, 128], [128, 0, 128]]])
    np.testing.assert_array_equal(P.encode_normals(n, "dx"),
                                  [[[128, 128, 255], [255, 128, 128], [128, 255, 128]]])


@pytest.mark.parametrize("convention", ["gl", "dx"])
def test_encode_decode_round_trip(convention):
    rng = np.random.default_rng(0)
    n = rng.normal(size=(64, 64, 3))
    n[..., 2] = np.abs(n[..., 2])  # tangent-space normals face out of the surface
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    rgb = P.encode_normals(n, convention)
    assert rgb.dtype == np.uint8 and rgb.shape == (64, 64, 3)
    back = P.decode_normals(rgb, convention)
    assert back.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(back, axis=-1), 1.0, atol=1e-6)
    assert np.linalg.norm(back - n, axis=-1).max() < 1 / 127


def test_convention_errors():
    with pytest.raises(InputError, match="convention"):
        P.encode_normals(np.ones((1, 1, 3)), "opengl")
    with pytest.raises(InputError, match="zero"):
        P.encode_normals(np.zeros((1, 1, 3)), "gl")
    with pytest.raises(InputError, match="uint8"):
        P.decode_normals(np.zeros((1, 1, 3), dtype=np.float32))
    with pytest.raises(InputError, match="height"):
        P.normal_map_from_height(np.zeros(5))
    assert P.encode_normals(np.ones((1, 1, 3)), "GL").shape == (1, 1, 3)


# --------------------------------------------------------------------------------------------
# constant maps, checker, brick textures


@pytest.mark.parametrize("normal", [(0, 0, 1), (1, 0, 1), (0, -2, 1), (0.3, 0.4, 0.5),
                                    (-1, 1, 0.2)])
def test_constant_normal_map_decodes_to_the_normal(normal):
    tex = P.constant_normal_map(normal, size=4)
    assert isinstance(tex, Texture)
    assert tex.color_space is ColorSpace.LINEAR
    assert tex.data.shape == (4, 4, 3)
    assert (tex.data == tex.data[0, 0]).all()
    want = np.asarray(normal, dtype=np.float64) / np.linalg.norm(normal)
    got = P.decode_normals(tex.data, "gl")
    assert np.linalg.norm(got - want, axis=-1).max() < 0.01


def test_flat_normal_map():
    tex = P.flat_normal_map(8)
    assert tex.data.shape == (8, 8, 3) and tex.color_space is ColorSpace.LINEAR
    assert (tex.data == np.array([128, 128, 255], dtype=np.uint8)).all()
    Material(normal_map=tex)  # accepted as a normal map (linear)


def test_checker_corners_and_squares():
    a, b = (230, 10, 20), (5, 40, 200)
    tex = P.checker(64, squares=8, color_a=a, color_b=b)
    assert isinstance(tex, Texture) and tex.color_space is ColorSpace.SRGB
    d = tex.data
    assert d.shape == (64, 64, 3) and d.dtype == np.uint8
    assert tuple(d[0, 0]) == a  # top-left square is color_a
    assert tuple(d[0, -1]) == b  # 8 squares: the top-right square (0, 7) is the other colour
    assert tuple(d[-1, 0]) == b
    assert tuple(d[-1, -1]) == a
    # Squares are 8 texels: the colour changes exactly at column 8 and row 8.
    assert tuple(d[0, 7]) == a and tuple(d[0, 8]) == b
    assert tuple(d[7, 0]) == a and tuple(d[8, 0]) == b
    assert tuple(d[8, 8]) == a
    assert (d == np.array(a, dtype=np.uint8)).all(axis=-1).mean() == 0.5


def test_checker_defaults():
    d = P.checker().data
    assert d.shape == (256, 256, 3)
    assert tuple(d[0, 0]) == (230, 230, 230) and tuple(d[0, 32]) == (40, 40, 40)


def test_brick_textures():
    color, normal = P.brick_textures(64, seed=4, depth=0.03)
    assert color.name == "brick_color" and normal.name == "brick_normal"
    assert color.color_space is ColorSpace.SRGB
    assert normal.color_space is ColorSpace.LINEAR
    assert color.data.shape == (64, 64, 3) and normal.data.shape == (64, 64, 3)
    np.testing.assert_array_equal(color.data, P.brick_color(64, seed=4))
    np.testing.assert_array_equal(
        normal.data, P.normal_map_from_height(P.brick_height(64, seed=4), 0.03, "gl"))
    Material(color_map=color, normal_map=normal)
    _, dx = P.brick_textures(64, seed=4, depth=0.03, convention="dx")
    np.testing.assert_array_equal(dx.data[..., 0], normal.data[..., 0])


def test_brick_normals_point_out_of_brick_edges():
    # Along a brick course the left edge of a brick rises to the right (tilt -u: red < 128) and
    # the right edge falls (tilt +u: red > 128); the mortar and the face centre are flat.
    size = 256
    h = P.brick_height(size, rows=8, cols=4, seed=0)
    n = P.normal_map_from_height_float(h, depth=0.02)
    row = 16  # middle of course 0: bricks span columns 0..63, 64..127, ...
    x = n[row, :, 0]
    assert x[64 + 8] < -0.05  # left bevel of the second brick
    assert x[128 - 8] > 0.05  # right bevel of the second brick
    assert abs(x[64]) < 1e-6  # mortar joint centre
    # Top edge of a brick: height grows downward (toward -v), so the normal tilts toward +v.
    y = n[:, 96, 1]
    assert y[8] > 0.05 and y[32 - 8] < -0.05


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"color_space": "rgb"}, "brick.color_space: expected one of 'srgb', 'linear', got 'rgb'"),
    ({"wrap": "tile"}, "brick.wrap: expected one of 'repeat', 'clamp', 'mirror', got 'tile'"),
    ({"wrap_v": 3}, "brick.wrap_v: expected one of 'repeat', 'clamp', 'mirror', got 3"),
    ({"mag_filter": "cubic"}, "brick.mag_filter: expected one of 'nearest', 'linear'"),
    ({"mip_filter": None}, "brick.mip_filter: expected one of 'nearest', 'linear', got None"),
])
def test_texture_enum_fields_name_the_field_and_the_choices(kwargs, message):
    with pytest.raises(InputError, match=message):
        Texture(np.zeros((2, 2, 3), np.uint8), name="brick", **kwargs)


def test_enum_fields_take_names_in_any_case():
    t = Texture(np.zeros((2, 2, 3), np.uint8), color_space="Linear", wrap="CLAMP")
    assert (t.color_space, t.wrap, t.wrap_v) == (ColorSpace.LINEAR,) + (t.wrap,) * 2
    assert t.wrap.value == "clamp"
    m = Material(name="m", normal_map_convention="DX")
    assert m.normal_map_convention is NormalMapConvention.DX
    with pytest.raises(InputError, match="m.normal_map_convention: expected one of 'gl', 'dx'"):
        Material(name="m", normal_map_convention="directx")


def _png_header_only(path, width, height):
    """A PNG whose header claims width x height and whose data is one empty chunk: what a
    corrupt or malicious file looks like to Pillow before it decodes anything."""
    import struct
    import zlib

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data)))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", b"")
                     + chunk(b"IEND", b""))


def test_images_beyond_a_texture_side_are_refused_before_decoding(tmp_path):
    from PIL import Image

    from sjena.textures.heightmap import read_image

    bomb = tmp_path / "bomb.png"
    _png_header_only(bomb, 20000, 20000)  # 400 M pixels: Pillow's DecompressionBombError
    with pytest.raises(InputError, match=r"bomb.png: texture is larger than 16384 x 16384 "
                                         r"texels \(or its header is corrupt\); downscale it"):
        read_image(bomb, "texture")
    wide = tmp_path / "wide.png"
    Image.fromarray(np.zeros((1, 16385), np.uint8)).save(wide)  # a real, tiny file
    with pytest.raises(InputError, match=r"wide.png: height map is 16385 x 1 texels, more than "
                                         r"16384 on a side; downscale it"):
        read_image(wide, "height map")
    Image.fromarray(np.zeros((1, 16384), np.uint8)).save(wide)
    assert read_image(wide, "height map").shape == (1, 16384, 1)


@pytest.mark.parametrize(("make", "message"), [
    (lambda: P.checker(size=100000), r"size: expected an integer in \[8, 16384\], got 100000"),
    (lambda: P.brick_height(size=60000), r"size: expected an integer in \[8, 16384\]"),
    (lambda: P.brick_color(size=64, rows=10**9), r"rows: expected an integer in \[2, 16384\]"),
])
def test_procedural_sizes_are_bounded(make, message):
    with pytest.raises(InputError, match=message):
        make()
