"""Camera control: fly (WASD/QE, mouse-look on the right button) and orbit (left-drag
around a target, wheel to zoom, middle-drag to pan). Pure logic, no window: the app feeds
it input and time, and asks it for the eye, target and up.

Motion is frame-rate independent (speeds are per second) and scaled to the scene's size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from relief_core.scene import CameraSpec

_MAX_PITCH = math.radians(89.0)


@dataclass
class Keys:
    """Movement keys held this frame."""

    forward: bool = False
    back: bool = False
    left: bool = False
    right: bool = False
    down: bool = False
    up: bool = False
    fast: bool = False


@dataclass
class CameraControl:
    home: CameraSpec
    scene_radius: float
    mode: str = "orbit"  # or "fly"
    eye: np.ndarray = field(init=False)
    yaw: float = field(init=False)  # about world up, radians
    pitch: float = field(init=False)
    distance: float = field(init=False)  # to the orbit target
    fov: float = field(init=False)

    def __post_init__(self) -> None:
        self.reset()

    # --- state ---------------------------------------------------------------------------------

    def reset(self) -> None:
        """Back to the scene's camera."""
        h = self.home
        self.world_up = h.up / np.linalg.norm(h.up)
        d = h.target - h.eye
        self.eye = h.eye.astype(float).copy()
        self.distance = float(np.linalg.norm(d))
        self.fov = h.fov
        self._set_direction(d / self.distance)

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        """Two horizontal axes perpendicular to world up."""
        up = self.world_up
        a = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        return a, np.cross(up, a)

    def _set_direction(self, f: np.ndarray) -> None:
        a, b = self._basis()
        self.pitch = float(
            np.clip(math.asin(np.clip(f @ self.world_up, -1, 1)), -_MAX_PITCH, _MAX_PITCH)
        )
        self.yaw = math.atan2(float(f @ b), float(f @ a))

    def forward(self) -> np.ndarray:
        a, b = self._basis()
        cp = math.cos(self.pitch)
        return (
            cp * math.cos(self.yaw) * a
            + cp * math.sin(self.yaw) * b
            + math.sin(self.pitch) * self.world_up
        )

    def target(self) -> np.ndarray:
        return self.eye + self.forward() * self.distance

    def spec(self) -> CameraSpec:
        return CameraSpec(
            eye=self.eye.copy(), target=self.target(), up=self.world_up.copy(), fov=self.fov
        )

    def toggle_mode(self) -> None:
        self.mode = "fly" if self.mode == "orbit" else "orbit"

    # --- input ---------------------------------------------------------------------------------

    @property
    def speed(self) -> float:
        """World units per second: the scene's size, so every scene feels the same."""
        return max(self.scene_radius, 1e-6) * 0.8

    def move(self, keys: Keys, dt: float) -> bool:
        """Fly movement for one frame of dt seconds; True if the camera moved."""
        step = self.speed * dt * (4.0 if keys.fast else 1.0)
        f = self.forward()
        right = np.cross(f, self.world_up)
        right /= np.linalg.norm(right)
        delta = (
            f * (keys.forward - keys.back)
            + right * (keys.right - keys.left)
            + self.world_up * (keys.up - keys.down)
        )
        if not delta.any():
            return False
        self.eye = self.eye + delta * step
        return True

    def look(self, dx: float, dy: float) -> None:
        """Mouse-look (fly) by a drag of dx, dy pixels: the eye stays, the view turns."""
        self.yaw -= dx * 0.004
        self.pitch = float(np.clip(self.pitch - dy * 0.004, -_MAX_PITCH, _MAX_PITCH))

    def orbit(self, dx: float, dy: float) -> None:
        """Left-drag: turn around the target, which stays."""
        t = self.target()
        self.yaw -= dx * 0.006
        self.pitch = float(np.clip(self.pitch + dy * 0.006, -_MAX_PITCH, _MAX_PITCH))
        self.eye = t - self.forward() * self.distance

    def pan(self, dx: float, dy: float, viewport_height: float) -> None:
        """Middle-drag: slide eye and target together, the point under the mouse following it."""
        f = self.forward()
        right = np.cross(f, self.world_up)
        right /= np.linalg.norm(right)
        up = np.cross(right, f)
        scale = 2.0 * self.distance * math.tan(math.radians(self.fov) / 2) / max(viewport_height, 1)
        self.eye = self.eye + (-right * dx + up * dy) * scale

    def zoom(self, wheel: float) -> None:
        """Wheel: move toward the target (orbit) or forward (fly), by a fraction per notch."""
        factor = 0.85**wheel
        if self.mode == "orbit":
            t = self.target()
            self.distance = float(
                np.clip(self.distance * factor, 1e-4 * self.scene_radius, 1e3 * self.scene_radius)
            )
            self.eye = t - self.forward() * self.distance
        else:
            self.eye = self.eye + self.forward() * self.speed * 0.25 * wheel
