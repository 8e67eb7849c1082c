"""Pinhole camera with OpenGL conventions (docs/design.md, "Geometry conventions").

All matrices are float64; the renderer converts to float32 only after moving
geometry into eye space, so large world coordinates keep their precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from relief_core.scene import CameraSpec, Light, Scene


def vector_length(v: np.ndarray) -> float:
    """What ``np.linalg.norm`` gives a vector, bit for bit (the square root of its dot with
    itself), without its 3 µs of dispatch: a frame asks for dozens (the view matrix, the
    face views)."""
    return math.sqrt(float(v @ v))


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / vector_length(v)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors: ``np.cross``'s products and differences, without its axis
    handling (a tenth of its time)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """World → eye (view) matrix, 4×4 float64; the camera looks down −z."""
    up = np.asarray(up, np.float64)
    f = _normalize(np.asarray(target, np.float64) - eye)
    side = _cross(f, up)
    if not vector_length(side) > 1e-12 * vector_length(up):
        raise ValueError("look_at: up is parallel to the viewing direction")
    s = _normalize(side)
    u = _cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    f = 1.0 / math.tan(math.radians(fov_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


@dataclass
class Camera:
    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov: float
    width: int
    height: int
    near: float = 0.01
    far: float = 100.0

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def view(self) -> np.ndarray:
        return look_at(self.eye, self.target, self.up)

    def projection(self) -> np.ndarray:
        return perspective(self.fov, self.aspect, self.near, self.far)

    def fit_clip_planes(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Choose near/far so the box [lo, hi] lies between them, with margin."""
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        zs = -(self.view()[:3, :3] @ corners.T + self.view()[:3, 3:4])[2]
        far = max(float(zs.max()) * 1.05, 1e-3)
        radius = float(np.linalg.norm(hi - lo)) + 1e-9
        near = float(zs.min()) * 0.95
        # Never let near collapse: depth precision goes as far/near.
        self.near = max(near, far * 1e-5, radius * 1e-6)
        self.far = max(far, self.near * 2.0)

    def pixel_rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit world-space ray directions through every pixel centre, H×W×3, and the eye."""
        w, h = self.width, self.height
        px = (np.arange(w) + 0.5) / w * 2.0 - 1.0
        py = 1.0 - (np.arange(h) + 0.5) / h * 2.0
        t = math.tan(math.radians(self.fov) / 2.0)
        x, y = np.meshgrid(px * t * self.aspect, py * t)
        d_eye = np.stack([x, y, -np.ones_like(x)], axis=-1)
        rot = self.view()[:3, :3].T  # eye → world
        d = d_eye @ rot.T
        return d / np.linalg.norm(d, axis=-1, keepdims=True), self.eye.copy()

    def corner_rays(self) -> np.ndarray:
        """The view frustum's four corner directions (world, unit), at the image's edges."""
        t = math.tan(math.radians(self.fov) / 2.0)
        rot = self.view()[:3, :3].T  # eye → world
        d = np.array([[x * t * self.aspect, y * t, -1.0] for x in (-1.0, 1.0) for y in (-1.0, 1.0)])
        d = d @ rot.T
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def forward(self) -> np.ndarray:
        return _normalize(self.target - self.eye)


def default_camera_spec(scene: Scene) -> CameraSpec:
    """Frame the scene: look at its centre from the front-right-above."""
    if scene.camera is not None:
        return scene.camera
    lo, hi = scene.bounds()
    center = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    fov = 45.0
    direction = _normalize(np.array([0.0, -3.0, 2.0]))
    dist = radius / math.sin(math.radians(fov) / 2.0) * 1.05
    return CameraSpec(
        eye=center + direction * dist, target=center, up=np.array([0.0, 0.0, 1.0]), fov=fov
    )


def default_light(scene: Scene) -> Light:
    """From the upper left of the starting view, and toward the viewer."""
    if scene.light is not None:
        return scene.light
    spec = default_camera_spec(scene)
    f = _normalize(spec.target - spec.eye)
    right = _normalize(np.cross(f, spec.up))
    up = np.cross(right, f)
    d = -0.5 * right + 0.6 * up - 0.6 * f
    return Light(direction=_normalize(d))


def make_camera(spec: CameraSpec, width: int, height: int, scene: Scene | None = None) -> Camera:
    cam = Camera(
        eye=spec.eye.astype(np.float64),
        target=spec.target.astype(np.float64),
        up=spec.up.astype(np.float64),
        fov=float(spec.fov),
        width=width,
        height=height,
    )
    if scene is not None:
        cam.fit_clip_planes(*scene.bounds())
    return cam
