"""The per-pixel peers (relief mapping, parallax occlusion mapping) against the float64 ray
caster and the polygon ground truth, in the same renderer as the pre-warp."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import (
    BLACK,
    LIGHT,
    SHADED_MODES,
    bumpy_depth,
    cam,
    interior,
    make_relief,
    psnr,
    render_lit,
    smooth_relief,
)

from relief_core.reference import raycast

PEERS = ["relief-mapping", "pom"]


@pytest.mark.parametrize("method", PEERS)
def test_peer_depth_and_coverage_match_the_ray_caster(gl_ctx, method) -> None:
    """A low oblique view of a deep bumpy relief whose edges sink: no side walls, the
    surface seen beyond the quad's edge, and the hit depth of a fine march."""
    relief = make_relief(bumpy_depth(64, 64), d=(0.0, 0.0, -0.3))
    camera = cam((0.4, -2.6, 0.9), target=(0.0, 0.1, -0.15), w=200, h=150)
    frame = render_lit(
        gl_ctx,
        [relief],
        camera,
        LIGHT,
        mode="color",
        method=method,
        march_steps=96,
        binary_steps=8,
    )
    truth = raycast(relief, camera)
    got = np.isfinite(frame.eye_depth)
    want = np.isfinite(truth.eye_depth)
    away = interior(got, 2) | interior(~got, 2)
    assert np.mean((got == want)[away]) >= 0.99
    both = got & want
    rel = np.abs(frame.eye_depth[both] - truth.eye_depth[both]) / np.linalg.norm(relief.depth_axis)
    assert np.median(rel) < 0.005


def test_more_steps_converge_on_the_truth(gl_ctx) -> None:
    relief = make_relief(bumpy_depth(64, 64), d=(0.0, 0.0, -0.3))
    camera = cam((0.4, -2.6, 0.9), target=(0.0, 0.1, -0.15), w=160, h=120)
    truth = raycast(relief, camera)
    errors = []
    for steps, refine in ((6, 0), (24, 2), (96, 8)):
        f = render_lit(
            gl_ctx,
            [relief],
            camera,
            LIGHT,
            mode="color",
            method="relief-mapping",
            march_steps=steps,
            binary_steps=refine,
        )
        both = np.isfinite(f.eye_depth) & np.isfinite(truth.eye_depth)
        errors.append(float(np.mean(np.abs(f.eye_depth[both] - truth.eye_depth[both]))))
    assert errors[0] > errors[1] > errors[2], errors


@pytest.mark.parametrize("mode", SHADED_MODES)
@pytest.mark.parametrize("method", PEERS)
def test_peers_shade_every_mode_like_the_ground_truth(gl_ctx, method, mode) -> None:
    relief = smooth_relief()
    camera = cam((0.6, -2.2, 1.6), target=(0.0, 0.0, -0.1), w=200, h=160)
    peer = render_lit(gl_ctx, [relief], camera, LIGHT, mode=mode, method=method)
    mesh = render_lit(gl_ctx, [relief], camera, LIGHT, mode=mode, method="mesh")
    both = np.isfinite(peer.eye_depth) & np.isfinite(mesh.eye_depth)
    assert both.sum() > 10000
    assert psnr(peer.color[both], mesh.color[both]) >= 30.0


@pytest.mark.parametrize("method", PEERS)
def test_peer_draws_nothing_from_behind(gl_ctx, method) -> None:
    relief = make_relief(bumpy_depth(16, 16))
    frame = render_lit(gl_ctx, [relief], cam((0.2, 0.3, -2.0)), LIGHT, method=method)
    assert not np.isfinite(frame.eye_depth).any()
    assert (frame.color == np.round(BLACK * 255)).all()
