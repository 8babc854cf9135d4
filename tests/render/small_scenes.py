"""Small hand-built scenes for exact tests."""

import numpy as np

from sjena.scene import transforms as tf
from sjena.scene.model import Camera, Material, Mesh, Node, Scene, SpotLight


def quad_mesh(half: float = 1.0) -> Mesh:
    """A 2*half square in the XZ plane at y = 0, normal +Y, u along +X, v along -Z, with the
    analytic tangent frame T = +X, w = +1 (so B = cross(N, T) = -Z)."""
    p = np.array([[-half, 0, half], [half, 0, half], [half, 0, -half], [-half, 0, -half]], float)
    n = np.tile([0.0, 1.0, 0.0], (4, 1))
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    t = np.tile([1.0, 0.0, 0.0, 1.0], (4, 1))
    return Mesh(p, n, uv, np.array([[0, 1, 2], [0, 2, 3]]), tangents=t, name="quad")


def lab_scene() -> Scene:
    """The bad-input tests' scene: the quad of :func:`quad_mesh` (node "quad") under a spot
    light, named "lab", the names error messages are checked for."""
    return Scene([Node(quad_mesh(1.0), name="quad")], [SpotLight(position=(0, 3, 0),
                 direction=(0, -1, 0))], name="lab")


def top_down_scene(material: Material, light: SpotLight, half: float = 1.0,
                   eye=(0.0, 3.0, 0.0001), fov=40.0) -> Scene:
    cam = Camera(eye=eye, target=(0, 0, 0), up=(0, 0, -1), fov_y_deg=fov, near=0.1, far=20)
    return Scene([Node(quad_mesh(half), material, np.eye(4))], [light], cam,
                 background=(0, 0, 0))


def translated(x, y, z):
    return tf.translation((x, y, z))


def pixel_rays(scene: Scene, w: int, h: int):
    """Near- and far-plane points (H, W, 3) of every pixel centre's camera ray, row 0 at the top,
    from the camera matrices alone (independent of the renderer)."""
    inv = np.linalg.inv(scene.camera.clip_from_world(w / h))
    c, r = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    ndc = np.stack([c / w * 2 - 1, 1 - r / h * 2], axis=-1)

    def unproject(z):
        p = np.concatenate([ndc, np.full(ndc.shape[:2] + (1,), z), np.ones(ndc.shape[:2] + (1,))],
                           axis=-1) @ inv.T
        return p[..., :3] / p[..., 3:]

    return unproject(-1.0), unproject(1.0)


def hit_plane(a, b, y: float):
    """Where the rays from a to b meet the plane at height y."""
    t = (a[..., 1] - y) / (a[..., 1] - b[..., 1])
    return a + (b - a) * t[..., None]


def top_down_light(**kw) -> SpotLight:
    """The spot light of :func:`top_down_scene`'s tests: above and beside the quad, aimed at its
    centre, its cone wide enough to light all of it evenly (``kw``: SpotLight fields)."""
    kw.setdefault("inner_cone_deg", 75.0)
    kw.setdefault("outer_cone_deg", 80.0)
    return SpotLight.aimed((0.6, 2.5, 0.4), (0.0, 0.0, 0.0), **kw)


def pixel_points_on_ground(scene: Scene, w: int, h: int):
    """World points where each pixel centre's ray meets y = 0 (the quad), row 0 at the top."""
    return hit_plane(*pixel_rays(scene, w, h), 0.0)
