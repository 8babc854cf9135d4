"""Orbit and fly camera controller: turns mouse and key motion into a :class:`sjena.Camera`.

The controller keeps the camera's ``eye`` and ``target`` themselves as its state (not angles), so
that before any input it yields the scene's camera exactly, bit for bit: the viewer's first frame
is then the headless render of the scene. World +Y is up, as everywhere in sjena.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..scene.model import Camera

#: Elevation limit of orbiting and looking, degrees: at +-90 the view direction would be parallel
#: to the up vector and the camera's roll undefined.
MAX_PITCH_DEG = 89.0


@dataclass
class CameraControls:
    """How far one unit of input moves the camera.

    Attributes:
        orbit_deg_per_px: rotation per pixel of mouse drag (orbit and fly look), degrees.
        zoom_per_step: distance factor per scroll step towards the target, in (0, 1).
        fly_speed: WASD speed in units of the eye-target distance per second (so it scales with
            the scene), > 0.
        fast_factor: speed multiplier while Shift is held.
    """

    orbit_deg_per_px: float = 0.3
    zoom_per_step: float = 0.85
    fly_speed: float = 0.6
    fast_factor: float = 4.0


def _direction(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Unit vector at ``yaw`` about +Y from -Z (towards +X) and ``pitch`` above the XZ plane."""
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    return np.array([math.cos(p) * math.sin(y), math.sin(p), -math.cos(p) * math.cos(y)])


def _angles(v: np.ndarray) -> tuple[float, float]:
    """Inverse of :func:`_direction` for any non-zero ``v``: (yaw, pitch) in degrees."""
    v = v / np.linalg.norm(v)
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, v[1]))))
    yaw = math.degrees(math.atan2(v[0], -v[2]))
    return yaw, pitch


class CameraController:
    """Orbit (around ``target``), pan, zoom and fly (WASD, mouse look) a camera.

    An orthographic camera stays one: zooming scales its view height with the distance, and
    panning follows the cursor at its metres per pixel. A camera with intrinsics is shown as a
    centred camera of its vertical field of view (K fixes the aspect ratio, a window's is the
    user's to change)."""

    def __init__(self, camera: Camera, controls: CameraControls | None = None):
        self.controls = controls or CameraControls()
        self._home = camera
        self.reset()

    def reset(self) -> None:
        """Back to the camera the controller was made with."""
        c = self._home
        self.eye = np.array(c.eye, dtype=np.float64)
        self.target = np.array(c.target, dtype=np.float64)
        self.up, self.fov_y_deg, self.near, self.far = c.up, c.fov_y_deg, c.near, c.far
        self.ortho_height_m = c.ortho_height_m

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.target - self.eye))

    @property
    def forward(self) -> np.ndarray:
        return (self.target - self.eye) / self.distance

    def _basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f = self.forward
        right = np.cross(f, (0.0, 1.0, 0.0))
        right /= max(np.linalg.norm(right), 1e-12)
        return f, right, np.cross(right, f)

    def camera(self) -> Camera:
        return dataclasses.replace(
            self._home, eye=tuple(self.eye), target=tuple(self.target), up=self.up,
            fov_y_deg=self.fov_y_deg, near=self.near, far=self.far,
            ortho_height_m=self.ortho_height_m, intrinsics=None, intrinsics_size=None)

    def orbit(self, dx_px: float, dy_px: float) -> None:
        """Rotate the eye around the target: drag right turns the scene right, drag up looks
        from higher."""
        yaw, pitch = _angles(self.eye - self.target)
        k = self.controls.orbit_deg_per_px
        pitch = max(-MAX_PITCH_DEG, min(MAX_PITCH_DEG, pitch + dy_px * k))
        self.eye = self.target + self.distance * _direction(yaw - dx_px * k, pitch)

    def look(self, dx_px: float, dy_px: float) -> None:
        """Fly mode's mouse look: turn the view direction around the eye."""
        yaw, pitch = _angles(self.forward)
        k = self.controls.orbit_deg_per_px
        pitch = max(-MAX_PITCH_DEG, min(MAX_PITCH_DEG, pitch - dy_px * k))
        self.target = self.eye + self.distance * _direction(yaw + dx_px * k, pitch)

    def pan(self, dx_px: float, dy_px: float, viewport_height_px: int) -> None:
        """Slide eye and target together so that the target plane follows the cursor."""
        _, right, up = self._basis()
        view_height_m = self.ortho_height_m if self.ortho_height_m is not None else (
            2.0 * self.distance * math.tan(math.radians(self.fov_y_deg) / 2))
        metres_per_px = view_height_m / max(viewport_height_px, 1)
        shift = (-dx_px * right + dy_px * up) * metres_per_px
        self.eye += shift
        self.target += shift

    def zoom(self, steps: float) -> None:
        """Move the eye towards (steps > 0) or away from the target, never through it nor past
        the far plane."""
        d = self.distance * self.controls.zoom_per_step ** steps
        d = min(max(d, 2.0 * self.near), 0.9 * self.far)
        if self.ortho_height_m is not None:  # moving closer shows nothing larger: zoom the view
            self.ortho_height_m *= d / self.distance
        self.eye = self.target - d * self.forward

    def fly(self, forward: float, right: float, up: float, dt_s: float, fast: bool = False
            ) -> None:
        """Translate eye and target along the view axes; arguments are -1..1 key states."""
        f, r, _ = self._basis()
        speed = self.controls.fly_speed * self.distance * (self.controls.fast_factor if fast
                                                            else 1.0)
        # Vertical motion is along world up, not the view's up, so Q/E never tilt the path.
        shift = (forward * f + right * r + up * np.array([0.0, 1.0, 0.0])) * speed * dt_s
        self.eye = self.eye + shift
        self.target = self.target + shift
