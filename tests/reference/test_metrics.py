"""Tests for the shadow scoring (sjena.reference.metrics): the scored pixels and the acne, leak,
outline and penumbra metrics.

Expected values are counted by hand on small synthetic images (checkerboards, edges, single
penumbra pixels), independently of the implementation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.reference import metrics
from sjena.reference import raycast as rc

from .box_scenes import box_scene, synthetic_ref


def test_scored_mask_excludes_silhouettes_border_and_grazing():
    ids = np.zeros((8, 10), np.int32)
    ids[:, 6:] = 1  # object boundary between columns 5 and 6
    ids[2, 2] = -1  # one background pixel
    ndl = np.ones(ids.shape)
    ndl[6, 3] = 0.05
    cone = np.ones(ids.shape, bool)
    cone[1, 8] = False
    m = metrics.scored_mask(synthetic_ref(ids, ndl, cone))
    want = np.zeros(ids.shape, bool)
    want[1:-1, 1:-1] = True  # border pixels never scored
    want[:, 5:7] = False  # 3x3 of the object boundary
    want[1:4, 1:4] = False  # 3x3 around the background pixel (diagonals included)
    want[6, 3] = False
    want[1, 8] = False
    assert m.tolist() == want.tolist()
    # threshold is strict and adjustable
    assert metrics.scored_mask(synthetic_ref(ids, ndl, cone), n_dot_l_min=0.01)[6, 3]


def test_scored_mask_on_rendered_reference():
    ref = rc.visibility(box_scene(), 48, 36)
    m = metrics.scored_mask(ref)
    assert m.any()
    ids = ref["object_id"]
    for r, c in zip(*np.nonzero(m), strict=True):
        assert (ids[r - 1:r + 2, c - 1:c + 2] == ids[r, c]).all()
    assert (ref["n_dot_l"][m] > 0.1).all() and ref["in_cone"][m].all()


def test_shadow_metrics_checkerboard_shifted_one_pixel():
    r, c = np.mgrid[0:16, 0:16]
    truth = ((r // 4 + c // 4) % 2).astype(float)
    rendered = truth.copy()
    rendered[:, 1:] = truth[:, :-1]  # shifted right by one pixel
    mask = np.ones(truth.shape, bool)
    m = metrics.shadow_metrics(rendered, truth, mask)
    # block edges between columns (rows) 3|4, 7|8, 11|12: 6 boundary columns and 6 rows
    assert m["boundary_pixels"] == 6 * 16 + 6 * 16 - 6 * 6
    # columns 4, 8, 12 take the other block's value
    assert m["misclassified"] == 3 * 16
    assert m["outline_error"] == pytest.approx(48 / 156)
    assert (m["scored"], m["lit"], m["shadowed"]) == (256, 128, 128)
    assert m["acne"] == pytest.approx(24 / 128) and m["leak"] == pytest.approx(24 / 128)
    perfect = metrics.shadow_metrics(truth, truth, mask)
    assert perfect["misclassified"] == 0 and perfect["outline_error"] == 0
    assert perfect["acne"] == 0 and perfect["leak"] == 0


def test_shadow_metrics_thresholds_and_unscored_neighbours():
    truth = np.array([[1, 1, 0, 0]] * 3, float)
    mask = np.ones(truth.shape, bool)
    assert metrics.shadow_metrics(truth, truth, mask)["boundary_pixels"] == 6
    mask[:, 2] = False  # the edge's shadowed side is not scored: no boundary left
    m = metrics.shadow_metrics(truth, truth, mask)
    assert m["boundary_pixels"] == 0 and m["outline_error"] == 0 and m["scored"] == 9
    rendered = truth.copy()
    rendered[0, 0] = 0.6  # dark enough to be acne, not misclassified
    rendered[0, 3] = 0.5  # brighter than... exactly 0.5: not a leak, but classified lit
    m = metrics.shadow_metrics(rendered, truth, mask)
    assert m["acne"] == pytest.approx(1 / 6) and m["leak"] == 0
    assert m["misclassified"] == 1 and m["outline_error"] == float("inf")


def test_dilate_and_penumbra_error():
    a = np.zeros((11, 11), bool)
    a[5, 5] = True
    a[0, 10] = True
    d = metrics.dilate(a, 2)
    want = np.zeros_like(a)
    want[3:8, 3:8] = True
    want[0:3, 8:11] = True
    assert d.tolist() == want.tolist()

    soft = np.ones((11, 11))
    soft[:, :3] = 0
    soft[5, 5] = 0.5  # the only penumbra pixel
    rendered = soft + 1.0  # off by 1 everywhere ...
    rendered[3:8, 3:8] = soft[3:8, 3:8] + 0.2  # ... but by 0.2 inside the dilated penumbra
    mask = np.ones((11, 11), bool)
    assert metrics.penumbra_error(rendered, soft, mask) == pytest.approx(0.2)
    mask[3, 3:8] = False  # the region is intersected with the mask
    rendered[3, 3:8] = 100
    assert metrics.penumbra_error(rendered, soft, mask) == pytest.approx(0.2)
    mask[5, 5] = False  # no scored penumbra: undefined
    assert math.isnan(metrics.penumbra_error(rendered, soft, mask))
    with pytest.raises(InputError, match="soft_truth"):
        metrics.penumbra_error(rendered, soft[:5], mask)


def test_names_imported_from_raycast_still_work_and_say_where_they_moved():
    for name in ("scored_mask", "silhouette_mask", "boundary_mask", "shadow_metrics",
                 "penumbra_error", "dilate"):
        with pytest.warns(DeprecationWarning, match=f"moved to sjena.reference.metrics.{name}"):
            assert getattr(rc, name) is getattr(metrics, name)
    with pytest.raises(AttributeError):
        rc.no_such_name  # noqa: B018


def test_dilate_matches_the_square_by_brute_force():
    rng = np.random.default_rng(1)
    for shape, radius in (((9, 13), 1), ((9, 13), 3), ((4, 20), 7), ((1, 1), 2)):
        m = rng.random(shape) < 0.08
        want = np.zeros(shape, bool)
        for r, c in zip(*np.nonzero(m), strict=True):
            want[max(0, r - radius):r + radius + 1, max(0, c - radius):c + radius + 1] = True
        assert metrics.dilate(m, radius).tolist() == want.tolist(), (shape, radius)
