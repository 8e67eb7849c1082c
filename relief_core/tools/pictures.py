"""The README's pictures, made from the bundled scenes (``relief screenshots --pictures``),
so that each can be remade when the code changes what it shows. The viewer's own pictures
(the window, the method view) need a display and are taken with ``relief view --frames N
--screenshot FILE``."""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from relief_core.bake import bake
from relief_core.camera import default_light, make_camera
from relief_core.imageio import read_image, write_image
from relief_core.metrics import compare, heatmap
from relief_core.model_scene import bake_box_of, framing_camera
from relief_core.render import OffscreenTarget, Renderer, RenderSettings, create_context, registry
from relief_core.render import render_frame as frame_of
from relief_core.scene import CameraSpec, Scene
from relief_core.scene_file import load_scene
from relief_core.tools import paths
from relief_core.tools.screenshots import SCENES, view_camera
from relief_core.tools.textured import MODELS, vertex_colored_bake
from relief_core.tools.viewsphere import (
    Direction,
    contact_sheet,
    measure_sphere,
    sphere_camera,
    sphere_directions,
)

OUT = paths.SCREENSHOTS
FIGURE = paths.OBJECTS["figure"]


class _Frames:
    """Renders of one scene: colour (H×W×3 float) and eye depth."""

    def __init__(self, ctx, scene: Scene, size: tuple[int, int], background=None) -> None:
        self.scene = scene
        self.background = scene.background if background is None else background
        self.renderer = Renderer(ctx)
        self.renderer.set_scene(scene)
        self.target = OffscreenTarget(ctx, *size)
        self.size = size
        self.light = default_light(scene)

    def __call__(self, spec: CameraSpec, **settings):
        cam = make_camera(spec, *self.size)
        f = frame_of(
            self.renderer,
            self.target,
            cam,
            self.light,
            RenderSettings(**settings),
            self.background,
        )
        return f.color, f.eye_depth

    def release(self) -> None:
        self.target.release()
        self.renderer.release()


def _float(img: np.ndarray) -> np.ndarray:
    return img.astype(np.float32) / 255.0 if img.dtype == np.uint8 else img.astype(np.float32)


def _row(*images: np.ndarray) -> np.ndarray:
    return np.concatenate([_float(i) for i in images], axis=1)


def make_all(progress: Callable[[int, int, str], None] | None = None) -> list[Path]:
    """Write every picture into screenshots/; returns their paths."""
    ctx = create_context()
    written: list[Path] = []
    steps = (
        _hero,
        _heatmap,
        _shading_modes,
        _figure_joining,
        _figure_layers,
        _figure_sphere,
        _refinement,
        _textured_models,
        _close_ups,
        _inside_box,
    )
    try:
        for k, make in enumerate(steps):
            written += make(ctx)
            if progress is not None:
                progress(k + 1, len(steps), written[-1].name)
    finally:
        ctx.release()
    return written


def _save(name: str, image: np.ndarray) -> Path:
    path = OUT / name
    write_image(path, np.clip(image, 0.0, 1.0))
    return path


def _hero(ctx) -> list[Path]:
    """The bundled scene in the viewer's opening mode; the courtyard seen low."""
    out = []
    for scene_key, name, view, mode in (
        ("default", "default-normal-offset.png", "oblique", "normal"),
        ("courtyard", "courtyard-low-color-offset.png", "grazing", "color"),
    ):
        scene = load_scene(SCENES[scene_key])
        frames = _Frames(ctx, scene, (640, 480))
        color, _ = frames(view_camera(scene, view), mode=mode)
        frames.release()
        out.append(_save(name, _float(color)))
    return out


def _heatmap(ctx) -> list[Path]:
    """offset | mesh | their difference (metrics.heatmap), colour mode, close up."""
    scene = load_scene(SCENES["default"])
    frames = _Frames(ctx, scene, (480, 360))
    spec = view_camera(scene, "closeup")
    a, da = frames(spec, mode="color")
    b, db = frames(spec, mode="color", method="mesh")
    frames.release()
    return [_save("default-offset-mesh-heatmap.png", _row(a, b, heatmap(a, da, b, db)))]


def _shading_modes(ctx) -> list[Path]:
    """gouraud, normal, reflection; lightmap, the green highlights, reflection mixed."""
    scene = load_scene(SCENES["default"])
    frames = _Frames(ctx, scene, (400, 300))
    spec = view_camera(scene, "closeup")
    top = [frames(spec, mode=m)[0] for m in ("gouraud", "normal", "reflection")]
    lightmap = frames(spec, mode="lightmap")[0]
    mixed = frames(spec, mode="reflection", reflect_mix=0.35)[0]
    frames.release()
    highlights = load_scene(SCENES["highlights"])
    hf = _Frames(ctx, highlights, (400, 300))
    green = hf(view_camera(highlights, "oblique"), mode="lightmap")[0]
    hf.release()
    grid = np.concatenate([_row(*top), _row(lightmap, green, mixed)], axis=0)
    return [_save("shading-modes.png", grid)]


