"""Camera control maths, without a window."""

from __future__ import annotations

import numpy as np

from relief_core.scene import CameraSpec
from viewer.controls import CameraControl, Keys

HOME = CameraSpec(
    eye=np.array([0.9, -2.6, 1.5]),
    target=np.array([0.0, 0.1, 0.25]),
    up=np.array([0.0, 0.0, 1.0]),
    fov=45.0,
)


def test_starts_and_resets_at_the_scene_camera() -> None:
    c = CameraControl(home=HOME, scene_radius=1.5)
    s = c.spec()
    assert np.allclose(s.eye, HOME.eye) and np.allclose(s.target, HOME.target)
    c.orbit(120, -40)
    c.move(Keys(forward=True), 0.5)
    assert not np.allclose(c.spec().eye, HOME.eye)
    c.reset()
    assert np.allclose(c.spec().eye, HOME.eye) and np.allclose(c.spec().target, HOME.target)


def test_orbit_keeps_the_target_and_distance() -> None:
    c = CameraControl(home=HOME, scene_radius=1.5)
    t0, d0 = c.target(), np.linalg.norm(HOME.target - HOME.eye)
    for dx, dy in ((40, 0), (0, 25), (-300, 80), (0, -500)):
        c.orbit(dx, dy)
        assert np.allclose(c.target(), t0, atol=1e-9)
        assert np.isclose(np.linalg.norm(c.eye - t0), d0)
    # Pitch is clamped short of the pole: up never becomes parallel to the view.
    c.orbit(0, 10_000)
    f = c.forward()
    assert abs(f @ np.array([0, 0, 1.0])) < np.sin(np.radians(89.5))


def test_fly_is_frame_rate_independent_and_scaled_to_the_scene() -> None:
    a = CameraControl(home=HOME, scene_radius=1.5)
    b = CameraControl(home=HOME, scene_radius=1.5)
    keys = Keys(forward=True, right=True)
    a.move(keys, 0.1)
    for _ in range(10):
        b.move(keys, 0.01)
    assert np.allclose(a.eye, b.eye)
    big = CameraControl(home=HOME, scene_radius=150.0)
    big.move(Keys(forward=True), 0.1)
    c = CameraControl(home=HOME, scene_radius=1.5)
    c.move(Keys(forward=True), 0.1)
    assert np.isclose(np.linalg.norm(big.eye - HOME.eye), 100 * np.linalg.norm(c.eye - HOME.eye))
    fast = CameraControl(home=HOME, scene_radius=1.5)
    fast.move(Keys(forward=True, fast=True), 0.1)
    assert np.isclose(np.linalg.norm(fast.eye - HOME.eye), 4 * np.linalg.norm(c.eye - HOME.eye))


def test_look_turns_in_place_and_zoom_moves_toward_the_target() -> None:
    c = CameraControl(home=HOME, scene_radius=1.5, mode="fly")
    e0 = c.eye.copy()
    c.look(50, 20)
    assert np.allclose(c.eye, e0) and not np.allclose(c.target(), HOME.target)
    o = CameraControl(home=HOME, scene_radius=1.5)
    t0 = o.target()
    o.zoom(2)
    assert np.allclose(o.target(), t0)
    assert np.linalg.norm(o.eye - t0) < np.linalg.norm(HOME.eye - t0)
    o.pan(30, 10, 600)
    assert not np.allclose(o.target(), t0)
