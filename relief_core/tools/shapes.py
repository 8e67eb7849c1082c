"""Meshes made deterministically with trimesh, to bake into relief objects and measure
against themselves (``relief bench sphere``, the tests): shapes that are hard for a box of
relief textures in different ways. None is tuned to pass: each is what its name says.

- ``teapot``: a lathed body with a lid knob, a spout and a handle — the handle's inner
  side and the body behind it are undercuts along two axes.
- ``torus_through_sphere``: a ring whose tube passes through a ball — surfaces in front of
  and behind each other along every axis.
- ``table``: a thin top on four thin legs — the underside of the top, seen between legs.
- ``rough_blob``: a ball under small, dense bumps — folds at every silhouette.
- ``ledge_box``: a tall block with a low one beside it — the ledge's top, seen at eye level.
- ``ring_on_post``: a post through a ring, with a gap between them — the ring's inner wall
  and the post under it are in no face's first layer.
- ``rod_on_post``: a round rod across a post — its underside, seen with the eye at its
  height, is a curved surface in the box's bottom face seen edge on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh


def _painted(parts: list[trimesh.Trimesh], colors: list[tuple[float, float, float]]):
    """The parts as one mesh, each part's vertices in its own colour, shaded by height so
    that the colour varies over the surface."""
    out = []
    for part, rgb in zip(parts, colors, strict=True):
        z = part.vertices[:, 2]
        span = max(float(np.ptp(z)), 1e-9)
        shade = 0.75 + 0.25 * (z - z.min()) / span
        part.visual.vertex_colors = np.round(
            np.clip(np.asarray(rgb)[None, :] * shade[:, None], 0, 1) * 255
        ).astype(np.uint8)
        out.append(part)
    mesh = trimesh.util.concatenate(out)
    return mesh


def _moved(mesh: trimesh.Trimesh, matrix: np.ndarray | None = None, offset=(0, 0, 0)):
    if matrix is not None:
        mesh.apply_transform(matrix)
    mesh.apply_translation(offset)
    return mesh


def teapot() -> trimesh.Trimesh:
    profile = np.array(
        [
            [0.0, 0.0],
            [0.2, 0.0],
            [0.3, 0.08],
            [0.34, 0.2],
            [0.32, 0.32],
            [0.22, 0.42],
            [0.14, 0.44],
            [0.05, 0.47],
            [0.06, 0.52],
            [0.0, 0.54],
        ]
    )
    body = trimesh.creation.revolve(profile, sections=64)
    rot = trimesh.transformations.rotation_matrix
    spout = trimesh.creation.cylinder(radius=0.04, height=0.32, sections=20)
    spout = _moved(spout, rot(np.radians(55), [0, 1, 0]), (0.36, 0.0, 0.28))
    handle = trimesh.creation.torus(major_radius=0.13, minor_radius=0.025, major_sections=48)
    handle = _moved(handle, rot(np.pi / 2, [1, 0, 0]), (-0.33, 0.0, 0.24))
    return _painted([body, spout, handle], [(0.75, 0.35, 0.2), (0.85, 0.75, 0.3), (0.3, 0.5, 0.8)])


def torus_through_sphere() -> trimesh.Trimesh:
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.28)
    ring = trimesh.creation.torus(major_radius=0.34, minor_radius=0.07, major_sections=64)
    ring = _moved(
        ring, trimesh.transformations.rotation_matrix(np.radians(70), [1, 0.3, 0]), (0.3, 0, 0)
    )
    return _painted([ball, ring], [(0.8, 0.3, 0.25), (0.3, 0.7, 0.4)])


def table() -> trimesh.Trimesh:
    top = trimesh.creation.box(extents=(0.9, 0.6, 0.05))
    top.apply_translation([0, 0, 0.6])
    legs = []
    for x in (-0.4, 0.4):
        for y in (-0.25, 0.25):
            leg = trimesh.creation.box(extents=(0.04, 0.04, 0.58))
            leg.apply_translation([x, y, 0.29])
            legs.append(leg)
    bar = trimesh.creation.box(extents=(0.8, 0.03, 0.03))
    bar.apply_translation([0, 0, 0.15])
    parts = [top, *legs, bar]
    colors = [(0.6, 0.4, 0.25)] + [(0.35, 0.25, 0.15)] * 4 + [(0.7, 0.7, 0.3)]
    return _painted(parts, colors)


def rough_blob() -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    v = np.asarray(m.vertices)
    rng = np.random.default_rng(5)
    # A sum of fixed random waves: dense bumps of a few per cent of the radius.
    k = rng.normal(size=(24, 3)) * 9.0
    phase = rng.random(24) * 2 * np.pi
    bumps = np.sin(v @ k.T + phase).sum(axis=1) / np.sqrt(24)
    m.vertices = v * (0.4 * (1.0 + 0.035 * bumps))[:, None]
    return _painted([m], [(0.55, 0.6, 0.45)])


def ledge_box() -> trimesh.Trimesh:
    tall = trimesh.creation.box(extents=(0.4, 0.6, 0.8))
    tall.apply_translation([-0.2, 0, 0.4])
    low = trimesh.creation.box(extents=(0.4, 0.6, 0.3))
    low.apply_translation([0.2, 0, 0.15])
    return _painted([tall, low], [(0.6, 0.6, 0.65), (0.8, 0.5, 0.2)])


def ring_on_post() -> trimesh.Trimesh:
    base = trimesh.creation.cylinder(radius=0.35, height=0.06, sections=64)
    base.apply_translation([0, 0, 0.03])
    post = trimesh.creation.cylinder(radius=0.08, height=0.7, sections=48)
    post.apply_translation([0, 0, 0.41])
    ring = trimesh.creation.annulus(r_min=0.2, r_max=0.3, height=0.08, sections=64)
    ring.apply_translation([0, 0, 0.45])
    # Three spokes hold the ring (a floating ring would do as well; these make it an object).
    spokes = []
    for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3):
        s = trimesh.creation.box(extents=(0.14, 0.02, 0.02))
        s.apply_translation([0.14, 0, 0])
        s.apply_transform(trimesh.transformations.rotation_matrix(a, [0, 0, 1]))
        s.apply_translation([0, 0, 0.45])
        spokes.append(s)
    return _painted(
        [base, post, ring, *spokes],
        [(0.4, 0.4, 0.45), (0.8, 0.35, 0.2), (0.25, 0.5, 0.85)] + [(0.6, 0.6, 0.6)] * 3,
    )


def thin_cup() -> trimesh.Trimesh:
    """A cup whose wall is a hundredth thick (about five texels of a 256² face) on a disc:
    a thin rim, seen from above, and a wall seen edge on from beside."""
    wall = trimesh.creation.annulus(r_min=0.27, r_max=0.28, height=0.4, sections=96)
    wall.apply_translation([0, 0, 0.2])
    base = trimesh.creation.cylinder(radius=0.28, height=0.02, sections=96)
    base.apply_translation([0, 0, 0.01])
    return _painted([wall, base], [(0.8, 0.5, 0.2), (0.3, 0.4, 0.7)])


def rod_on_post() -> trimesh.Trimesh:
    post = trimesh.creation.box(extents=(0.12, 0.12, 0.8))
    post.apply_translation([0, 0, 0.4])
    rod = trimesh.creation.cylinder(radius=0.06, height=0.8, sections=64)
    rod.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    rod.apply_translation([0, 0, 0.5])
    return _painted([post, rod], [(0.8, 0.5, 0.2), (0.25, 0.5, 0.85)])


# The shapes `relief bench sphere` measures, by name.
SHAPES: dict[str, Callable[[], trimesh.Trimesh]] = {
    "teapot": teapot,
    "torus-through-sphere": torus_through_sphere,
    "table": table,
    "rough-blob": rough_blob,
}
