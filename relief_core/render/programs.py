"""Shader programs from the .glsl files beside this module, with a minimal #include."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import moderngl

SHADER_DIR = Path(__file__).parent / "shaders"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.MULTILINE)


@cache
def shader_source(name: str) -> str:
    """A shader's text with its #include "file.glsl" lines replaced by those files."""
    text = (SHADER_DIR / name).read_text(encoding="utf-8")
    return _INCLUDE.sub(lambda m: shader_source(m.group(1)), text)


def program(ctx: moderngl.Context, vertex: str, fragment: str) -> moderngl.Program:
    return ctx.program(vertex_shader=shader_source(vertex), fragment_shader=shader_source(fragment))


def set_uniform(prog: moderngl.Program | moderngl.ComputeShader, name: str, value: object) -> None:
    """Set a uniform if the program uses it (GLSL drops unused ones, so one program's
    settings can be handed to another that reads only some of them)."""
    if name in prog:
        prog[name].value = value  # type: ignore[union-attr]
