"""Bad input to the tangent helpers (sjena.geometry.tangents): one InputError naming the
argument, never a raw numpy error or a silently wrong array (all-inf float32, bools read as
0 / 1)."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.geometry.tangents import generate_tangents, split_mirrored_vertices

from .frames import SEAM_IDX, SEAM_N, SEAM_P, SEAM_UV

GOOD = (SEAM_P, SEAM_N, SEAM_UV, SEAM_IDX)
# One triangle in the xy plane, facing +z, uvs = xy.
TRI_P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
TRI_N = np.tile([0.0, 0.0, 1.0], (3, 1))
TRI_UV = TRI_P[:, :2].copy()
TRI_IDX = np.array([[0, 1, 2]])


def with_arg(i, value):
    args = list(GOOD)
    args[i] = value
    return args


def nan_at(a, row):
    a = np.array(a, np.float64)
    a[row, 0] = np.nan
    return a


@pytest.mark.parametrize("args, match", [
    (with_arg(0, SEAM_P[:, :2]), "positions"),
    (with_arg(0, SEAM_P.reshape(-1)), "positions"),
    (with_arg(1, SEAM_N[:3]), "normals"),
    (with_arg(2, SEAM_UV[:, :1]), "uvs"),
    (with_arg(2, SEAM_UV[:3]), "uvs"),
    (with_arg(0, nan_at(SEAM_P, 1)), "positions.*NaN"),
    (with_arg(1, nan_at(SEAM_N, 2)), "normals.*NaN"),
    (with_arg(2, np.where(SEAM_UV == 1, np.inf, SEAM_UV)), "uvs.*infinity"),
    (with_arg(1, np.zeros((4, 3))), "normals.*zero"),
    (with_arg(3, SEAM_IDX.astype(np.float32)), "indices.*integers"),
    (with_arg(3, SEAM_IDX.reshape(-1)), r"indices.*\(M, 3\)"),
    (with_arg(3, np.array([[0, 1, 4]])), "indices.*range|indices.*lie"),
    (with_arg(3, np.array([[0, -1, 2]])), "indices"),
    (with_arg(0, "abc"), "positions"),
])
@pytest.mark.parametrize("fn", [generate_tangents, split_mirrored_vertices])
def test_bad_input_raises(fn, args, match):
    with pytest.raises(InputError, match=match):
        fn(*args)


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
