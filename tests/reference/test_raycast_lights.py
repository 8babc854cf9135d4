"""The ray-cast reference for every light type: point lights (shadow rays to the position, every
direction lit), directional lights (shadow rays to infinity) and their area-light truths (a disc
facing the receiver; a cone of directions).

Expected values come from similar triangles, circular-segment areas and an independent dense
quadrature over the light's disc, not from the implementation's sampling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.geometry.primitives import cube, plane
from sjena.reference import raycast as rc
from sjena.scene import transforms as tf
from sjena.scene.model import Camera, DirectionalLight, Light, Node, PointLight, Scene, SpotLight


def segment(a):
    """Fraction of the unit disc with x > -a (a half-plane edge at -a), a in [-1, 1]."""
    a = np.clip(a, -1.0, 1.0)
    return 0.5 + (a * np.sqrt(1 - a * a) + np.arcsin(a)) / math.pi


# --------------------------------------------------------------------------------- point light


def room_scene() -> Scene:
    """Ground (y = 0, facing up) and ceiling (y = 4, facing down), 20 x 20; a point light at
    (0, 2, 0); a box of half 0.25 spanning y 0.5..1 below it and one spanning y 3..3.5 above it.
    Each box's face nearer the light is 1 m from it, the receiver 2 m: shadow squares of half
    0.25 * 2 / 1 = 0.5 on the ground and on the ceiling."""
    cam = Camera(eye=(0.0, 2.0, 6.0), target=(0.0, 2.0, 0.0), fov_y_deg=90, near=0.05, far=50)
    s = Scene(camera=cam)
    s.add(Node(plane((20, 20)), name="ground"))
    s.add(Node(plane((20, 20)), transform=tf.translation((0, 4, 0)) @ tf.rotation((1, 0, 0), 180),
               name="ceiling"))
    s.add(Node(cube(0.5), transform=tf.translation((0, 0.75, 0)), name="low"))
    s.add(Node(cube(0.5), transform=tf.translation((0, 3.25, 0)), name="high"))
    s.lights.append(PointLight(position=(0, 2, 0), radius_m=0.1))
    return s


def test_point_light_shadows_fall_up_and_down():
    s = room_scene()
    ref = rc.visibility(s, 96, 96)
    vis, oid, p = ref["visibility"], ref["object_id"], ref["position_ws"].astype(float)
    assert ref["in_cone"].all()
    m = np.maximum(np.abs(p[..., 0]), np.abs(p[..., 2]))
    for obj in (0, 1):  # ground, ceiling
        on = oid == obj
        inner, outer = on & (m < 0.48), on & (m > 0.52)
        assert inner.sum() > 10 and outer.sum() > 300, obj
        assert (vis[inner] == 0).all(), obj
        assert (vis[outer] == 1).all(), obj
    # every ground point sees the light at n.l = h / sqrt(r^2 + h^2), far outside any spot cone
    g = oid == 0
    r = np.hypot(p[..., 0], p[..., 2])
    np.testing.assert_allclose(ref["n_dot_l"][g], (2 / np.hypot(r, 2))[g], atol=1e-5)
    assert r[g].max() > 2 * 2  # reaches beyond 63 degrees from straight down
    c = oid == 1  # the ceiling faces down towards the light: n.l > 0 there too
    np.testing.assert_allclose(ref["n_dot_l"][c], (2 / np.hypot(r, 2))[c], atol=1e-5)
    # the boxes' faces towards the camera (+z) are turned away from the light: self-shadowed
    for obj in (2, 3):
        face = (oid == obj) & (np.abs(p[..., 2] - 0.25) < 1e-6)
        assert face.sum() > 5, obj
        assert (vis[face] == 0).all() and (ref["n_dot_l"][face] < 0).all(), obj


def test_point_light_soft_disc_faces_the_receiver():
    """Half-plane occluder x < 3 at y = 3 under a light of radius 0.5 at (0, 6, 0): the
    penumbra lies around x = 6 on the ground, where the light is seen 45 degrees off vertical.
    A sphere's silhouette (the disc facing the receiver) is a full circle from there, a
    horizontal disc would look half as wide; a dense polar quadrature over the facing disc gives
    the truth."""
    R = 0.5
    s = Scene(camera=Camera(eye=(6.0, 1.0, 4.0), target=(6.0, 0.0, 0.0), fov_y_deg=50))
    s.add(Node(plane((30, 30)), name="ground"))
    s.add(Node(plane((40, 40)), transform=tf.translation((-17, 3, 0)) @ tf.rotation(
        (1, 0, 0), 180), name="occluder"))
    s.lights.append(PointLight(position=(0, 6, 0), radius_m=R))
    w, h = 48, 32
    soft = rc.soft_visibility(s, w, h, samples=64, seed=1)
    ref = rc.visibility(s, w, h)
    g = (ref["object_id"] == 0) & (np.abs(ref["position_ws"][..., 0] - 6) < 1.5)
    pts = ref["position_ws"][g].astype(float)
    assert len(pts) > 100

    # polar quadrature: 60 radii x 120 angles, weighted by r dr dphi
    rr = (np.arange(60) + 0.5) / 60 * R
    phi = (np.arange(120) + 0.5) / 120 * 2 * math.pi
    rg, pg = np.meshgrid(rr, phi, indexing="ij")
    wts = (rg / rg.sum()).ravel()
    du, dv = (rg * np.cos(pg)).ravel(), (rg * np.sin(pg)).ravel()
    c = np.array([0.0, 6.0, 0.0])

    def fraction(p, normal):
        helper = np.array([0, 0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0, 0])
        a = np.cross(normal, helper)
        a /= np.linalg.norm(a)
        b = np.cross(normal, a)
        q = c + du[:, None] * a + dv[:, None] * b
        t = (3.0 - p[1]) / (q[:, 1] - p[1])  # where p -> q crosses the occluder's plane
        x = p[0] + t * (q[:, 0] - p[0])
        return float(wts[x > 3].sum())

    facing = np.array([fraction(p, (c - p) / np.linalg.norm(c - p)) for p in pts])
    level = np.array([fraction(p, np.array([0, 1.0, 0])) for p in pts])
    assert ((facing > 0.05) & (facing < 0.95)).sum() > 20
    assert np.abs(facing - level).max() > 0.1  # the disc's orientation matters here
    err = np.abs(soft[g] - facing)
    assert err.mean() < 0.02 and err.max() < 0.12, (err.mean(), err.max())
    assert np.abs(soft[g] - level).mean() > 2 * err.mean()


def test_point_light_soft_limits():
    s = room_scene()
    ref = rc.visibility(s, 32, 32)
    zero = rc.soft_visibility(s, 32, 32, radius=0.0, samples=4)
    assert np.array_equal(zero, ref["visibility"])
    default = rc.soft_visibility(s, 32, 32, samples=16, seed=2)
    assert np.array_equal(default, rc.soft_visibility(s, 32, 32, radius=0.1, samples=16, seed=2))
    # light 1 m from a 0.5 m box face: a 0.1 m disc leaves the middle of the shadow fully dark
    p = ref["position_ws"].astype(float)
    core = (ref["object_id"] <= 1) & (np.maximum(np.abs(p[..., 0]), np.abs(p[..., 2])) < 0.3)
    far = (ref["object_id"] <= 1) & (np.maximum(np.abs(p[..., 0]), np.abs(p[..., 2])) > 1.0)
    assert core.sum() > 3 and far.sum() > 50
    assert (default[core] == 0).all() and (default[far] == 1).all()


# --------------------------------------------------------------------------- directional light


def sun_scene(direction, angular_radius_deg=0.27) -> Scene:
    """Ground (y = 0, 20 x 20), a unit box spanning y 1..2 (x, z within +-0.5)."""
    s = Scene(camera=Camera(eye=(3.0, 7.0, 4.0), target=(0.3, 0, 0), fov_y_deg=50))
    s.add(Node(plane((20, 20)), name="ground"))
    s.add(Node(cube(1.0), transform=tf.translation((0, 1.5, 0)), name="box"))
    s.lights.append(DirectionalLight(direction=direction,
                                     angular_radius_deg=angular_radius_deg))
    return s


def test_directional_shadow_is_a_parallel_projection():
    # light travels along (1, -2, 0): ground point x sees the light through heights 1..2 at
    # x - y / 2, inside the box's x range -0.5..0.5 exactly when 0 <= x <= 1.5 (|z| < 0.5)
    s = sun_scene((1.0, -2.0, 0.0))
    ref = rc.visibility(s, 96, 72)
    vis, oid, p = ref["visibility"], ref["object_id"], ref["position_ws"].astype(float)
    assert ref["in_cone"].all()
    g = oid == 0
    x, z = p[..., 0], p[..., 2]
    inside = g & (x > 0.02) & (x < 1.48) & (np.abs(z) < 0.48)
    outside = g & ((x < -0.02) | (x > 1.52) | (np.abs(z) > 0.52))
    assert inside.sum() > 20 and outside.sum() > 1000
    assert (vis[inside] == 0).all() and (vis[outside] == 1).all()
    np.testing.assert_allclose(ref["n_dot_l"][g], 2 / math.sqrt(5), atol=1e-6)
    # box: the top and the -x face see the light, +x and both z faces do not
    b = oid == 1
    top = b & (np.abs(p[..., 1] - 2) < 1e-6)
    plus_x = b & (np.abs(x - 0.5) < 1e-6)
    plus_z = b & (np.abs(z - 0.5) < 1e-6)
    assert top.sum() > 10 and plus_x.sum() > 10 and plus_z.sum() > 10
    assert (vis[top] == 1).all() and (vis[plus_x] == 0).all() and (vis[plus_z] == 0).all()
    np.testing.assert_allclose(ref["n_dot_l"][plus_z], 0, atol=1e-6)


def test_directional_shadow_rays_have_no_end():
    # an occluder 500 m up over x < 0 shadows the ground below it: a finite shadow ray would not
    s = Scene(camera=Camera(eye=(0.0, 6.0, 6.0), target=(0, 0, 0), fov_y_deg=60, far=100))
    s.add(Node(plane((20, 20)), name="ground"))
    s.add(Node(plane((400, 400)), transform=tf.translation((-200, 500, 0)) @ tf.rotation(
        (1, 0, 0), 180), name="cloud"))
    s.lights.append(DirectionalLight(direction=(0, -1, 0)))
    ref = rc.visibility(s, 64, 48)
    g = ref["object_id"] == 0
    x = ref["position_ws"][..., 0]
    assert (g & (x < -0.05)).sum() > 200 and (g & (x > 0.05)).sum() > 200
    assert (ref["visibility"][g & (x < -0.05)] == 0).all()
    assert (ref["visibility"][g & (x > 0.05)] == 1).all()
    # the same through RayScene: a point far out still sees infinity, a point under the cloud not
    rs = rc.RayScene(s, casters_only=True)
    up = np.tile([0, 1.0, 0], (2, 1))
    assert rs.visible_along([[5, 0, 0], [-5, 0, 0]], up, up).tolist() == [True, False]
    # light behind the face: the surface shadows itself
    assert rs.visible_along([[5, 0, 0]], [[0, -1.0, 0]], [[0, 1.0, 0]]).tolist() == [False]
    with pytest.raises(InputError, match="dirs"):
        rs.visible_along([[5, 0, 0]], [[0, 1.0, 0]], [[0, 0, 0]])


def test_directional_soft_is_a_cone_of_directions():
    """Straight-down sun of angular radius 10 degrees, half-plane occluder x < 0 at y = 2: a
    ground point at x sees the directions up + tan(10 deg) (u, 0, v) whose ray crosses y = 2 at
    x + 2 tan(10 deg) u > 0, a circular segment of the disc of directions."""
    theta = 10.0
    s = Scene(camera=Camera(eye=(0.0, 1.0, 5.0), target=(0.0, 0.0, 0.0), fov_y_deg=60))
    s.add(Node(plane((10, 10)), name="ground"))
    s.add(Node(plane((20, 20)), transform=tf.translation((-10, 2, 0)) @ tf.rotation(
        (1, 0, 0), 180), name="occluder"))
    s.lights.append(DirectionalLight(direction=(0, -1, 0), angular_radius_deg=theta))
    w, h = 41, 31
    soft = rc.soft_visibility(s, w, h, samples=64, seed=5)
    ref = rc.visibility(s, w, h)
    g = ref["object_id"] == 0
    x = ref["position_ws"][..., 0].astype(float)
    want = segment(x / (2 * math.tan(math.radians(theta))))
    pen = g & (np.abs(x) < 0.3)
    assert pen.sum() > 30
    err = np.abs(soft - want)[g]
    assert err.mean() < 0.01 and err.max() < 0.12, (err.mean(), err.max())
    # the default is the light's own angular radius; 0 is the hard answer
    again = rc.soft_visibility(s, w, h, radius=theta, samples=64, seed=5)
    assert np.array_equal(soft, again)
    assert np.array_equal(rc.soft_visibility(s, w, h, radius=0, samples=4), ref["visibility"])
    # a narrower sun: a narrower penumbra (2 tan(2 deg) = 0.07 m)
    narrow = rc.soft_visibility(s, w, h, radius=2.0, samples=64, seed=5)
    assert (narrow[g & (x > 0.08)] == 1).all() and (narrow[g & (x < -0.08)] == 0).all()
    assert ((soft[g & (x > 0.08) & (x < 0.3)]) < 1).any()


# ------------------------------------------------------------------------------- spot defaults


def test_spot_soft_default_radius_is_the_lights():
    s = Scene(camera=Camera(eye=(0.0, 1.0, 5.0), target=(0, 0, 0), fov_y_deg=60))
    s.add(Node(plane((10, 10)), name="ground"))
    s.add(Node(plane((20, 20)), transform=tf.translation((-10, 3, 0)) @ tf.rotation(
        (1, 0, 0), 180), name="occluder"))
    s.lights.append(SpotLight(position=(0, 6, 0), direction=(0, -1, 0), outer_cone_deg=80,
                              radius_m=0.5))
    a = rc.soft_visibility(s, 24, 16, samples=16, seed=9)
    assert np.array_equal(a, rc.soft_visibility(s, 24, 16, radius=0.5, samples=16, seed=9))
    assert not np.array_equal(a, rc.soft_visibility(s, 24, 16, radius=0.05, samples=16, seed=9))


def test_orthonormal_basis():
    rng = np.random.default_rng(0)
    n = rng.normal(size=(500, 3))
    n = np.concatenate([n, [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, -1, 0]]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t1, t2 = rc.orthonormal_basis(n)
    for a, b in ((t1, t2), (t1, n), (t2, n)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 0, atol=1e-12)
    for a in (t1, t2):
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(np.cross(t1, t2), n, atol=1e-12)


def test_validation_names_the_argument():
    s = sun_scene((0, -1, 0))
    with pytest.raises(InputError, match="radius"):
        rc.soft_visibility(s, 8, 8, radius=90.0)
    bare = room_scene()
    bare.lights = [Light()]
    with pytest.raises(InputError, match="light_index"):
        rc.visibility(bare, 8, 8)
    with pytest.raises(InputError, match="light_index"):
        rc.soft_visibility(bare, 8, 8)
