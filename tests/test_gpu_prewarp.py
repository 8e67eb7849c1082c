"""offset-gpu: the compute-shader pre-warp against the CPU kernel, on the hard-case views."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import (
    LIGHT,
    bumpy_depth,
    cam,
    hemisphere_face,
    make_relief,
    psnr,
    render_checked,
)

from relief_core.cpu_prewarp import offset_prewarper
from relief_core.padded_samples import offset_samples
from relief_core.prewarp import face_warp
from relief_core.render import gpu_prewarp
from relief_core.render.gpu_prewarp import GpuPrewarp
from relief_core.render.textures import StreamTexture
from relief_core.warp_plan import plan_warp


def _gpu_map(ctx, relief, fw, thr, order, rescue=False):
    samples = offset_samples(relief.depth, relief.mask)
    buf = ctx.buffer(samples.tobytes())
    target = StreamTexture(ctx, 4)
    g = GpuPrewarp(ctx)
    plan = plan_warp(fw, order)  # (the CPU side makes the same one)
    transposed = g.run(buf, samples.shape[:2], fw, plan, thr, target, rescue=rescue)
    assert target.texture is not None
    cw, ch = target.texture.size
    w, h = target.size
    out = np.frombuffer(target.texture.read(), np.float32).reshape(ch, cw, 4)[:h, :w].copy()
    for o in (g, buf, target):
        o.release()
    return out, transposed


def _hard_views():
    """(name, relief, eye, threshold): the hard cases' views that the renderer draws."""
    bumpy = make_relief(bumpy_depth(40, 36), d=(0.0, 0.0, -0.3))
    w, h = bumpy.size

    def over(x: float, y: float, height: float) -> np.ndarray:
        s, t = (x + 0.5) / w, 1.0 - (y + 0.5) / h
        return bumpy.origin + s * bumpy.u_axis + t * bumpy.v_axis + np.array([0.0, 0.0, height])

    spike = np.full((33, 33), 0.9)
    spike[16, 16] = 0.0
    masked = make_relief(bumpy_depth(40, 36), d=(0.0, 0.0, -0.3), thr=0.05)
    masked.mask = np.zeros((36, 40), bool)
    masked.mask[5:30, 8:33] = True
    views = [
        ("oblique", bumpy, np.array([0.4, -2.2, 1.6]), np.inf),
        ("side", bumpy, np.array([2.5, 0.5, 0.5]), np.inf),
        ("epipole on a texel centre", bumpy, over(11.0, 7.0, 1.4), np.inf),
        ("epipole on a row", bumpy, over(-9.0, 7.0, 1.4), np.inf),
        ("epipole on a column", bumpy, over(11.0, 50.0, 1.4), np.inf),
        ("epipole at a corner", bumpy, over(-0.5, -0.5, 1.4), np.inf),
        ("1e-6 above the plane", bumpy, np.array([3.0, 0.2, 1e-6]), np.inf),
        (
            "single spike",
            make_relief(spike, d=(0.0, 0.0, -0.4)),
            np.array([0.5, -1.9, 1.2]),
            np.inf,
        ),
        ("1x9", make_relief(np.full((1, 9), 0.4)), np.array([0.3, -1.8, 1.7]), np.inf),
        ("masked, threshold", masked, np.array([-1.6, 1.4, 0.6]), 0.05),
    ]
    for angle in (89.0, 89.9):
        a = math.radians(angle)
        views.append(
            (
                f"grazing {angle}°",
                bumpy,
                np.array([0.0, -3.0 * math.sin(a), 3.0 * math.cos(a)]),
                np.inf,
            )
        )
    return views


@pytest.mark.parametrize("order", ["rows", "columns"])
@pytest.mark.parametrize("view", _hard_views(), ids=lambda v: v[0])
def test_gpu_offset_map_is_the_cpu_one(gl_ctx, view, order) -> None:
    _, relief, eye, thr = view
    fw = face_warp(relief, eye)
    assert fw is not None
    gpu, transposed = _gpu_map(gl_ctx, relief, fw, thr, order)
    # (The two passes alone; the rescue of what pass 1 loses has a test of its own.)
    cpu = offset_prewarper(relief.depth, relief.mask).run(fw, thr, order=order, rescue=False)
    assert transposed == cpu.transposed
    ref = cpu.planes[0]
    assert gpu.shape == ref.shape
    cg, cc = gpu[:, :, 3] > 0.5, ref[:, :, 3] > 0.5
    assert np.mean(cg == cc) >= 0.999
    both = cg & cc
    w, h = relief.size
    if both.any():
        assert np.abs(gpu[:, :, 0] - ref[:, :, 0])[both].max() * w <= 1e-3
        assert np.abs(gpu[:, :, 1] - ref[:, :, 1])[both].max() * h <= 1e-3
        assert np.abs(gpu[:, :, 2] - ref[:, :, 2])[both].max() <= 1e-4
    assert np.isfinite(gpu).all()


