"""Bad input to the procedural primitives (sjena.geometry.primitives): one InputError naming the
argument, never a raw numpy error or a process killed for memory (the vertex count is bounded,
not only each count)."""

from __future__ import annotations

import pytest

from sjena.errors import InputError
from sjena.geometry import primitives


@pytest.mark.parametrize(("make", "message"), [
    (lambda: primitives.plane(subdivisions=(16384, 16384)),
     "subdivisions: 16384x16384 = 268,468,225 vertices; at most 16,777,216"),
    (lambda: primitives.plane(subdivisions=4096), "subdivisions: 4096x4096 = 16,785,409"),
    (lambda: primitives.uv_sphere(segments=16384, rings=16384), "segments, rings: 16384x16384"),
    (lambda: primitives.torus(segments=8192, sides=4096), "segments, sides: 8192x4096"),
    (lambda: primitives.plane(size=[1.0, [2.0]]), "size: expected one or two numbers"),
    (lambda: primitives.cube(1e300), r"size: expected a number in \(0, 1e\+09\]"),
    (lambda: primitives.plane((1, 0)), r"size\[1\]: expected a number in"),
])
def test_primitive_sizes_are_bounded(make, message):
    with pytest.raises(InputError, match="^" + message):
        make()


def test_each_count_may_still_reach_its_own_limit():
    assert len(primitives.plane(subdivisions=(16384, 1)).positions) == 16385 * 2


@pytest.mark.parametrize("call, match", [
    (lambda: primitives.cube(0.0), "size"),
    (lambda: primitives.cube(float("nan")), "size"),
    (lambda: primitives.cube("big"), "size"),
    (lambda: primitives.plane(subdivisions=(0, 1)), "subdivisions"),
    (lambda: primitives.plane(subdivisions=(1.5, 1)), "subdivisions"),
    (lambda: primitives.plane(uv_repeat=(1.0, 0.0)), "uv_repeat"),
    (lambda: primitives.plane(size=(1.0, 2.0, 3.0)), "size"),
    (lambda: primitives.uv_sphere(segments=2), "segments"),
    (lambda: primitives.uv_sphere(rings=1), "rings"),
    (lambda: primitives.uv_sphere(radius=-1.0), "radius"),
    (lambda: primitives.torus(1.0, 1.0), "minor_radius"),
    (lambda: primitives.torus(sides=2), "sides"),
    (lambda: primitives.torus(major_radius=float("inf")), "major_radius"),
])
def test_primitive_bad_arguments(call, match):
    with pytest.raises(InputError, match=match):
        call()
