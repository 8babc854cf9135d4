"""Bad input to the transform helpers (sjena.scene.transforms): one InputError naming the
argument, never a numpy traceback, never a matrix computed from a wrong guess (a NaN, a zero
axis, a zero scale); and the matrices they must keep computing."""

import math

import numpy as np
import pytest

import sjena
from sjena import InputError
from sjena.scene import transforms as tf

from ..helpers import raises_input_error

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(("make", "message"), [
    (lambda: tf.translation((1, 2)), "offset: expected 3 numbers, got 2"),
    (lambda: tf.translation("abc"), "offset: expected 3 numbers, got 'abc'"),
    (lambda: tf.translation((NAN, 0, 0)), "offset: contains NaN or infinity"),
    (lambda: tf.translation((True, 0, 0)), "offset: expected 3 numbers"),
    (lambda: tf.scaling((1, 2)), "factors: expected 3 numbers, got 2"),
    (lambda: tf.scaling(0), "factors: must not be 0, got [0.0, 0.0, 0.0]"),
    (lambda: tf.scaling((1, 0, 1)), "factors: must not be 0, got [1.0, 0.0, 1.0]"),
    (lambda: tf.scaling((1, INF, 1)), "factors: contains NaN or infinity"),
    (lambda: tf.rotation((0, 1), 30), "axis: expected 3 numbers, got 2"),
    (lambda: tf.rotation((0, 0, 0), 30), "axis: must not be the zero vector"),
    (lambda: tf.rotation((0, NAN, 0), 30), "axis: contains NaN or infinity"),
    (lambda: tf.rotation((0, 1, 0), "30"), "angle_deg: expected a number, got '30'"),
    (lambda: tf.rotation((0, 1, 0), NAN), "angle_deg: expected a finite number, got nan"),
    (lambda: tf.look_at((1, 2, 3), (1, 2, 3)), "target: must differ from eye"),
    (lambda: tf.look_at(np.ones(3), np.ones(3)), "target: must differ from eye"),
    (lambda: tf.look_at((0, 0, 5), (0, 0, 0), (0, 0, 0)), "up: must not be the zero vector"),
    (lambda: tf.look_at((0, 0, NAN), (0, 0, 0)), "eye: contains NaN or infinity"),
    (lambda: tf.look_at(np.array([0.0, 0.0, NAN]), (0, 0, 0)), "eye: contains NaN or infinity"),
    (lambda: tf.look_at((0, 0, 5), (0, 0)), "target: expected 3 numbers, got 2"),
    (lambda: tf.look_at((0, 0, 5), "origin"), "target: expected 3 numbers, got 'origin'"),
    (lambda: tf.perspective(0, 1.0, 0.1, 10.0), "fov_y_deg: expected a number in (0, 180), got 0"),
    (lambda: tf.perspective(180, 1.0, 0.1, 10.0),
     "fov_y_deg: expected a number in (0, 180), got 180"),
    (lambda: tf.perspective(45.0, 0, 0.1, 10.0), "aspect: expected a number > 0, got 0"),
    (lambda: tf.perspective(45.0, NAN, 0.1, 10.0), "aspect: expected a number > 0, got nan"),
    (lambda: tf.perspective(45.0, 1.0, -0.1, 10.0), "near: expected a number > 0, got -0.1"),
    (lambda: tf.perspective(45.0, 1.0, 0, 10.0), "near: expected a number > 0, got 0"),
    (lambda: tf.perspective(45.0, 1.0, 1.0, 1.0), "far: expected a number > near (1.0), got 1.0"),
    (lambda: tf.perspective(45.0, 1.0, 1.0, INF), "far: expected a finite number, got inf"),
    (lambda: tf.perspective("45", 1.0, 0.1, 10.0), "fov_y_deg: expected a number, got '45'"),
    (lambda: tf.perspective(45.0, "a", 0.1, 10.0), "aspect: expected a number, got 'a'"),
    (lambda: tf.perspective(45.0, True, 0.1, 10.0), "aspect: expected a number, got True"),
    (lambda: tf.transform_points(np.eye(3), np.zeros((2, 3))),
     "m: expected a (4, 4) array, got shape (3, 3)"),
    (lambda: tf.transform_points(np.full((4, 4), NAN), np.zeros((2, 3))),
     "m: contains NaN or infinity"),
    (lambda: tf.transform_points(np.eye(4), np.zeros((2, 2))),
     "points: expected a (N, 3) array, got shape (2, 2)"),
    (lambda: tf.transform_points(np.eye(4), "abc"), "points: expected a (N, 3) array, got 'abc'"),
    (lambda: tf.normal_matrix(np.zeros((4, 4))), "model: its upper 3x3 is singular"),
    (lambda: tf.normal_matrix(np.eye(3)), "model: expected a (4, 4) array, got shape (3, 3)"),
    (lambda: tf.normal_matrix(np.full((4, 4), NAN)), "model: contains NaN or infinity"),
    (lambda: tf.normalize((0, 0, 0)), "v: must not be the zero vector"),
    (lambda: tf.normalize([[1, 0, 0], [0, 0, 0]]), "v: has a zero vector at index [1]"),
    (lambda: tf.normalize((1, NAN, 0)), "v: contains NaN or infinity"),
    (lambda: tf.normalize("abc"), "v: expected a vector or an array of vectors, got 'abc'"),
    (lambda: tf.normalize([[1, 0, 0], [1, 2]]), "v: expected a vector or an array of vectors"),
    (lambda: tf.normalize((True, False, True)), "v: expected a vector or an array of vectors of "
                                               "numbers"),
])
def test_transform_helpers_reject_bad_input_by_name(make, message):
    raises_input_error(message, make)


