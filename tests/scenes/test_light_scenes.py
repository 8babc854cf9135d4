"""The `sun` and `lamp` built-in scenes: their construction, and the ray-cast reference on them
at small sizes (checked against an independent ray/box slab test for the sun)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sjena.reference import raycast as rc
from sjena.reference.metrics import dilate, scored_mask
from sjena.scene.model import DirectionalLight, PointLight, SpotLight
from sjena.scenes.builtin import BUILTIN, load
from sjena.scenes.light_scenes import ROOM


def test_registered_with_descriptions():
    for name in ("sun", "lamp", "shadows"):
        assert name in BUILTIN and BUILTIN[name][1]
    assert load("shadows").lights[0].radius_m == 0.05
    assert isinstance(load("shadows").lights[0], SpotLight)


# -------------------------------------------------------------------------------------- sun


@pytest.fixture(scope="module")
def sun():
    return load("sun")


def test_sun_is_instanced_and_deterministic(sun):
    ground, *groups = sun.nodes
    assert not ground.casts_shadows and ground.material.color_map is not None
    lo, hi = ground.mesh.bounds()
    assert np.allclose(hi - lo, [200, 0, 200])
    assert [g.name for g in groups] == ["boxes", "pillars", "walls"]
    assert all(g.mesh is groups[0].mesh and g.casts_shadows for g in groups)
    assert groups[0].mesh.triangle_count == 12  # the unit cube, shared
    counts = [len(g.instances) for g in groups]
    assert counts == [220, 60, 40]
    again = load("sun")
    for a, b in zip(groups, again.nodes[1:], strict=True):
        assert np.array_equal(a.instances, b.instances)
    # every object stands on the ground, inside the field, and they do not overlap
    corners = sun.caster_corners()
    assert corners[:, 1].min() == pytest.approx(0, abs=1e-9)
    assert 9 < corners[:, 1].max() <= 10
    assert np.abs(corners[:, [0, 2]]).max() < 100
    inst = np.concatenate([g.instances for g in groups])
    centres = inst[:, [0, 2], 3]
    radius = 0.5 * np.hypot(np.linalg.norm(inst[:, :3, 0], axis=1),
                            np.linalg.norm(inst[:, :3, 2], axis=1))
    dist = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    np.fill_diagonal(dist, np.inf)
    assert (dist > radius[:, None] + radius[None]).all()
    eye = np.array(sun.camera.eye)
    assert (np.linalg.norm(centres - eye[[0, 2]], axis=1) > 5).all()
    # half of them near the camera's view
    assert (np.linalg.norm(centres - [6, 0], axis=1) < 35).sum() > 100


def test_sun_light_and_camera(sun):
    (light,) = sun.lights
    assert isinstance(light, DirectionalLight)
    elevation = math.degrees(math.asin(-light.direction[1]))
    assert 20 <= elevation <= 25
    assert light.angular_radius_deg == pytest.approx(0.27)
    cam = sun.camera
    assert cam.eye[1] == pytest.approx(1.7) and cam.far >= 300


def _box_hits(origins, dirs, inst):
    """(N,) bool: whether each ray (origin + t dir, t > 0) passes through any of the unit cubes
    at ``inst`` (K, 4, 4): an exact slab test in each box's own frame."""
    inv = np.linalg.inv(inst)
    out = np.zeros(len(origins), bool)
    for k in range(len(inst)):
        o = origins @ inv[k, :3, :3].T + inv[k, :3, 3]
        d = dirs @ inv[k, :3, :3].T
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-0.5 - o) / d
            t2 = (0.5 - o) / d
        tmin = np.nanmax(np.minimum(t1, t2), axis=1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=1)
        out |= (tmax >= np.maximum(tmin, 0))
    return out


def test_sun_reference_matches_a_slab_test(sun):
    w, h = 160, 90
    ref = rc.visibility(sun, w, h)
    assert ref["in_cone"].all()
    mask = scored_mask(ref)
    ground = mask & (ref["object_id"] == 0)
    vis = ref["visibility"]
    assert ground.sum() > 3000
    shadowed = (vis[ground] == 0).mean()
    assert 0.02 < shadowed < 0.5, shadowed
    # every scored ground pixel: shadowed exactly when the ray to the sun meets a box
    p = ref["position_ws"][ground].astype(np.float64)
    to_sun = -np.asarray(sun.lights[0].direction)
    inst = np.concatenate([g.instances for g in sun.nodes[1:]])
    blocked = _box_hits(p + 1e-4 * np.array([0, 1.0, 0]), np.tile(to_sun, (len(p), 1)), inst)
    agree = (blocked == (vis[ground] == 0)).mean()
    assert agree > 0.998, agree
    # ground n.l is the sine of the elevation
    np.testing.assert_allclose(ref["n_dot_l"][ground], -sun.lights[0].direction[1], atol=1e-5)


