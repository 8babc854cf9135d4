"""The `shadows` scene's visibility AOV against an exact ray-cast reference (embree), at
1920x1080 with a 2048 map, scored over the foundation issue's pixel set."""

import dataclasses

import numpy as np
import pytest

from sjena.reference import raycast as rc
from sjena.reference.metrics import scored_mask, shadow_metrics, silhouette_mask
from sjena.scenes.builtin import shadows

W, H = 1920, 1080


@pytest.fixture(scope="module")
def reference():
    scene = shadows()
    ref = rc.visibility(scene, W, H)
    return ref, scored_mask(ref, n_dot_l_min=0.1)


def _render(renderer, filter, map_size=2048):
    scene = shadows()
    for light in scene.lights:
        light.shadow = dataclasses.replace(light.shadow, filter=filter, map_size=map_size)
    return renderer.render(scene, (W, H), aov="visibility")


def test_scored_set_is_substantial(reference):
    ref, mask = reference
    assert mask.sum() > 0.3 * W * H
    truth = ref["visibility"][mask]
    assert (truth == 0).sum() > 20000 and (truth == 1).sum() > 200000


def test_hard_filter_at_2048_meets_the_foundation_targets(renderer, reference):
    ref, mask = reference
    m = shadow_metrics(_render(renderer, "hard"), ref["visibility"], mask)
    assert m["boundary_pixels"] > 3000
    # The shadow-quality targets (issue 3), measured 0.008 %, 0.078 %, 0.019 px: the edge is
    # the half level of binomial-filtered texel votes (the nearest texel alone: 0.014 %,
    # 0.138 %, 0.035 px).
    assert m["acne"] < 0.0005, m  # truly lit, rendered darker than 0.9: under 0.05 %
    assert m["leak"] < 0.001, m  # truly shadowed, rendered brighter than 0.5: under 0.1 %
    assert m["outline_error"] < 0.05, m  # misclassified pixels per boundary pixel


def test_evsm_default_does_not_leak(renderer, reference):
    """EVSM's default exponents (40, 40): the negative warp bounds the light bleeding at
    edges (measured: leak 0.064 %; at (40, 5) 0.188 %)."""
    ref, mask = reference
    m = shadow_metrics(_render(renderer, "evsm"), ref["visibility"], mask)
    assert m["leak"] < 0.001, m
    assert m["outline_error"] < 0.04, m
    assert m["acne"] < 0.002, m  # the footprint-filtered edge: about a pixel wide


def test_pcf_default_has_no_leak_or_shifted_outline(renderer, reference):
    """PCF blurs the edge over a few texels (so some lit pixels next to it fall below 0.9), but
    it must not leak or move the outline."""
    ref, mask = reference
    m = shadow_metrics(_render(renderer, "pcf"), ref["visibility"], mask)
    assert m["leak"] < 0.002, m
    assert m["outline_error"] < 0.1, m
    assert m["acne"] < 0.005, m


def test_lower_resolution_is_measurably_worse(renderer, reference):
    """The seed's conclusion, measured: the outline error falls as the map grows."""
    ref, mask = reference
    errors = [shadow_metrics(_render(renderer, "hard", s), ref["visibility"], mask)[
        "outline_error"] for s in (512, 2048)]
    assert errors[0] > 2 * errors[1]


def test_reference_sees_the_same_pixels_as_the_renderer(renderer, reference):
    """The depth AOV and the ray-cast hit distance agree: same camera, same pixel centres."""
    ref, _ = reference
    scene = shadows()
    depth = renderer.render(scene, (W, H), aov="depth")
    hit = ref["hit"]
    assert ((depth > 0) == hit).mean() > 0.999
    both = hit & (depth > 0) & ~silhouette_mask(ref["object_id"])
    view = scene.camera.view_from_world()
    p = ref["position_ws"].reshape(H, W, 3)
    view_depth = -(p @ view[2, :3] + view[2, 3])  # the AOV is view-space depth, not distance
    assert np.abs(depth[both] - view_depth[both]).max() < 1e-4 * view_depth[both].max()
