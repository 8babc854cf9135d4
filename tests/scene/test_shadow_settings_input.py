"""Bad input to the shadow and cascade settings (sjena.scene.shadow_settings): one InputError
naming the field, never a bool or a string taken for a number, never a value out of its
documented range; and the numpy numbers they must keep taking."""

import dataclasses

import numpy as np
import pytest

from sjena import CascadeSettings, InputError, ShadowSettings

from ..helpers import raises_input_error

NAN = float("nan")


@pytest.mark.parametrize(("value", "message"), [
    ((True, 40), "shadow evsm_exponents[0]: expected a number, got True"),
    ((40, np.False_), "shadow evsm_exponents[1]: expected a number, got np.False_"),
    (("40", "40"), "shadow evsm_exponents[0]: expected a number, got '40'"),
    ((40,), "shadow evsm_exponents: expected two numbers (positive, negative), got (40,)"),
    ("40", "shadow evsm_exponents: expected two numbers (positive, negative), got '40'"),
    ((40, 50), "shadow evsm_exponents[1]: expected a number in (0.0, 42.0], got 50"),
])
def test_evsm_exponents_are_two_numbers_not_bools_or_strings(value, message):
    raises_input_error(message, lambda: ShadowSettings(evsm_exponents=value))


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
    raises_input_error(message, lambda: CascadeSettings(**kwargs))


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
    raises_input_error(message, lambda: ShadowSettings(**kwargs))


def test_shadow_settings_store_numpy_numbers_as_python_numbers():
    s = ShadowSettings(map_size=np.int32(512), taps=np.int64(8), near_m=np.float32(0.25),
                       edge_sharpness=np.float64(2))
    assert (s.map_size, s.taps, s.near_m, s.edge_sharpness) == (512, 8, 0.25, 2.0)
    assert type(s.map_size) is type(s.taps) is int
    assert type(s.near_m) is type(s.edge_sharpness) is float


@pytest.mark.parametrize("bad", [
    {"map_size": 2048.5}, {"constant_bias_m": -0.1},
    {"normal_offset_texels": float("nan")}, {"filter": "blurry"}, {"pcf_radius": 99},
    {"edge_sharpness": 0.5}, {"edge_sharpness": float("nan")},
])
def test_bad_shadow_settings_raise_input_errors(bad):
    with pytest.raises(InputError):
        dataclasses.replace(ShadowSettings(), **bad)