def test_sun_soft_reference_blurs_edges_only(sun):
    w, h = 160, 90
    ref = rc.visibility(sun, w, h)
    soft = rc.soft_visibility(sun, w, h, samples=16)
    m = scored_mask(ref)
    pen = m & (soft > 0) & (soft < 1)
    assert pen.sum() > 5
    # penumbra pixels lie next to a hard edge (the sun is 0.27 degrees: narrow penumbrae)
    edge = dilate(dilate(ref["visibility"] > 0.5, 1) & dilate(ref["visibility"] < 0.5,
                                                                  1), 2)
    assert edge[pen].mean() > 0.9
    assert (soft[m & ~edge] == ref["visibility"][m & ~edge]).mean() > 0.999


# ------------------------------------------------------------------------------------- lamp


@pytest.fixture(scope="module")
def lamp():
    return load("lamp")


def test_lamp_room_is_closed_and_bounded(lamp):
    (light,) = lamp.lights
    assert isinstance(light, PointLight) and light.radius_m == pytest.approx(0.05)
    lo, hi = lamp.bounds()
    half = np.array([ROOM[0] / 2, ROOM[1], ROOM[2] / 2])
    np.testing.assert_allclose(lo, [-half[0], 0, -half[2]], atol=1e-9)
    np.testing.assert_allclose(hi, half, atol=1e-9)
    assert (np.abs(light.position) < half).all() and 1.5 <= light.position[1] <= 2.2
    assert (np.abs(lamp.camera.eye) < half).all()
    room = [n for n in lamp.nodes if not n.casts_shadows]
    assert sorted(n.name for n in room) == ["ceiling", "floor", "wall_+x", "wall_+z", "wall_-x",
                                            "wall_-z"]
    assert len(lamp.nodes) - len(room) >= 6
    # every face of the room points inward: from the room's centre each is seen from the front
    centre = np.array([0, ROOM[1] / 2, 0])
    for node in room:
        n = node.transform[:3, :3] @ [0, 1.0, 0]
        p = node.transform[:3, 3]
        assert n @ (centre - p) > 0, node.name


def test_lamp_reference_shadows_everywhere(lamp):
    w, h = 128, 96
    ref = rc.visibility(lamp, w, h)
    assert ref["hit"].all()  # a closed room: no background
    assert ref["in_cone"].all()
    m = scored_mask(ref)
    names = [it.node.name for it in lamp.draw_items()]
    vis = ref["visibility"]
    shadowed_on = {}
    for i, name in enumerate(names):
        on = m & (ref["item_id"] == i)
        shadowed_on[name] = int((vis[on] == 0).sum())
        if name in ("floor", "ceiling", "wall_-z", "wall_-x", "wall_+z"):
            assert on.sum() > 200, name  # the camera sees it
    for name in ("floor", "ceiling", "wall_-z", "wall_-x"):
        assert shadowed_on[name] > 10, (name, shadowed_on)
    # a receiver point is shadowed exactly when the segment to the bulb is blocked: spot-check
    # the ceiling over the torus, a ring of shadow of radius ~0.7 m around the bulb's axis
    ceiling = m & (ref["item_id"] == names.index("ceiling"))
    p = ref["position_ws"][ceiling].astype(float)
    lp = np.asarray(lamp.lights[0].position)
    r = np.hypot(p[:, 0] - lp[0], p[:, 2] - lp[2])
    # rays to the bulb cross the torus plane (0.55 m up, halfway) at r / 2; its tube spans
    # 0.35 +- 0.07 there (the tube's thickness widens it slightly)
    assert (vis[ceiling][(r > 0.60) & (r < 0.80)] == 0).all()
    assert (vis[ceiling][(r < 0.5) | ((r > 0.95) & (r < 3))] == 1).all()
