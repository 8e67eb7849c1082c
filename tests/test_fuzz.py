"""Fuzzing (hypothesis) over scene files and camera parameters: whatever the file holds,
loading either succeeds or raises the one-line InputError; whatever the camera, every
method renders without an exception and without a NaN in its maps or depth."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from helpers import IN_CI
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from relief_core.camera import make_camera
from relief_core.errors import InputError
from relief_core.imageio import write_image
from relief_core.render import MODES, OffscreenTarget, Renderer, RenderSettings, registry
from relief_core.render import create_context as _create
from relief_core.render.offscreen import render_frame
from relief_core.scene import CameraSpec, Light
from relief_core.scene_file import check_camera, load_scene

EXAMPLES = 500 if IN_CI else 150


def rarely(common, rare):
    """Mostly ``common``, one time in eight ``rare``: most examples reach the renderer."""
    return st.integers(0, 7).flatmap(lambda k: rare if k == 0 else common)


# Numbers a scene file may hold: ordinary ones, and (rarely) the awkward ones.
awkward = st.sampled_from([0.0, -0.0, 1e-12, -1e-9, 1e6, -1e6, 1e300, 5])
number = rarely(st.floats(-3.0, 3.0, allow_nan=False), awkward)
vector = st.lists(number, min_size=3, max_size=3)
odd_value = st.one_of(
    vector, number, st.text(max_size=4), st.booleans(), st.lists(number, max_size=4)
)


def axis(base: list[float]):
    """A relief axis: a turned and stretched ``base`` (random, but rarely degenerate), or
    rarely any vector at all — zero, coplanar, huge."""
    turned = st.tuples(
        st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(0.05, 20.0)
    ).map(lambda p: [float(b * p[3] + q) for b, q in zip(base, p[:3], strict=True)])
    return rarely(turned, vector)


def toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v) if np.isfinite(v) else "nan"
    return str(v)


@st.composite
def scenes(draw):
    """(scene text, images to write): mostly well-formed, with random damage."""
    images: dict[str, np.ndarray] = {}
    lines: list[str] = []
    if draw(st.booleans()):
        lines += [
            "[camera]",
            f"eye = {toml_value(draw(vector))}",
            f"target = {toml_value(draw(vector))}",
        ]
        if draw(st.booleans()):
            lines.append(f"fov = {toml_value(draw(rarely(st.floats(1.0, 170.0), awkward)))}")
    if draw(st.booleans()):
        lines += ["[light]", f"direction = {toml_value(draw(vector))}"]
        if draw(st.booleans()):
            lines.append(f"ambient = {toml_value(draw(rarely(st.floats(0.0, 1.0), awkward)))}")
    for i in range(draw(st.integers(1, 2))):
        w, h = draw(st.integers(1, 12)), draw(st.integers(1, 12))
        lo, hi = draw(st.sampled_from([(0.0, 1.0)] * 14 + [(-0.5, 1.0), (0.0, 1.5)]))
        seed = draw(st.integers(0, 2**16))
        rng = np.random.default_rng(seed)
        images[f"c{i}.png"] = rng.random((h, w, 3))
        depth = lo + (hi - lo) * rng.random((h, w))
        if draw(st.integers(0, 19)) == 0:
            depth[0, 0] = np.nan
        images[f"d{i}.exr"] = depth.astype(np.float32)
        lines += [
            "[[relief]]",
            f'color = "c{i}.png"',
            f'depth = "d{i}.exr"',
            f"origin = {toml_value(draw(vector))}",
            f"u_axis = {toml_value(draw(axis([2.0, 0.0, 0.0])))}",
            f"v_axis = {toml_value(draw(axis([0.0, 2.0, 0.0])))}",
            f"depth_axis = {toml_value(draw(axis([0.0, 0.0, -0.3])))}",
        ]
        if draw(st.integers(0, 11)) == 0:  # a key that is not allowed, or a value of any type
            key = draw(st.sampled_from(["join_threshold", "name", "orign", "normal"]))
            lines.append(f"{key} = {toml_value(draw(odd_value))}")
    text = "\n".join(lines) + "\n"
    if draw(st.integers(0, 19)) == 0:  # a syntax error somewhere
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["[", "= =", '"', "]]"])) + text[cut:]
    return text, images


_STATE: dict[str, object] = {}


def _renderer():
    if "renderer" not in _STATE:
        ctx = _create()
        _STATE["ctx"], _STATE["renderer"] = ctx, Renderer(ctx)
        _STATE["target"] = OffscreenTarget(ctx, 32, 24)
    return _STATE["renderer"], _STATE["target"]


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    scene=scenes(),
    eye=vector,
    target=vector,
    up=st.sampled_from([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1e-12, 0.0, 1.0]]),
    fov=st.floats(0.5, 179.0),
    method=st.sampled_from(registry.names()),
    mode=st.sampled_from(MODES),
)
def test_fuzzed_scenes_and_cameras(scene, eye, target, up, fov, method, mode) -> None:
    text, images = scene
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, px in images.items():
            write_image(folder / name, px, dtype="float" if name.endswith(".exr") else "uint8")
        (folder / "scene.toml").write_text(text, encoding="utf-8")
        try:
            loaded = load_scene(folder / "scene.toml")
        except InputError as e:
            assert "\n" not in str(e) and str(e)  # one line, saying something
            event("scene refused")
            return
    eye_a, target_a, up_a = (np.array(v, float) for v in (eye, target, up))
    try:
        check_camera(eye_a, target_a, up_a, lambda k, w: InputError(k, w))
    except InputError:
        event("camera refused")
        return
    event("rendered")
    renderer, out = _renderer()
    renderer.set_scene(loaded)
    camera = make_camera(CameraSpec(eye_a, target_a, up_a, fov), 32, 24)
    light = Light(direction=np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9]))
    frame = render_frame(
        renderer, out, camera, light, RenderSettings(mode=mode, method=method), loaded.background
    )
    assert not np.isnan(frame.eye_depth).any()
    for _, _, warped in renderer.last_warps:
        for plane in warped.planes:
            assert np.isfinite(plane).all()
