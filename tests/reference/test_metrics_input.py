"""Bad input to the shadow scoring (sjena.reference.metrics): one InputError naming the
argument, never a raw numpy error or a score of the wrong quantity (a 0..255 image, a NaN
truth)."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.limits import MAX_IMAGE_SIDE
from sjena.reference import metrics

from .box_scenes import synthetic_ref


def test_scored_mask_validates():
    with pytest.raises(InputError, match="ref"):
        metrics.scored_mask({"hit": np.zeros((2, 2), bool)})
    bad = synthetic_ref(np.zeros((3, 3)))
    bad["n_dot_l"] = np.zeros((2, 2))
    with pytest.raises(InputError, match="n_dot_l"):
        metrics.scored_mask(bad)


def test_shadow_metrics_validates():
    t = np.zeros((4, 4))
    with pytest.raises(InputError, match="truth"):
        metrics.shadow_metrics(t, np.zeros((4, 5)), np.ones((4, 4), bool))
    with pytest.raises(InputError, match="mask"):
        metrics.shadow_metrics(t, t, np.ones((4, 4)))
    with pytest.raises(InputError, match="truth"):
        metrics.shadow_metrics(t, t + 0.5, np.ones((4, 4), bool))
    with pytest.raises(InputError, match="rendered"):
        metrics.shadow_metrics(np.full((4, 4), np.nan), t, np.ones((4, 4), bool))


def test_dilate_checks_radius_and_mask():
    m = np.zeros((5, 6), bool)
    m[2, 3] = True
    for radius in (-1, 1.5, True, "2", 10 ** 6):
        with pytest.raises(InputError, match="radius"):
            metrics.dilate(m, radius)
    for bad in (m.astype(float), m.astype(np.uint8), np.zeros(5, bool)):
        with pytest.raises(InputError, match="mask"):
            metrics.dilate(bad, 1)
    # a radius as large as the largest image side is fine and cheap: everything is reached
    assert metrics.dilate(m, MAX_IMAGE_SIDE).all()
    assert not metrics.dilate(np.zeros((5, 6), bool), MAX_IMAGE_SIDE).any()
    assert metrics.dilate(m, 0).tolist() == m.tolist()


def test_scored_mask_checks_the_refs_dtypes():
    ids = np.zeros((4, 4), np.int32)
    good = {"hit": ids >= 0, "object_id": ids, "n_dot_l": np.ones((4, 4)),
            "in_cone": np.ones((4, 4), bool)}
    for key, value in (("n_dot_l", np.full((4, 4), "x")), ("in_cone", np.full((4, 4), 0.5)),
                       ("hit", np.ones((4, 4))), ("object_id", np.zeros((4, 4)))):
        with pytest.raises(InputError, match=f"ref\\['{key}'\\]: expected"):
            metrics.scored_mask({**good, key: value})
    assert metrics.scored_mask(good).shape == (4, 4)


def test_shadow_metrics_wants_a_shadow_factor_in_0_1():
    truth = np.array([[1, 1, 0, 0]] * 3, float)
    mask = np.ones(truth.shape, bool)
    for rendered in (truth * 255, np.full(truth.shape, 5.0), truth - 0.5):
        with pytest.raises(InputError, match=r"rendered: expected values in \[0, 1\]"):
            metrics.shadow_metrics(rendered, truth, mask)
    # float32 rounding just past 1 (a cascade blend) is still a shadow factor
    m = metrics.shadow_metrics(np.where(truth == 1, np.float32(1 + 1e-7), 0), truth, mask)
    assert m["misclassified"] == 0
    # unscored pixels are not judged
    outside = truth * 1.0
    outside[0, 0] = 255
    mask[0, 0] = False
    assert metrics.shadow_metrics(outside, truth, mask)["scored"] == 11


def test_penumbra_error_rejects_a_nan_or_out_of_range_truth():
    soft = np.full((6, 6), 0.5)
    rendered = np.full((6, 6), 0.4)
    mask = np.ones((6, 6), bool)
    for bad in (np.nan, 2.0, -0.5):
        s = soft.copy()
        s[3, 3] = bad
        with pytest.raises(InputError, match="soft_truth"):
            metrics.penumbra_error(rendered, s, mask)
    assert metrics.penumbra_error(rendered, soft, mask) == pytest.approx(0.1)


@pytest.mark.parametrize("shape", [(0, 5), (5, 0), (0, 0)])
def test_dilate_of_an_empty_mask_is_empty(shape):
    out = metrics.dilate(np.zeros(shape, bool), 2)
    assert out.shape == shape and out.dtype == np.bool_
