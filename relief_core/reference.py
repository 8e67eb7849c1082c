"""Ground truth the tests and benchmarks measure against, independent of the pre-warp.

- ``raycast``: per-pixel ray casting of docs/design.md's surface (bilinear height field,
  clamped in the half-texel border, no side walls), in float64.
- ``zbuffer_splat``: a brute-force forward splat of a densely supersampled height field
  into the canvas with a z-buffer — visibility without any occlusion-compatible order.
- ``render_plain_quad``: plain texture mapping of a relief's quad on the GPU.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from relief_core.camera import Camera, perspective
from relief_core.prewarp import FaceWarp
from relief_core.render.programs import program
from relief_core.render.textures import filtered
from relief_core.scene import Relief


def bilinear_depth(
    depth: np.ndarray, s: np.ndarray, t: np.ndarray, mask: np.ndarray | None = None
) -> np.ndarray:
    """The surface depth at (s, t) (docs/design.md): bilinear between texel centres,
    clamped at the edges.

    With a mask (an object face), only texels holding surface take part (weights
    renormalised), and where the nearest texel holds none the result is NaN: no surface."""
    x, y, taps = _bilinear_taps(depth.shape, s, t)
    d = depth.astype(np.float64)
    if mask is None:
        return sum(d[yy, xx] * wt for yy, xx, wt in taps)
    acc = np.zeros_like(x)
    wsum = np.zeros_like(x)
    for yy, xx, wt in taps:
        m = mask[yy, xx]
        acc += np.where(m, d[yy, xx] * wt, 0.0)
        wsum += np.where(m, wt, 0.0)
    near = mask[np.round(y).astype(np.int64), np.round(x).astype(np.int64)]
    return np.where(near & (wsum > 0), acc / np.maximum(wsum, 1e-30), np.nan)


def _bilinear_taps(shape: tuple[int, ...], s: np.ndarray, t: np.ndarray):
    """Texel-unit position (x, y) of (s, t), clamped to the texel centres, and the four
    (row, column, weight) taps of the bilinear interpolation there."""
    h, w = shape[:2]
    x = np.clip(s * w - 0.5, 0.0, w - 1.0)
    y = np.clip((1.0 - t) * h - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), w - 1)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 1)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    return (
        x,
        y,
        (
            (y0, x0, (1 - fx) * (1 - fy)),
            (y0, x1, fx * (1 - fy)),
            (y1, x0, (1 - fx) * fy),
            (y1, x1, fx * fy),
        ),
    )


@dataclass
class RaycastResult:
    hit: np.ndarray  # H×W bool
    eye_depth: np.ndarray  # H×W float64, +inf where no hit
    st: np.ndarray  # H×W×2 float64: (s, t) of the hit, nan where none


def raycast(
    relief: Relief, camera: Camera, steps: int = 384, refine: int = 40, chunk: int = 8192
) -> RaycastResult:
    """Cast every pixel's ray into the relief's slab and find the first surface crossing.

    In the relief's (s, t, d) coordinates the ray is a straight line; it is clipped to the
    unit box, sampled at ``steps`` points, and the first sign change of d_ray − h(s, t)
    (either way: the surface has two sides) is refined by bisection.
    """
    dirs, eye = camera.pixel_rays()
    h_img, w_img = dirs.shape[:2]
    basis = np.column_stack([relief.u_axis, relief.v_axis, relief.depth_axis])
    inv = np.linalg.inv(basis)
    e = inv @ (eye - relief.origin)
    dd = dirs.reshape(-1, 3) @ inv.T
    fwd = camera.forward()
    out_depth = np.full(h_img * w_img, np.inf)
    out_st = np.full((h_img * w_img, 2), np.nan)
    for c0 in range(0, dd.shape[0], chunk):
        d = dd[c0 : c0 + chunk]
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (0.0 - e) / d
            t1 = (1.0 - e) / d
        lo = np.where(np.isnan(t0), -np.inf, np.minimum(t0, t1))
        hi = np.where(np.isnan(t0), np.inf, np.maximum(t0, t1))
        # A ray parallel to a slab and outside it never enters.
        outside = (d == 0) & ((e < 0) | (e > 1))
        enter = np.maximum(np.max(lo, axis=1), 0.0)
        leave = np.min(hi, axis=1)
        valid = (enter < leave) & ~outside.any(axis=1)
        lam = enter[:, None] + (leave - enter)[:, None] * np.linspace(0.0, 1.0, steps)[None, :]
        p = e[None, None, :] + lam[:, :, None] * d[:, None, :]
        f = p[:, :, 2] - bilinear_depth(relief.depth, p[:, :, 0], p[:, :, 1])
        sign = np.sign(f)
        change = sign[:, 1:] != sign[:, :1]
        has = valid & change.any(axis=1)
        k = np.argmax(change, axis=1)
        rows = np.nonzero(has)[0]
        a = lam[rows, k[rows]]
        b = lam[rows, k[rows] + 1]
        fa = f[rows, k[rows]]
        for _ in range(refine):
            m = 0.5 * (a + b)
            pm = e[None, :] + m[:, None] * d[rows]
            fm = pm[:, 2] - bilinear_depth(relief.depth, pm[:, 0], pm[:, 1])
            same = np.sign(fm) == np.sign(fa)
            a = np.where(same, m, a)
            fa = np.where(same, fm, fa)
            b = np.where(same, b, m)
        lam_hit = 0.5 * (a + b)
        pw = eye + lam_hit[:, None] * dirs.reshape(-1, 3)[c0 + rows]
        out_depth[c0 + rows] = (pw - eye) @ fwd
        ph = e[None, :] + lam_hit[:, None] * d[rows]
        out_st[c0 + rows] = ph[:, :2]
    depth = out_depth.reshape(h_img, w_img)
    return RaycastResult(
        hit=np.isfinite(depth), eye_depth=depth, st=out_st.reshape(h_img, w_img, 2)
    )


def canvas_position(
    fw: FaceWarp, size: tuple[int, int], x: np.ndarray, y: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Where the surface point at source texel position (x, y) (texel centres at integers)
    and depth d lands on the canvas, in canvas texels: equations 1–2 in displacement form,
    float64. ``size``: the relief's (width, height) in texels."""
    w, h = size
    k3 = fw.k3
    dr = fw.coeffs.ratio(d)
    ax = w * fw.coeffs.k1 - k3 * (x + 0.5)
    ay = h * (k3 - fw.coeffs.k2) - k3 * (y + 0.5)
    cv = fw.canvas
    return (x + ax * dr - cv.ox) / cv.pitch, (y + ay * dr - cv.oy) / cv.pitch


