"""Bad input to the transform helpers, the shadow and cascade settings, Camera's projection and
SpotLight.aimed: one InputError naming the argument, never a numpy traceback, never a matrix
computed from a wrong guess (a NaN, a zero axis, a zero scale)."""

import math
import re

import numpy as np
import pytest

import sjena
from sjena import CascadeSettings, InputError, ShadowSettings
from sjena.scene import transforms as tf
from sjena.scene.model import Camera, SpotLight

NAN, INF = float("nan"), float("inf")


def _raises(message, make):
    with pytest.raises(InputError, match="^" + re.escape(message)):
        make()


@pytest.mark.parametrize(("value", "message"), [
    ((True, 40), "shadow evsm_exponents[0]: expected a number, got True"),
    ((40, np.False_), "shadow evsm_exponents[1]: expected a number, got np.False_"),
    (("40", "40"), "shadow evsm_exponents[0]: expected a number, got '40'"),
    ((40,), "shadow evsm_exponents: expected two numbers (positive, negative), got (40,)"),
    ("40", "shadow evsm_exponents: expected two numbers (positive, negative), got '40'"),
    ((40, 50), "shadow evsm_exponents[1]: expected a number in (0.0, 42.0], got 50"),
])
def test_evsm_exponents_are_two_numbers_not_bools_or_strings(value, message):
    _raises(message, lambda: ShadowSettings(evsm_exponents=value))


def test_evsm_exponents_take_numpy_numbers_and_are_stored_as_floats():
    for value in ((np.float32(30), np.int64(20)), np.array([30.0, 20.0]), [30, 20]):
        e = ShadowSettings(evsm_exponents=value).evsm_exponents
        assert e == (30.0, 20.0) and all(type(x) is float for x in e)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"split_lambda": True}, "cascades split_lambda: expected a number, got True"),
    ({"blend_fraction": False}, "cascades blend_fraction: expected a number, got False"),
    ({"max_distance_m": True}, "cascades max_distance_m: expected a number, got True"),
    ({"split_lambda": "0.5"}, "cascades split_lambda: expected a number, got '0.5'"),
    ({"split_lambda": NAN}, "cascades split_lambda: expected a number in [0, 1.0], got nan"),
    ({"blend_fraction": 0.6}, "cascades blend_fraction: expected a number in [0, 0.5], got 0.6"),
    ({"max_distance_m": 0}, "cascades max_distance_m: expected a number > 0, got 0"),
    ({"count": True}, "cascades count: expected an integer, got True"),
    ({"count": 5}, "cascades count: expected an integer in [1, 4], got 5"),
])
def test_cascade_settings_reject_bools_strings_and_out_of_range(kwargs, message):
    _raises(message, lambda: CascadeSettings(**kwargs))


def test_cascade_settings_take_numpy_numbers():
    c = CascadeSettings(count=np.int64(2), split_lambda=np.float32(0.5),
                        blend_fraction=np.float64(0.25), max_distance_m=np.float32(5))
    assert (c.count, c.split_lambda, c.blend_fraction, c.max_distance_m) == (2, 0.5, 0.25, 5.0)
    assert type(c.count) is int and all(
        type(x) is float for x in (c.split_lambda, c.blend_fraction, c.max_distance_m))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"edge_sharpness": True}, "shadow edge_sharpness: expected a number, got True"),
    ({"constant_bias_m": np.True_}, "shadow constant_bias_m: expected a number, got np.True_"),
    ({"near_m": "0.1"}, "shadow near_m: expected a number, got '0.1'"),
    ({"slope_scale": -1}, "shadow slope_scale: expected a number >= 0.0, got -1"),
    ({"near_m": 0}, "shadow near_m: expected a number > 0.0, got 0"),
    ({"taps": True}, "shadow taps: expected an integer, got True"),
    ({"taps": 65}, "shadow taps: expected an integer in [1, 64], got 65"),
    ({"map_size": np.True_}, "shadow map_size: expected an integer, got np.True_"),
    ({"map_size": 8}, "shadow map_size: expected an integer >= 16, got 8"),
])
def test_shadow_settings_reject_bools_and_strings(kwargs, message):
    _raises(message, lambda: ShadowSettings(**kwargs))


def test_shadow_settings_store_numpy_numbers_as_python_numbers():
    s = ShadowSettings(map_size=np.int32(512), taps=np.int64(8), near_m=np.float32(0.25),
                       edge_sharpness=np.float64(2))
    assert (s.map_size, s.taps, s.near_m, s.edge_sharpness) == (512, 8, 0.25, 2.0)
    assert type(s.map_size) is type(s.taps) is int
    assert type(s.near_m) is type(s.edge_sharpness) is float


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
    _raises(message, make)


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


@pytest.mark.parametrize(("aspect", "message"), [
    (0, "aspect: expected a number > 0, got 0"),
    (-1, "aspect: expected a number > 0, got -1"),
    (NAN, "aspect: expected a number > 0, got nan"),
    (INF, "aspect: expected a number > 0, got inf"),
    ("a", "aspect: expected a number, got 'a'"),
    (True, "aspect: expected a number, got True"),
])
def test_camera_projection_checks_the_aspect(aspect, message):
    _raises(message, lambda: Camera().clip_from_view(aspect))
    _raises(message, lambda: Camera().clip_from_world(aspect))


def test_camera_projection_takes_numpy_aspects():
    cam = Camera()
    np.testing.assert_array_equal(cam.clip_from_view(np.float32(1.5)), cam.clip_from_view(1.5))


@pytest.mark.parametrize(("position", "target", "message"), [
    ((0, 3, 0), "abc", "target: expected 3 numbers, got 'abc'"),
    ((0, 3, 0), (1, 2), "target: expected 3 numbers, got 2"),
    ((0, 3, 0), 1.0, "target: expected 3 numbers, got 1"),  # one number is not a point
    ((0, 3, 0), (0, NAN, 0), "target: contains NaN or infinity"),
    ((0, 3), (0, 0, 0), "position: expected 3 numbers, got 2"),
    (None, (0, 0, 0), "position: expected 3 numbers, got 1"),
    ((0, 3, 0), (0, 3, 0), "target: must differ from position"),
])
def test_spot_light_aimed_checks_position_and_target(position, target, message):
    _raises(message, lambda: SpotLight.aimed(position, target))


def test_spot_light_aimed_points_from_position_to_target():
    spot = SpotLight.aimed(np.array([0.0, 3.0, 0.0]), (0, 0, 4), outer_cone_deg=30.0)
    assert spot.position == (0.0, 3.0, 0.0) and spot.outer_cone_deg == 30.0
    np.testing.assert_allclose(spot.direction, (0.0, -0.6, 0.8))


def test_lights_at_the_coordinate_limit_still_render(renderer):
    """A light may stand at MAX_VIEW_M (1e11 m); what it looks at lies a little beyond."""
    for light in (sjena.PointLight(position=(1e11, 1.0, 0.0)),
                  sjena.SpotLight(position=(0.0, 1e11, 0.0), direction=(0.0, 1.0, 0.0))):
        scene = sjena.load_scene("shadows")
        scene.lights = [light]
        assert renderer.render(scene, (16, 12)).shape == (12, 16, 3)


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


def test_a_spot_aimed_from_the_coordinate_limit():
    spot = SpotLight.aimed((1e11, 1e11, 1e11), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(spot.direction, -np.ones(3) / math.sqrt(3), rtol=1e-12)
