"""The scene loader: formats, defaults, and each error naming the file, key and value."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import RELIEF

from relief_core.errors import InputError
from relief_core.imageio import read_image, write_image
from relief_core.scene import Contour
from relief_core.scene_file import load_scene

BASE = RELIEF.format(depth="{depth}", daxis="[0.0, 0.0, -0.2]", extra="")


def _write(
    tmp: Path,
    toml: str,
    depth_name: str = "d.png",
    depth=None,
    dtype="uint8",
    color=None,
) -> Path:
    write_image(tmp / "c.png", np.full((6, 10, 3), 0.5) if color is None else color)
    if depth_name:
        write_image(
            tmp / depth_name, np.full((6, 10), 0.4) if depth is None else depth, dtype=dtype
        )
    (tmp / "s.toml").write_text(toml, encoding="utf-8")
    return tmp / "s.toml"


@pytest.mark.parametrize(
    "name,dtype",
    [("d.png", "uint8"), ("d16.png", "uint16"), ("d.tif", "uint16"), ("d.exr", "float")],
)
def test_depth_formats_normalise_the_same(tmp_path: Path, name: str, dtype: str) -> None:
    ramp = np.tile(np.arange(10) / 9.0, (6, 1))
    scene = load_scene(_write(tmp_path, BASE.format(depth=name), name, ramp, dtype))
    d = scene.reliefs[0].depth
    step = {"uint8": 1 / 255, "uint16": 1 / 65535, "float": 1e-7}[dtype]
    assert np.abs(d - ramp).max() <= step / 2 + 1e-7
    assert scene.reliefs[0].depth_bits == (
        8 if dtype == "uint8" else 16 if dtype == "uint16" else 32
    )


def test_grey_colour_becomes_rgb_and_defaults_apply(tmp_path: Path) -> None:
    grey = np.linspace(0, 1, 60).reshape(6, 10)
    scene = load_scene(_write(tmp_path, BASE.format(depth="d.png"), color=grey))
    r = scene.reliefs[0]
    assert r.color.shape == (6, 10, 3) and np.allclose(r.color[:, :, 0], r.color[:, :, 2])
    assert scene.camera is None and scene.light is None  # framed and lit at render time
    assert r.join_threshold == np.inf and not r.color_is_linear


@pytest.mark.parametrize(
    "toml,words",
    [
        (
            "[[object]]\ntextures = 'x'\ncenter = [0, 0, 0]\nsize = [1, 1, 1]\n" + BASE,
            ["object[0].textures", "not a folder", "relief bake"],
        ),
        (
            "[[object]]\ntextures = '.'\ncenter = [0, 0, 0]\nsize = [1, 0, 1]\n" + BASE,
            ["object[0].size", "> 0"],
        ),
        ("[[object]]\ntextures = '.'\ncenter = [0, 0, 0]\n" + BASE, ["object[0].size", "missing"]),
        (
            "[[object]]\ntextures = '.'\ncentre = [0, 0, 0]\nsize = [1, 1, 1]\n" + BASE,
            ["object[0].centre", "center"],
        ),
        ("[[mesh]]\nfile = 'x.obj'\n" + BASE, ["x.obj", "no such mesh file"]),
        ("[[mesh]]\nfiles = 'x.obj'\n" + BASE, ["mesh[0].files", "file"]),
        ("[camera]\neye = [0, 0\n" + BASE, ["TOML syntax error", "line"]),
        ("[camera]\neye = 'high'\ntarget = [0, 0, 0]\n" + BASE, ["camera.eye", "3 numbers"]),
        ("[camera]\neye = [0, 0, 1]\ntarget = [0, 0, 0]\nfov = 190\n" + BASE, ["camera.fov"]),
        ("[camera]\neye = [0, 0, 1]\ntarget = [0, 0, 0]\n" + BASE, ["camera.up", "parallel"]),
        ("[light]\nambient = 2\n" + BASE, ["light.ambient", "[0, 1]"]),
        ("[light]\ndirection = [0, 0, 0]\n" + BASE, ["light.direction", "zero"]),
        ("[render]\nbackgound = [0, 0, 0]\n" + BASE, ["render.backgound", "background"]),
        ("[camra]\n" + BASE, ["camra", "camera"]),
        ("", ["nothing to draw"]),
        (
            BASE.replace("depth_axis = [0.0, 0.0, -0.2]", "depth_axis = [0.0, 0.0, true]"),
            ["relief[0].depth_axis", "number"],
        ),
        (BASE.replace('depth = "{depth}"\n', ""), ["relief[0].depth", "missing"]),
        (
            BASE.replace("v_axis = [0.0, 2.0, 0.0]", "v_axis = [4.0, 0.0, 0.0]"),
            ["relief[0].v_axis", "parallel"],
        ),
        (
            BASE.replace("u_axis = [2.0, 0.0, 0.0]", "u_axis = [0.0, 0.0, 0.0]"),
            ["relief[0].u_axis", "zero"],
        ),
        (BASE + "join_threshold = -1\n", ["join_threshold", ">= 0"]),
    ],
)
def test_errors_name_file_key_and_problem(tmp_path: Path, toml: str, words: list[str]) -> None:
    path = _write(tmp_path, toml.replace("{depth}", "d.png"))
    with pytest.raises(InputError) as e:
        load_scene(path)
    msg = str(e.value)
    assert "\n" not in msg and str(path.parent) in msg  # the scene file, or the file it names
    for w in words:
        assert w in msg, msg


def test_corrupt_and_truncated_images(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE.format(depth="d.png"))
    (tmp_path / "d.png").write_bytes(b"not a png at all")
    with pytest.raises(InputError, match=r"d\.png"):
        load_scene(path)
    write_image(tmp_path / "d.png", np.full((6, 10), 0.4))
    data = (tmp_path / "d.png").read_bytes()
    (tmp_path / "d.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"d\.png"):
        load_scene(path)


def test_bundled_assets_are_made_by_their_script() -> None:
    """The committed images are exactly what assets/make_assets.py makes (deterministic)."""
    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root / "assets"))
    import make_assets

    for name, (color, depth) in (
        ("bricks", make_assets.bricks()),
        ("cobbles", make_assets.cobbles()),
    ):
        c = read_image(root / "assets" / "courtyard" / f"{name}_color.png").pixels
        d = read_image(root / "assets" / "courtyard" / f"{name}_depth.png").pixels[:, :, 0]
        assert np.array_equal(np.round(c * 255), np.round(np.clip(color, 0, 1) * 255))
        assert np.array_equal(np.round(d * 65535), np.round(np.clip(depth, 0, 1) * 65535))
    scene = load_scene(root / "assets" / "courtyard" / "scene.toml")
    assert [r.name for r in scene.reliefs] == ["cobbles", "bricks"]
    scene = load_scene(root / "assets" / "default" / "scene.toml")
    assert [o.name for o in scene.objects] == ["figure", "blob"] and len(scene.meshes) == 1
    assert all(o.source_mesh is not None and o.source_mesh.is_file() for o in scene.objects)


@pytest.mark.parametrize("seed", range(6))
def test_contour_samples_border_the_surface(seed) -> None:
    """scene.Contour on random masks: every empty texel beside surface (across a side, or
    only at a corner) holds a contour sample unless it lies between two sides (a one-texel
    gap); each copies a surface texel among its eight neighbours and stands half a texel
    toward the surface it borders, never into another empty texel's place."""
    rng = np.random.default_rng(seed)
    mask = rng.random((17, 23)) < 0.55
    mask[rng.random(mask.shape) < 0.2] = False
    c = Contour.of(mask)
    w = mask.shape[1]
    m = np.pad(mask, 1)
    for y, x in zip(*np.nonzero(~mask), strict=True):
        n4 = [m[1 + y + dy, 1 + x + dx] for dy, dx in ((0, -1), (0, 1), (-1, 0), (1, 0))]
        diag = m[y : y + 3, x : x + 3].any()
        gap = (n4[0] and n4[1]) or (n4[2] and n4[3])
        assert c.holds[y, x] == (diag and not gap), (y, x)
        if not c.holds[y, x]:
            assert not c.shift[y, x].any()
            continue
        sy, sx = divmod(int(c.source[y, x]), w)
        assert mask[sy, sx] and abs(sy - y) <= 1 and abs(sx - x) <= 1
        dx, dy = 2 * c.shift[y, x]
        assert (dx, dy) != (0, 0) and {dx, dy} <= {-1.0, 0.0, 1.0}
        # Toward the surface: a side's neighbour across the shift holds surface.
        if dx:
            assert m[1 + y, 1 + x + int(dx)] or m[1 + y + int(dy), 1 + x + int(dx)]
        if dy:
            assert m[1 + y + int(dy), 1 + x] or m[1 + y + int(dy), 1 + x + int(dx)]
    assert not c.holds[mask].any()


def test_a_depth_scale_keeps_what_the_maps_alone_decide() -> None:
    """A relief at another depth scale shares its contour, extent and plane normal (a drag
    of the viewer's depth scale once worked out every face's contour again each frame),
    and they are what its own maps give."""
    from helpers import make_relief

    from relief_core.scene import surface_extent

    rng = np.random.default_rng(3)
    r = make_relief(rng.random((24, 20)).astype(np.float32))
    r.mask = rng.random((24, 20)) > 0.3
    scaled = r.with_depth_scale(2.5)
    assert scaled.contour is r.contour and scaled.extent is r.extent
    assert np.allclose(scaled.depth_axis, 2.5 * r.depth_axis)
    fresh = Contour.of(scaled.mask)
    assert np.array_equal(fresh.source, scaled.contour.source)
    assert surface_extent(scaled.depth, scaled.mask) == scaled.extent
    assert np.allclose(scaled.plane_normal, np.cross(scaled.u_axis, scaled.v_axis))