def zbuffer_splat(
    relief: Relief, fw: FaceWarp, supersample: int = 8, footprint: float = 0.2, nearest: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Forward-splat a supersampled height field into the canvas, nearest-to-eye wins.

    Returns (covered Hc×Wc bool, source position Hc×Wc×2 in texel units (x, y)).
    Only subsamples landing within ``footprint`` canvas texels of a texel's centre count,
    so each texel gets (nearly) the surface point seen at its centre. Along one eye ray
    the point nearer the eye has the smaller d, so a z-buffer on d decides visibility with
    no occlusion-compatible order at all. Texels no subsample reached are not covered.
    ``nearest=False`` keeps the farthest instead: where the two differ, something is hidden.
    """
    w, h = relief.size
    n = supersample
    xs = -0.5 + (np.arange(w * n) + 0.5) / n
    ys = -0.5 + (np.arange(h * n) + 0.5) / n
    x, y = np.meshgrid(xs, ys)
    s, t = (x + 0.5) / w, 1.0 - (y + 0.5) / h
    d = bilinear_depth(relief.depth, s, t, relief.mask)
    present = np.isfinite(d)  # no surface where the mask says so
    d = np.where(present, d, 0.0)
    cv = fw.canvas
    fx, fy = canvas_position(fw, (w, h), x, y, d)
    col = np.floor(fx + 0.5).astype(np.int64)
    row = np.floor(fy + 0.5).astype(np.int64)
    near = np.maximum(np.abs(fx - col), np.abs(fy - row)) <= footprint
    inside = near & (col >= 0) & (col < cv.width) & (row >= 0) & (row < cv.height)
    inside &= present
    pix = (row * cv.width + col)[inside]
    order = np.lexsort((d[inside] if nearest else -d[inside], pix))
    pix_sorted = pix[order]
    first = np.ones(pix_sorted.size, bool)
    first[1:] = pix_sorted[1:] != pix_sorted[:-1]
    win = order[first]
    covered = np.zeros(cv.width * cv.height, bool)
    src = np.full((cv.width * cv.height, 2), np.nan)
    covered[pix[win]] = True
    src[pix[win], 0] = x[inside][win]
    src[pix[win], 1] = y[inside][win]
    return covered.reshape(cv.height, cv.width), src.reshape(cv.height, cv.width, 2)


def render_plain_quad(
    ctx: moderngl.Context,
    relief: Relief,
    camera: Camera,
    near: float,
    far: float,
    mipmaps: bool = False,
    anisotropy: float = 1.0,
) -> None:
    """Draw the relief's quad with plain texture mapping into the bound framebuffer:
    bilinear on the full map, or (``mipmaps``) filtered as the renderer's maps are, with
    the hardware's own derivatives of the quad's texture coordinates."""
    prog = program(ctx, "plain_quad.vert.glsl", "plain_quad.frag.glsl")
    rot = camera.view()[:3, :3]
    o = rot @ (relief.origin - camera.eye)
    u, v = rot @ relief.u_axis, rot @ relief.v_axis
    verts = []
    for s, t in ((0, 0), (1, 0), (0, 1), (1, 1)):
        verts.append([*(o + s * u + t * v), s, 1.0 - t])
    vbo = ctx.buffer(np.array(verts, "f4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 2f", "in_pos_eye", "in_uv")])
    h, w = relief.depth.shape
    rgba = np.ones((h, w, 4), np.float32)
    rgba[:, :, :3] = relief.color
    tex = ctx.texture((w, h), 4, np.round(rgba * 255).astype(np.uint8), dtype="f1")
    tex.repeat_x = tex.repeat_y = False
    if mipmaps:
        tex.build_mipmaps()
    filtered(tex, mipmaps, anisotropy).use(0)
    prog["u_color"].value = 0
    prog["u_proj"].write(perspective(camera.fov, camera.aspect, near, far).T.astype("f4").tobytes())
    ctx.disable(moderngl.DEPTH_TEST)
    vao.render(moderngl.TRIANGLE_STRIP)
    for o_ in (vao, vbo, tex, prog):
        o_.release()