@pytest.mark.parametrize("refine", [0, 4])
def test_offset_gpu_renders_what_offset_renders(gl_ctx, refine: int, monkeypatch) -> None:
    """The same picture from the GPU's offset map as from the CPU's, with nothing uploaded.
    Refined, each pixel's search starts from its map's guess, which differs by a thousandth
    of a texel: the settled hits agree to the settling's own precision (measured: at most
    0.25 % of the relief's depth, the median exact)."""
    relief = make_relief(bumpy_depth(48, 48), d=(0.0, 0.0, -0.3))
    camera = cam((0.4, -2.2, 1.3), w=160, h=120)
    uploads = []
    write = StreamTexture.write

    def counted(self, data, storage="f32"):
        uploads.append(data.shape)
        return write(self, data, storage)

    monkeypatch.setattr(StreamTexture, "write", counted)
    for mode in ("color", "normal"):
        kw = {"mode": mode, "offset_refine": refine}
        uploads.clear()
        a = render_checked(gl_ctx, [relief], camera, method="offset", **kw)
        assert uploads  # (the CPU's offset map goes up)
        uploads.clear()
        b = render_checked(gl_ctx, [relief], camera, method="offset-gpu", **kw)
        assert not uploads  # (the GPU's is written in place: a timed check of it was flaky)
        assert psnr(a.color, b.color) >= 60.0
        both = np.isfinite(a.eye_depth) & np.isfinite(b.eye_depth)
        assert np.mean(np.isfinite(a.eye_depth) == np.isfinite(b.eye_depth)) >= 0.999
        diff = np.abs(a.eye_depth[both] - b.eye_depth[both])
        if refine == 0:
            assert diff.max() < 1e-4
        else:
            assert np.median(diff) < 1e-5 and diff.max() < 0.005 * 0.3, diff.max()


def test_without_compute_shaders_it_falls_back_with_one_line(gl_ctx, monkeypatch, capsys) -> None:
    import relief_core.render.methods.offset_gpu as offset_gpu

    monkeypatch.setattr(offset_gpu, "compute_supported", lambda ctx: False)
    assert gpu_prewarp.compute_supported(gl_ctx)  # (this context has them)
    relief = make_relief(bumpy_depth(24, 24))
    frame = render_checked(gl_ctx, [relief], cam((0.4, -2.2, 1.6), w=96, h=72), method="offset-gpu")
    assert np.isfinite(frame.eye_depth).any()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "OpenGL 4.3" in err[0] and "CPU" in err[0]
    assert LIGHT is not None


@pytest.mark.parametrize("order", ["rows", "columns"])
@pytest.mark.parametrize("eye", [(1.3, 1.3, 1.3), (0.0, -1.6, 1.6), (1.2, 0.3, 0.9)])
def test_gpu_rescue_is_the_cpu_one(gl_ctx, eye, order) -> None:
    """An object-like face (a ball's, joined by slope) seen obliquely, where pass 1 loses
    samples: the GPU lists and draws back the same ones as the CPU — the same texels
    covered, and each holding the same sample (d exact; u, v within 1e-3 texel) but for
    ties between lost samples of equal depth, which either device may break its own way."""
    relief = hemisphere_face()
    fw = face_warp(relief, np.array(eye, float))
    assert fw is not None
    thr = relief.join_threshold
    pw = offset_prewarper(relief.depth, relief.mask)
    plain = pw.run(fw, thr, order=order, rescue=False).planes[0].copy()
    cpu = pw.run(fw, thr, order=order, rescue=True).planes[0]
    gpu, _ = _gpu_map(gl_ctx, relief, fw, thr, order, rescue=True)
    gpu_plain, _ = _gpu_map(gl_ctx, relief, fw, thr, order, rescue=False)
    cg, cc = gpu[:, :, 3] > 0.5, cpu[:, :, 3] > 0.5
    assert np.mean(cg == cc) >= 0.9995
    assert np.array_equal(gpu_plain[:, :, 3] > 0.5, plain[:, :, 3] > 0.5)
    both = cg & cc
    w, h = relief.size
    assert np.abs(gpu[:, :, 2] - cpu[:, :, 2])[both].max() <= 1e-4
    same = (np.abs(gpu[:, :, 0] - cpu[:, :, 0]) * w <= 1e-3) & (
        np.abs(gpu[:, :, 1] - cpu[:, :, 1]) * h <= 1e-3
    )
    assert np.mean(same[both]) >= 0.999
    if (eye, order) != ((0.0, -1.6, 1.6), "columns"):  # (from there columns first loses none)
        assert (cc & ~(plain[:, :, 3] > 0.5)).sum() >= 20  # the case exercises the rescue
