"""Hand-built scenes with exactly known geometry for the ray-cast reference's tests (and the
render tests that compare against it): quads, a unit box, the box on a ground quad under a
spot light, occluders hung above the ground; and a synthetic reference dict for the metrics."""

from __future__ import annotations

import numpy as np

from sjena.scene import transforms as tf
from sjena.scene.model import Camera, Mesh, Node, Scene, SpotLight


def make_mesh(positions, normals, indices, name="mesh") -> Mesh:
    n = len(positions)
    # explicit tangents: no dependency on the tangent generator
    return Mesh(positions, normals, np.zeros((n, 2)), np.asarray(indices, np.int64),
                tangents=np.zeros((n, 4)) + [1, 0, 0, 1], name=name)


def face(centre, u, v, half_u, half_v):
    """Quad corners centre +- u*half_u +- v*half_v, wound so the normal is cross(u, v)."""
    c, u, v = (np.asarray(a, float) for a in (centre, u, v))
    corners = [c - u * half_u - v * half_v, c + u * half_u - v * half_v,
               c + u * half_u + v * half_v, c - u * half_u + v * half_v]
    return np.array(corners), np.cross(u, v), [[0, 1, 2], [0, 2, 3]]


def quad_mesh(centre, u, v, half_u, half_v, name="quad") -> Mesh:
    p, n, idx = face(centre, u, v, half_u, half_v)
    return make_mesh(p, np.tile(n, (4, 1)), idx, name)


def ground(half=5.0) -> Mesh:
    # u = z, v = x: cross(z, x) = +y
    return quad_mesh((0, 0, 0), (0, 0, 1), (1, 0, 0), half, half, "ground")


def box(half=0.5) -> Mesh:
    axes = [((1, 0, 0), (0, 1, 0), (0, 0, 1)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
            ((0, 1, 0), (0, 0, 1), (1, 0, 0)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
            ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (0, 1, 0), (1, 0, 0))]
    ps, ns, ids = [], [], []
    for n, u, v in axes:
        p, nn, idx = face(np.multiply(n, half), u, v, half, half)
        assert np.allclose(nn, n)
        ids += [[i + len(ps) for i in tri] for tri in idx]
        ps.extend(p)
        ns.extend([n] * 4)
    return make_mesh(np.array(ps), np.array(ns, float), ids, "box")


def box_scene(box_casts=True, camera=None) -> Scene:
    """Ground quad (y = 0, half 5), unit box spanning y in [1, 2], spot light at (0, 6, 0) down."""
    s = Scene(camera=camera or Camera(eye=(3.0, 7.0, 4.0), target=(0, 0, 0), fov_y_deg=50))
    s.add(Node(ground(), name="ground"))
    s.add(Node(box(0.5), transform=tf.translation((0, 1.5, 0)), casts_shadows=box_casts,
               name="box"))
    s.lights.append(SpotLight(position=(0, 6, 0), direction=(0, -1, 0), inner_cone_deg=20,
                              outer_cone_deg=30))
    return s


def side_camera():
    # low camera: sees the ground under occluders hung at y = 3 from below the occluder plane
    return Camera(eye=(0.0, 1.0, 5.0), target=(0.0, 0.0, 0.0), fov_y_deg=60)


def occluder_scene(u_half, v_half, centre, radius_light=True) -> Scene:
    s = Scene(camera=side_camera())
    s.add(Node(ground(), name="ground"))
    if u_half:
        # a one-sided quad facing down at y = 3; u = x, v = z: cross(x, z) = -y
        s.add(Node(quad_mesh(centre, (1, 0, 0), (0, 0, 1), u_half, v_half, "occ")))
    s.lights.append(SpotLight(position=(0, 6, 0), direction=(0, -1, 0), outer_cone_deg=80))
    return s


def synthetic_ref(ids, n_dot_l=None, in_cone=None):
    ids = np.asarray(ids, np.int32)
    return {"hit": ids >= 0, "object_id": ids,
            "n_dot_l": np.ones(ids.shape) if n_dot_l is None else n_dot_l,
            "in_cone": np.ones(ids.shape, bool) if in_cone is None else in_cone}