def _figure_joining(ctx) -> list[Path]:
    """The figure with every neighbour joined, joined up to slope 3, at the default slope
    12, and the mesh (gouraud)."""
    scene = load_scene(FIGURE)
    spec = _eye_level_spec(scene, 25.0, 300.0)
    images = []
    with tempfile.TemporaryDirectory() as tmp:
        steep = Path(tmp) / "steep.toml"
        text = FIGURE.read_text().replace(
            'textures = "."', f'textures = "{FIGURE.parent.as_posix()}"\njoin_slope = 3'
        )
        steep.write_text(
            text.replace('"../figure.ply"', f'"{(FIGURE.parent.parent / "figure.ply").as_posix()}"')
        )
        for s, settings in (
            (scene, {"join_threshold": float("inf")}),
            (load_scene(steep), {}),
            (scene, {}),
            (scene, {"method": "mesh"}),
        ):
            frames = _Frames(ctx, s, (240, 300))
            images.append(frames(spec, mode="gouraud", **settings)[0])
            frames.release()
    return [_save("figure-joining.png", _row(*images))]


def _eye_level_spec(scene: Scene, elevation: float, azimuth: float) -> CameraSpec:

    e, a = np.radians(elevation), np.radians(azimuth)
    v = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    cam = sphere_camera(scene, Direction(v, azimuth, elevation), (8, 8))
    return CameraSpec(cam.eye, cam.target, cam.up, cam.fov)


