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


def top_down_scene(material: Material, light: SpotLight, half: float = 1.0,
                   eye=(0.0, 3.0, 0.0001), fov=40.0) -> Scene:
    cam = Camera(eye=eye, target=(0, 0, 0), up=(0, 0, -1), fov_y_deg=fov, near=0.1, far=20)
    return Scene([Node(quad_mesh(half), material, np.eye(4))], [light], cam,
                 background=(0, 0, 0))


def translated(x, y, z):
    return tf.translation((x, y, z))
