"""A model file opened as a scene (``relief view MODEL``, ``relief render MODEL``): baked
into a cache keyed by the model's content and the bake's options, then shown on a floor
from a camera that frames it. The second open of the same model bakes nothing.

The cache lives in the user's cache folder ($XDG_CACHE_HOME, else ~/.cache), under
relief-viewer/bakes/KEY; each entry holds the bake (object.toml and its images), a floor
and the scene file (MODEL.scene.toml). A bake is written to a temporary folder first and
moved into place whole, so an interrupted bake leaves no entry.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from relief_core.bake import BakeOptions, bake_with
from relief_core.models import MODEL_SUFFIXES, default_up, model_files
from relief_core.scene import CameraSpec

# Part of every key: a change to what a bake writes makes earlier entries stale.
# 3: object.toml records where the normals came from; 4: the colours; 5: an inside-out
# model's layers as its outward twin's (models._outward).
BAKE_VERSION = "5"
FLOOR_CELLS = 8
CAMERA_DIRECTION = np.array([0.55, -1.0, 0.45])  # from the front right, a little above
CAMERA_FOV = 40.0


def is_model(path: Path) -> bool:
    """A model file rather than a scene file (which is TOML)."""
    return path.suffix.lower() in MODEL_SUFFIXES


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "relief-viewer" / "bakes"


def bake_key(model: Path, options: BakeOptions) -> str:
    """A digest of the model's files (the model, its materials, images, buffers) and the
    bake's options."""
    h = hashlib.sha256(f"relief-bake {BAKE_VERSION} {options!r}\n".encode())
    for f in model_files(model):
        h.update(f.name.encode() + b"\0")
        with f.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()[:24]


def _entry(model: Path, options: BakeOptions, use_cache: bool) -> Path:
    if use_cache:
        return cache_root() / bake_key(model, options)
    return Path(tempfile.mkdtemp(prefix="relief-model-")) / "bake"


def cached_scene(model: Path, options: BakeOptions | None = None) -> Path | None:
    """The scene file of ``model`` if the cache holds its bake (nothing baked), else None."""
    options = options or BakeOptions(up=default_up(model))
    entry = cache_root() / bake_key(model, options)
    return _write_scene(entry, model) if (entry / "object.toml").is_file() else None


def model_scene(
    model: Path,
    options: BakeOptions | None = None,
    use_cache: bool = True,
    progress: Callable[[int, int, str], None] | None = None,
    ctx=None,
) -> Path:
    """The scene file that shows ``model`` baked, on a floor, from a camera that frames
    it; baked only when the cache has no entry for it (``use_cache`` False: always, into
    a fresh temporary folder)."""
    options = options or BakeOptions(up=default_up(model))
    entry = _entry(model, options, use_cache)
    if not use_cache:
        atexit.register(shutil.rmtree, entry.parent, True)  # a bake for this run alone
    if not (entry / "object.toml").is_file():
        entry.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=".partial-", dir=entry.parent))
        try:
            bake_with(model, work, options, ctx, progress)
            _floor(work, bake_box_of(work))
            if entry.exists():  # another process finished first: theirs is as good
                shutil.rmtree(work)
            else:
                os.replace(work, entry)
        except BaseException:
            shutil.rmtree(work, ignore_errors=True)
            raise
    return _write_scene(entry, model)


def bake_box_of(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """The baked box (center, size) that object.toml records."""
    obj = tomllib.loads((folder / "object.toml").read_text(encoding="utf-8"))["object"][0]
    return np.asarray(obj["center"], float), np.asarray(obj["size"], float)


def _floor(folder: Path, box: tuple[np.ndarray, np.ndarray]) -> None:
    """A checkered square under the model, three times its footprint, just below it."""
    import trimesh  # (where it is used: see models.py)

    center, size = box
    side = 3.0 * max(float(size[0]), float(size[1]), float(size[2]) * 0.5)
    z = center[2] - size[2] / 2 - 1e-4 * float(np.max(size))
    cells = np.linspace(-side / 2, side / 2, FLOOR_CELLS + 1)
    verts, faces, colors = [], [], []
    for i in range(FLOOR_CELLS):
        for j in range(FLOOR_CELLS):
            x0, x1, y0, y1 = cells[i], cells[i + 1], cells[j], cells[j + 1]
            k = len(verts)
            verts += [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]
            faces += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
            grey = 150 if (i + j) % 2 else 110
            colors += [[grey, grey, grey, 255]] * 4
    verts_a = np.asarray(verts) + np.array([center[0], center[1], 0.0])
    floor = trimesh.Trimesh(
        verts_a, faces, vertex_colors=np.asarray(colors, np.uint8), process=False
    )
    floor.export(folder / "floor.ply")


def framing_camera(center: np.ndarray, size: np.ndarray) -> CameraSpec:
    """From the front right, a little above, far enough that the box's sphere fits."""
    radius = float(np.linalg.norm(size)) / 2
    direction = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION)
    distance = radius / math.sin(math.radians(CAMERA_FOV) / 2) * 1.1
    return CameraSpec(
        eye=center + direction * distance, target=center, up=np.array([0, 0, 1.0]), fov=CAMERA_FOV
    )


def _write_scene(entry: Path, model: Path) -> Path:
    """MODEL.scene.toml in the entry, naming the model where it is now (the key is its content,
    not its place)."""

    center, size = bake_box_of(entry)
    meta = tomllib.loads((entry / "object.toml").read_text(encoding="utf-8"))["object"][0]
    camera = framing_camera(center, size)

    def vec(v: np.ndarray) -> str:
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    mesh = Path(os.path.abspath(model)).as_posix()
    text = (
        f"# {model.name}, baked by relief (the cache's entry for its content and options).\n"
        "[camera]\n"
        f"eye = {vec(camera.eye)}\ntarget = {vec(camera.target)}\nup = {vec(camera.up)}\n"
        f"fov = {camera.fov}\n\n"
        '[[mesh]]\nfile = "floor.ply"\nname = "floor"\n\n'
        "[[object]]\n"
        f"name = {_toml_string(model.stem)}\n"
        'textures = "."\n'
        f"center = {vec(center)}\nsize = {vec(size)}\n"
        f"mesh = {_toml_string(mesh)}\n"
        f'mesh_up = "{meta.get("mesh_up", "z")}"\n'
    )
    # Named after the model (the viewer's panel shows the scene file's name); never
    # object.toml, the bake's own.
    target = entry / f"{model.stem}.scene.toml"
    tmp = entry / f".{target.name}.{os.getpid()}.tmp"
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, target)
    return target


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