def _figure_layers(ctx) -> list[Path]:
    """The figure at eye level (5°) and from above (35°): one layer per face, all of the
    bundled bake's, the mesh, and the heat map of those against the mesh."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        one = Path(tmp) / "one.toml"
        text = FIGURE.read_text().replace(
            'textures = "."', f'textures = "{FIGURE.parent.as_posix()}"'
        )
        text = text.replace(
            '"../figure.ply"', f'"{(FIGURE.parent.parent / "figure.ply").as_posix()}"'
        )
        one.write_text(re.sub(r"(?m)^layers = \d+", "layers = 1", text))
        scenes = [load_scene(one), load_scene(FIGURE)]
        for elevation, azimuth in ((5.0, 30.0), (35.0, 250.0)):
            spec = _eye_level_spec(scenes[1], elevation, azimuth)
            images = []
            for scene in scenes:
                frames = _Frames(ctx, scene, (300, 300))
                images.append(frames(spec, mode="normal"))
                frames.release()
            frames = _Frames(ctx, scenes[1], (300, 300))
            mesh = frames(spec, mode="normal", method="mesh")
            a, da = frames(spec, mode="color")
            b, db = frames(spec, mode="color", method="mesh")
            frames.release()
            rows.append(_row(images[0][0], images[1][0], mesh[0], heatmap(a, da, b, db)))
    return [_save("figure-layers.png", np.concatenate(rows, axis=0))]


def _figure_sphere(ctx) -> list[Path]:
    """The heat maps of the figure against its mesh from the 50 directions of
    ``relief compare --sphere 50``, as its contact sheet."""
    scene = load_scene(FIGURE)
    r = Renderer(ctx)
    r.set_scene(scene)
    t = OffscreenTarget(ctx, 256, 256)
    light = default_light(scene)

    def frame(camera, method):
        f = frame_of(
            r, t, camera, light, RenderSettings(mode="color", method=method), scene.background
        )
        return f.color, f.eye_depth

    try:
        result = measure_sphere(scene, sphere_directions(50), (256, 256), frame, ["offset"])
    finally:
        t.release()
        r.release()
    return [_save("figure-sphere.png", contact_sheet(result["offset"], columns=10, tile=128))]


def _refinement(ctx) -> list[Path]:
    """The courtyard against its mesh (colour, 320²): the paper's method, refined by the
    default four steps, and relief mapping — heat maps, each titled with its PSNR."""

    scene = load_scene(SCENES["courtyard"])
    frames = _Frames(ctx, scene, (320, 320))
    spec = view_camera(scene, "oblique")
    truth = frames(spec, mode="color", method="mesh")
    tiles = []
    for title, settings in (
        ("offset, --refine 0 (the paper)", {"offset_refine": 0}),
        ("offset, --refine 4 (default)", {}),
        ("relief-mapping (32 + 6 steps)", {"method": "relief-mapping"}),
    ):
        color, depth = frames(spec, mode="color", **settings)
        psnr = compare(color, depth, *truth).psnr
        tile = np.full((340, 320, 3), 0.08, np.float32)
        tile[20:] = heatmap(color, depth, *truth)
        buf = oiio.ImageBuf(np.ascontiguousarray(tile))
        oiio.ImageBufAlgo.render_text(buf, 6, 15, f"{title}: {psnr:.1f} dB", 13, "", (1, 1, 1))
        tiles.append(np.asarray(buf.get_pixels(oiio.FLOAT), np.float32))
    frames.release()
    return [_save("courtyard-refinement.png", _row(*tiles))]


def _textured_models(ctx) -> list[Path]:
    """Three textured models made here (the checker body, the glTF crate and ball with a
    normal map, the alpha-masked leaf card): baked from one colour per vertex as before,
    baked per texel now, the mesh, and the bake's +y face (colour; normal map for the
    crate) — normal mode, 300², under a title row."""

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, face_map in (("checker-body", "color"), ("crate-and-ball", "normal"),
                               ("leaf-card", "color")):  # fmt: skip
            folder = Path(tmp) / name
            folder.mkdir()
            model = MODELS[name](folder)
            toml = bake(model, folder / "baked", 256, ctx=ctx)
            before = vertex_colored_bake(model, folder / "per-vertex", ctx)
            spec = framing_camera(*bake_box_of(toml.parent))
            spec = CameraSpec(spec.target + (spec.eye - spec.target) * 0.85, spec.target,
                              spec.up, spec.fov)  # fmt: skip
            images = []
            for scene_file, method in ((before, "offset"), (toml, "offset"), (toml, "mesh")):
                frames = _Frames(ctx, load_scene(scene_file), (300, 300), _GREY)
                images.append(frames(spec, mode="normal", method=method)[0])
                frames.release()
            face = read_image(toml.parent / f"py_{face_map}.png").pixels
            alpha = face[:, :, 3:] if face_map == "color" else np.ones_like(face[:, :, :1])
            tile = np.zeros((300, 300, 3), np.float32)
            tile[:] = _GREY
            tile[22:278, 22:278] = face[:, :, :3] * alpha + (1 - alpha) * _GREY
            rows.append(_row(*images, tile))
    titles = np.full((24, 1200, 3), 0.08, np.float32)
    buf = oiio.ImageBuf(titles)
    for k, title in enumerate(
        ("one colour per vertex (before)", "offset: per texel (now)", "mesh: the truth",
         "the bake's +y face")
    ):  # fmt: skip
        oiio.ImageBufAlgo.render_text(buf, 300 * k + 8, 17, title, 14, "", (1, 1, 1))
    head = np.asarray(buf.get_pixels(oiio.FLOAT), np.float32)
    return [_save("textured-models.png", np.concatenate([head, *rows], axis=0))]


_GREY = np.array([0.16, 0.17, 0.2], np.float32)


# The close-up sheet's parts: (object, where in its box as fractions of its size from the
# centre, the crop's side in pixels of the 400² view); its views: (elevation °, azimuth °,
# distance in box heights), at eye level (5° above the centre) and from below.
CLOSE_UP_PARTS = {
    "figure": (
        ("head", (0.0, 0.0, 0.40), 88),
        ("ring", (0.0, -0.25, -0.17), 72),
        ("base", (0.0, -0.3, -0.40), 72),
    ),
    "blob": (("silhouette", (0.5, 0.0, 0.1), 72),),
}
CLOSE_UP_VIEWS = ((5.0, 285.0, 2.2), (-25.0, 300.0, 2.2))
CLOSE_UP_ZOOM = 4


def close_up_sheet(ctx, size: int = 400) -> tuple[np.ndarray, list[tuple[str, str, float]]]:
    """Crops of the bundled objects' hard places — the figure's head, ring and base, the
    blob's silhouette — at eye level and from below, zoomed 4× (nearest): ``offset`` in the
    viewer's default ``normal`` mode beside the ``mesh`` truth, one pair a tile, a row a
    view. Also each crop's share of pixels whose colour is off the mesh's by over 0.1 in some
    channel, as (view, part, share)."""
    rows = []
    shares = []
    for elevation, azimuth, distance in CLOSE_UP_VIEWS:
        tiles = []
        for name, parts in CLOSE_UP_PARTS.items():
            scene = load_scene(paths.OBJECTS[name])
            box = scene.objects[0]
            spec = _close_up_spec(box.center, box.size, elevation, azimuth, distance)
            camera = make_camera(spec, size, size)
            frames = _Frames(ctx, scene, (size, size))
            pair = [
                frames(spec, mode="normal", method=m)[0]
                for m in (registry.default(), registry.truth())
            ]
            frames.release()
            for part, where, side in parts:
                point = np.asarray(box.center) + np.asarray(where) * np.asarray(box.size)
                x, y = _pixel_of(camera, point)
                crops = [_crop(_float(img), x, y, side) for img in pair]
                off = np.abs(crops[0] - crops[1]).max(axis=2) > 0.1
                shares.append((f"{elevation:g}°", f"{name} {part}", float(off.mean())))
                gap = np.full((side * CLOSE_UP_ZOOM, 2, 3), 0.5, np.float32)
                tiles.append(np.concatenate([_zoom(crops[0]), gap, _zoom(crops[1])], axis=1))
        rows.append(_padded_row(tiles))
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 6), (0, width - r.shape[1]), (0, 0)), constant_values=1.0) for r in rows]
    return np.concatenate(rows, axis=0), shares


def _close_up_spec(center, size, elevation: float, azimuth: float, distance: float) -> CameraSpec:
    e, a = np.radians(elevation), np.radians(azimuth)
    v = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    target = np.asarray(center, float)
    eye = target + v * distance * float(np.max(size))
    return CameraSpec(eye, target, np.array([0.0, 0.0, 1.0]), 35.0)


def _pixel_of(camera, point: np.ndarray) -> tuple[int, int]:
    """The pixel (column, row from the top) a world point projects to."""
    clip = camera.projection() @ camera.view() @ np.append(point, 1.0)
    ndc = clip[:3] / clip[3]
    x = (ndc[0] + 1.0) * 0.5 * camera.width - 0.5
    y = (1.0 - ndc[1]) * 0.5 * camera.height - 0.5
    return int(round(x)), int(round(y))


def _crop(image: np.ndarray, x: int, y: int, side: int) -> np.ndarray:
    """A side × side crop centred at (x, y), padded grey where it leaves the image."""
    half = side // 2
    padded = np.pad(image, ((side, side), (side, side), (0, 0)), constant_values=0.5)
    return padded[y - half + side : y - half + 2 * side, x - half + side : x - half + 2 * side]


def _zoom(image: np.ndarray) -> np.ndarray:
    return np.repeat(np.repeat(image, CLOSE_UP_ZOOM, axis=0), CLOSE_UP_ZOOM, axis=1)


def _padded_row(tiles: list[np.ndarray]) -> np.ndarray:
    height = max(t.shape[0] for t in tiles)
    gap = np.ones((height, 6, 3), np.float32)
    out = []
    for t in tiles:
        out += [np.pad(t, ((0, height - t.shape[0]), (0, 0), (0, 0)), constant_values=1.0), gap]
    return np.concatenate(out[:-1], axis=1)


def _close_ups(ctx) -> list[Path]:
    return [_save("close-ups.png", close_up_sheet(ctx)[0])]


# Eyes inside the bundled objects' boxes, outside their surfaces, and just outside one:
# (eye, target).
INSIDE_BOX_VIEWS = (
    ((1.0, 0.15, 0.55), (-0.6, 0.15, 0.55)),  # inside the blob's box, at its shoulder
    ((-0.28, -0.18, 0.85), (-0.6, 0.15, 0.5)),  # a top corner of the figure's box
    ((-0.27, -0.19, 0.36), (-0.6, 0.25, 0.3)),  # by the figure's ring
    ((-0.38, 0.521, 0.541), (-0.65, 0.11, 0.239)),  # 1 cm outside the figure's box
)


def _inside_box(ctx) -> list[Path]:
    """The eye inside or just outside an object's box: every face pre-warped, as before |
    the faces no plane holds drawn as their height fields' meshes (now) | the mesh, in
    `normal` mode, a row a view."""
    scene = load_scene(SCENES["default"])
    frames = _Frames(ctx, scene, (320, 240))
    rows = []
    for eye, target in INSIDE_BOX_VIEWS:
        spec = CameraSpec(np.array(eye), np.array(target), np.array([0.0, 0.0, 1.0]), 60.0)
        before = frames(spec, mode="normal", face_meshes=False)[0]
        now = frames(spec, mode="normal")[0]
        truth = frames(spec, mode="normal", method=registry.truth())[0]
        rows.append(_padded_row([_float(before), _float(now), _float(truth)]))
        rows.append(np.ones((6, rows[-1].shape[1], 3), np.float32))
    frames.release()
    return [_save("inside-box.png", np.concatenate(rows[:-1], axis=0))]
