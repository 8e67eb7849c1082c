"""What a command reads from its arguments: the scene file (a model baked first), the
scene and its camera, and the models' warnings as one line each."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from relief_core.errors import InputError
from viewer.cli.option_groups import bake_options_of
from viewer.cli.outputs import Progress


def scene_file(args: argparse.Namespace) -> Path:
    """The scene file that SCENE names: itself, or for a model file the cached bake's
    scene (baked first when the cache has none, with a progress bar)."""
    from relief_core.model_scene import is_model, model_scene

    path = args.scene
    if not is_model(path):
        return path
    if not path.is_file():
        raise InputError(str(path), "no such model file")
    options = bake_options_of(args, path)
    return model_scene(path, options, not args.no_cache, Progress(f"baking {path.name}"))


def print_model_warnings() -> None:
    """Print every ModelWarning (an unreadable image, an ignored extension) as one line
    on stderr: the command line, and a process it starts."""
    from relief_core.models import ModelWarning

    show = warnings.showwarning

    def one_line(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, ModelWarning):
            print(f"relief: warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)

    warnings.simplefilter("always", ModelWarning)
    warnings.showwarning = one_line


def camera_error(key: str, what: str) -> InputError:
    return InputError(f"--{key}", what)


def scene_and_camera(args: argparse.Namespace) -> tuple[Any, Any]:
    """The scene, and the camera its [camera] (or the default) gives with the --eye,
    --target, --up and --fov that were given, at --size."""
    from relief_core.camera import default_camera_spec, make_camera
    from relief_core.scene import CameraSpec
    from relief_core.scene_file import check_camera, load_scene

    scene = load_scene(scene_file(args))
    spec = default_camera_spec(scene)
    spec = CameraSpec(
        eye=spec.eye if args.eye is None else args.eye,
        target=spec.target if args.target is None else args.target,
        up=spec.up if args.up is None else args.up,
        fov=spec.fov if args.fov is None else args.fov,
    )
    check_camera(spec.eye, spec.target, spec.up, camera_error)
    return scene, make_camera(spec, *args.size)
