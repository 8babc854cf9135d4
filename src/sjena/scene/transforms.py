"""4x4 transform helpers, float64, column-vector convention (``p' = M @ p``).

Conventions (OpenGL): right-handed world, +Y up, the camera looks down its -Z axis, clip space
depth in [-1, 1]. Matrix names read right to left: ``clip_from_world`` maps world to clip space.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import MAX_COORD_M, array, direction, number, vector
from ..errors import InputError

#: Largest eye or target coordinate of ``look_at``, metres: a camera or light may stand farther
#: out than any scene coordinate (the scene model's MAX_VIEW_M, which cameras and lights obey).
#: Cameras and lights may stand at model.MAX_VIEW_M (1e11 m); what they look at lies beyond
#: (a light's position plus its direction), so eye and target are bounded ten times farther.
_MAX_EYE_M = 1000 * MAX_COORD_M


def _vec3(name: str, v, hi: float = MAX_COORD_M) -> list[float]:
    """3 finite numbers within +-``hi``, as a list of floats, or an InputError naming ``name``."""
    # What the renderer passes every frame, a camera's checked tuples and light positions and
    # directions as float arrays, takes this short path; checks.vector, which also words the
    # error, costs several times more (docs/performance.md, "Costs behind code choices").
    x = v.tolist() if type(v) is np.ndarray and v.shape == (3,) and v.dtype.kind == "f" else (
        list(v) if type(v) is tuple and len(v) == 3 else None)
    if x is not None and all(type(c) is float and math.isfinite(c) and abs(c) <= hi for c in x):
        return x
    return list(vector(name, v, 3, hi=hi, scalar=False))


def normalize(v) -> np.ndarray:
    """``v`` (one vector, or an array of them along the last axis) scaled to unit length."""
    if isinstance(v, (str, bytes)):
        raise InputError(f"v: expected a vector or an array of vectors, got {v!r}")
    try:
        a = np.asarray(v)
    except (TypeError, ValueError):  # ragged nesting
        raise InputError(f"v: expected a vector or an array of vectors, got {v!r}") from None
    if a.ndim == 0 or a.shape[-1] == 0 or a.dtype.kind not in "fiu":
        raise InputError(f"v: expected a vector or an array of vectors of numbers, got {v!r}")
    a = a.astype(np.float64, copy=False)
    if not np.isfinite(a).all():
        raise InputError("v: contains NaN or infinity")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if not n.all():  # a zero vector has no direction; zeros back would pass for one
        raise InputError("v: must not be the zero vector" if a.ndim == 1 else
                         f"v: has a zero vector at index {np.argwhere(n[..., 0] == 0)[0].tolist()}")
    return a / n


def translation(offset) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = vector("offset", offset, 3, scalar=False)
    return m


def scaling(factors) -> np.ndarray:
    """Scale by one number on every axis or three; none may be 0 (that is not invertible)."""
    f = vector("factors", factors, 3)
    if min(abs(x) for x in f) < 1e-12:
        raise InputError(f"factors: must not be 0, got {list(f)}")
    return np.diag([f[0], f[1], f[2], 1.0])


def rotation(axis, angle_deg: float) -> np.ndarray:
    """Rotation by ``angle_deg`` degrees about ``axis`` (right-hand rule)."""
    x, y, z = direction("axis", axis, min_length=1e-12)  # as scene files check it
    a = math.radians(number("angle_deg", angle_deg))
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
    """``view_from_world`` for a camera at ``eye`` looking at ``target`` (a different point),
    ``up`` not zero (along the view direction, any perpendicular serves).

    On plain floats: it runs once or more per frame, and ``np.cross`` on 3-vectors was most of
    a moving camera's frame (docs/performance.md, "Where the time goes")."""
    e, t = _vec3("eye", eye, _MAX_EYE_M), _vec3("target", target, _MAX_EYE_M)
    u = _vec3("up", up)
    forward = [t[0] - e[0], t[1] - e[1], t[2] - e[2]]
    if math.hypot(*forward) < 1e-9:
        raise InputError("target: must differ from eye")
    if math.hypot(*u) < 1e-9:
        raise InputError("up: must not be the zero vector (usually (0, 1, 0))")
    forward = _unit(forward)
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
    """``clip_from_view``: OpenGL perspective projection, depth mapped to [-1, 1];
    0 < fov_y_deg < 180, aspect > 0, 0 < near < far."""
    if not (type(fov_y_deg) is type(aspect) is type(near) is type(far) is float
            and 0 < fov_y_deg < 180 and 0 < aspect < math.inf and 0 < near < far < math.inf):
        # The test above passes a camera's own checked floats (every frame) at a fraction of
        # the cost of the checks here, which take numpy and int numbers too and word the error
        # for the rest (docs/performance.md, "Costs behind code choices").
        fov_y_deg = number("fov_y_deg", fov_y_deg, 0, 180, lo_open=True, hi_open=True)
        aspect = number("aspect", aspect, 0, lo_open=True)
        near = number("near", near, 0, lo_open=True)
        far = number("far", far)
        if not far > near:
            raise InputError(f"far: expected a number > near ({near!r}), got {far!r}")
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def frustum(left: float, right: float, bottom: float, top: float, near: float, far: float
            ) -> np.ndarray:
    """Off-axis perspective (``glFrustum``); the extents are slopes (tangents) of the edges."""
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 / (right - left)
    m[0, 2] = (right + left) / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[1, 2] = (top + bottom) / (top - bottom)
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def ortho(left: float, right: float, bottom: float, top: float, near: float, far: float
          ) -> np.ndarray:
    """Orthographic projection (``glOrtho``), depth to [-1, 1]."""
    m = np.eye(4)
    m[0, 0], m[0, 3] = 2.0 / (right - left), -(right + left) / (right - left)
    m[1, 1], m[1, 3] = 2.0 / (top - bottom), -(top + bottom) / (top - bottom)
    m[2, 2], m[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return m


def intrinsics_projection(fx: float, fy: float, cx: float, cy: float, width: float,
                          height: float, near: float, far: float) -> np.ndarray:
    """``clip_from_view`` of a pinhole camera with intrinsics ``K = [[fx, 0, cx], [0, fy, cy],
    [0, 0, 1]]`` in pixels for ``width`` x ``height`` images, exactly, off-axis where (cx, cy)
    is not the centre and with non-square pixels where fx != fy.

    Pixel (row r, column c) covers [c, c + 1] x [r, r + 1] and is sampled at its centre, as
    OpenCV takes it. A view-space point (X, Y, Z) (OpenGL axes: x right, y up, looking down -z)
    is (X, -Y, -Z) in OpenCV's axes (x right, y down, z forward), so with depth d = -Z > 0::

        u = fx X / d + cx                     v = -fy Y / d + cy
        x_ndc = 2 u / w - 1                   y_ndc = 1 - 2 v / h     (row 0 at the top)
              = (2 fx / w) X / d + 2 cx / w - 1     = (2 fy / h) Y / d + 1 - 2 cy / h

    and clip = ndc * w_clip with w_clip = d = -Z gives the rows
    ``[2 fx / w, 0, 1 - 2 cx / w, 0]`` and ``[0, 2 fy / h, 2 cy / h - 1, 0]``; depth is
    :func:`perspective`'s (near to -1, far to +1). It is ``glFrustum`` with edge slopes
    left = -cx / fx, right = (w - cx) / fx, bottom = -(h - cy) / fy, top = cy / fy. Only the
    ratios fx / w, cx / w, fy / h, cy / h enter: the same K scaled with the image gives the same
    matrix.
    """
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 * fx / width
    m[0, 2] = 1.0 - 2.0 * cx / width
    m[1, 1] = 2.0 * fy / height
    m[1, 2] = 2.0 * cy / height - 1.0
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


#: What a camera pose's axes mean: OpenGL (and pyrender, trimesh, Blender): x right, y up,
#: looking down -z; OpenCV (and COLMAP, most datasets): x right, y down, looking down +z.
POSE_CONVENTIONS = ("opengl", "opencv")


def camera_axes(name: str, pose, convention: str = "opengl"
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 4x4 ``world_from_camera`` pose (rigid: a rotation and a translation) as its eye, unit
    forward (view) direction and unit up vector in world space.

    ``convention`` says which way the pose's camera axes point (:data:`POSE_CONVENTIONS`); the
    OpenCV axes are OpenGL's with y and z negated.
    """
    if convention not in POSE_CONVENTIONS:
        raise InputError(f"convention: expected one of {', '.join(POSE_CONVENTIONS)}, got "
                         f"{convention!r}")
    m = array(name, pose, (4, 4)).astype(np.float64)
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-9):
        raise InputError(f"{name}: expected the last row (0, 0, 0, 1) of a rigid pose, got "
                         f"{m[3].tolist()}")
    r = m[:3, :3]
    err = float(np.abs(r.T @ r - np.eye(3)).max())
    if err > 1e-6:
        raise InputError(f"{name}: its 3x3 part is not a rotation (columns not orthonormal, "
                         f"off by {err:.3g}: scale or shear?); give world_from_camera of a "
                         "rigid camera")
    if np.linalg.det(r) < 0:
        raise InputError(f"{name}: its 3x3 part mirrors (determinant -1); a camera pose is a "
                         "rotation (flip an axis of the convention instead?)")
    eye = m[:3, 3]
    if convention == "opengl":
        forward, up = -r[:, 2], r[:, 1]
    else:
        forward, up = r[:, 2], -r[:, 1]
    return eye, forward / np.linalg.norm(forward), up / np.linalg.norm(up)


def transform_points(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 affine or projective matrix to (N, 3) points; divides by w."""
    m = array("m", m, (4, 4))
    p = array("points", points, (None, 3), nonempty=False).astype(np.float64, copy=False)
    h = p @ m[:3, :3].T + m[:3, 3]
    w = p @ m[3, :3] + m[3, 3]
    return h / w[..., None]


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """Inverse transpose of the upper 3x3: transforms normals correctly under non-uniform scale."""
    r = array("model", model, (4, 4))[:3, :3]
    # Exactly singular only: each node's own transform is held to a relative determinant test
    # (model.MIN_DET_RATIO), and its product with others (small scales nested) may have a tiny
    # determinant and still be invertible.
    if np.linalg.det(r) == 0:
        raise InputError("model: its upper 3x3 is singular (zero scale?), so normals have no "
                         "transform")
    return np.linalg.inv(r).T
