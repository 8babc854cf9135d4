"""4x4 transform helpers, float64, column-vector convention (``p' = M @ p``).

Conventions (OpenGL): right-handed world, +Y up, the camera looks down its -Z axis, clip space
depth in [-1, 1]. Matrix names read right to left: ``clip_from_world`` maps world to clip space.
"""

from __future__ import annotations

import math

import numpy as np


def _vec3(v) -> np.ndarray:
    return np.asarray(v, dtype=np.float64).reshape(3)


def normalize(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n == 0, 1, n)


def translation(offset) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = _vec3(offset)
    return m


def scaling(factors) -> np.ndarray:
    f = np.broadcast_to(np.asarray(factors, dtype=np.float64), (3,))
    return np.diag([f[0], f[1], f[2], 1.0])


def rotation(axis, angle_deg: float) -> np.ndarray:
    """Rotation by ``angle_deg`` degrees about ``axis`` (right-hand rule)."""
    x, y, z = normalize(_vec3(axis))
    a = math.radians(angle_deg)
    c, s, t = math.cos(a), math.sin(a), 1 - math.cos(a)
    m = np.eye(4)
    m[:3, :3] = [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
    return m


def _cross(a: list, b: list) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _unit(v: list) -> list:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return [c / n for c in v]


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """``view_from_world`` for a camera at ``eye`` looking at ``target``.

    On plain floats: it runs once or more per frame, and ``np.cross`` on 3-vectors cost about
    70 us a call (measured on the 2-core CPU machine), most of a moving camera's frame."""
    e, t, u = _vec3(eye).tolist(), _vec3(target).tolist(), _vec3(up).tolist()
    forward = _unit([t[0] - e[0], t[1] - e[1], t[2] - e[2]])
    right = _cross(forward, u)
    if math.sqrt(sum(c * c for c in right)) < 1e-9:  # looking along up: any perpendicular
        right = _cross(forward, [1.0, 0.0, 0.0] if abs(forward[0]) < 0.9 else [0.0, 0.0, 1.0])
    right = _unit(right)
    true_up = _cross(right, forward)
    back = [-c for c in forward]
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, true_up, back
    m[:3, 3] = [-(right[0] * e[0] + right[1] * e[1] + right[2] * e[2]),
                -(true_up[0] * e[0] + true_up[1] * e[1] + true_up[2] * e[2]),
                -(back[0] * e[0] + back[1] * e[1] + back[2] * e[2])]
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """``clip_from_view``: OpenGL perspective projection, depth mapped to [-1, 1]."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def transform_points(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 affine or projective matrix to (N, 3) points; divides by w."""
    p = np.asarray(points, dtype=np.float64)
    h = p @ m[:3, :3].T + m[:3, 3]
    w = p @ m[3, :3] + m[3, 3]
    return h / w[..., None]


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """Inverse transpose of the upper 3x3: transforms normals correctly under non-uniform scale."""
    return np.linalg.inv(model[:3, :3]).T