def test_transform_helpers_still_compute_the_same_matrices():
    r = tf.rotation(np.array([0.0, 2.0, 0.0]), np.float32(90))
    np.testing.assert_allclose(r[:3, :3] @ [1, 0, 0], [0, 0, -1], atol=1e-12)
    assert math.isclose(np.linalg.det(r), 1.0)
    np.testing.assert_array_equal(tf.scaling(2), np.diag([2.0, 2.0, 2.0, 1.0]))
    np.testing.assert_array_equal(tf.scaling((-1, 1, 1)), np.diag([-1.0, 1.0, 1.0, 1.0]))
    np.testing.assert_array_equal(tf.translation(np.array([1, 2, 3]))[:3, 3], [1, 2, 3])
    v = tf.look_at((0, 0, 5), (0, 0, 0))
    np.testing.assert_allclose(v, tf.translation((0.0, 0.0, -5.0)), atol=1e-12)
    down = tf.look_at(np.zeros(3), np.array([0.0, -1.0, 0.0]))  # along up: any perpendicular
    np.testing.assert_allclose(down[:3, :3] @ down[:3, :3].T, np.eye(3), atol=1e-12)
    p = tf.perspective(90.0, 2.0, 1.0, 3.0)
    np.testing.assert_allclose((p[0, 0], p[1, 1], p[2, 2], p[2, 3], p[3, 2]),
                               (0.5, 1.0, -2.0, -3.0, -1.0))
    np.testing.assert_array_equal(tf.perspective(np.float32(90), 2, 1, np.int64(3)), p)
    pts = np.array([[1.0, 2.0, 3.0]], np.float32)
    np.testing.assert_allclose(tf.transform_points(tf.translation((1, 0, 0)), pts), [[2, 2, 3]])
    assert tf.transform_points(np.eye(4), np.zeros((0, 3))).shape == (0, 3)
    np.testing.assert_allclose(tf.normal_matrix(tf.scaling((2, 4, 1))), np.diag([0.5, 0.25, 1]))
    np.testing.assert_allclose(tf.normalize([[3, 4, 0], [0, 0, 2]]), [[0.6, 0.8, 0], [0, 0, 1]])


def test_normal_matrix_of_nested_small_scales():
    """Each node's transform is held to a relative determinant test; their product may have a
    far smaller determinant and is still invertible (the reference ray caster takes normal
    matrices of world matrices)."""
    m = np.diag([1e-5, 1e-5, 1e-5, 1.0])
    np.testing.assert_allclose(tf.normal_matrix(m), np.eye(3) * 1e5)
    with pytest.raises(InputError, match="model: its upper 3x3 is singular"):
        tf.normal_matrix(np.diag([1.0, 0.0, 1.0, 1.0]))


@pytest.mark.parametrize("stack", [False, True], ids=["transform", "instances"])
def test_node_transforms_may_be_tiny_but_not_degenerate(stack):
    """|det| is compared with the product of the columns' lengths (its largest possible value,
    Hadamard's inequality): any uniform or axis scale passes however small (a
    KHR_mesh_quantization step of 1/32767 has det 2.8e-14), a transform whose columns are
    dependent does not."""
    def node(m):
        field = {"instances": np.stack([np.eye(4), m])} if stack else {"transform": m}
        return sjena.Node(None, name="n", **field)

    for m in (np.diag([1 / 32767] * 3 + [1.0]), np.diag([1e-6, 1.0, 1e-7, 1.0])):
        assert abs(np.linalg.det(m)) < 1e-12
        node(m)
    sheared = np.eye(4)
    sheared[:3, 1] = [1.0, 1.0, 0.0]  # columns at 45 degrees: fine
    node(sheared)
    for offset in (0.0, 1e-14):  # the second column along the first, or off it by 1e-14
        flat = np.eye(4)
        flat[:3, 1] = [1.0, offset, 0.0]
        with pytest.raises(InputError, match=r"n\.(transform|instances): is singular"):
            node(flat)
    for bad in (np.nan, np.inf):
        with pytest.raises(InputError, match="contains NaN or infinity"):
            node(np.diag([bad, 1.0, 1.0, 1.0]))


def test_rotation_axes_as_short_as_scene_files_allow():
    np.testing.assert_allclose(tf.rotation((1e-10, 0, 0), 90)[:3, :3],
                               [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)


