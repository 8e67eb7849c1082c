"""Shader programs from the .glsl files beside this module, with a minimal #include.

Each included file gets a GLSL source-string number of its own (``#line 1 N``), and the
includer's numbering is restored after it, so a compiler's "N:LINE" points into the right
file; ``program`` and ``compute_shader`` rewrite those numbers to file names in the error.
A file is included once a shader (a second #include of it is dropped), so each file
includes what it uses itself, in any order.

``set_uniform`` skips a uniform the program does not use (GLSL drops unused ones, and the
methods share one set of face uniforms, each program reading only some). With
``RELIEF_STRICT_UNIFORMS=1`` (the tests set it) a name that no shader here declares is an
error: a misspelling, not an unused uniform.
"""

from __future__ import annotations

import os
import re
from functools import cache
from pathlib import Path

import moderngl

from relief_core.render import constants

SHADER_DIR = Path(__file__).parent / "shaders"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
_DECLARED = re.compile(r"\buniform\s+(?:(?:lowp|mediump|highp)\s+)?\w+\s+(\w+)")
# Mesa "0:12(5): error", NVIDIA "0(12) : error": source-string number and line.
_LOCATION = re.compile(r"\b(\d+)(?::(\d+)\(\d+\)|\((\d+)\))")


@cache
def _file_numbers() -> dict[str, int]:
    """A source-string number per shader file; 0 stays the compiled file itself."""
    return {p.name: i for i, p in enumerate(sorted(SHADER_DIR.glob("*.glsl")), start=1)}


def _file_of(number: int, top: str) -> str:
    if number == 0:
        return top
    return next((name for name, n in _file_numbers().items() if n == number), f"source {number}")


@cache
def _expanded(name: str, number: int) -> str:
    """``name``'s text with its includes expanded (each file once), its own lines
    numbered as string ``number``."""
    return "\n".join(_expand(name, number, set()))


_CONDITIONAL_END = re.compile(r"\s*#\s*(endif|else|elif)\b")


def _expand(name: str, number: int, seen: set[str]) -> list[str]:
    seen.add(name)
    out = []
    lines = (SHADER_DIR / name).read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines, start=1):
        m = _INCLUDE.match(line)
        if m is None:
            out.append(line)
            if _CONDITIONAL_END.match(line):
                # A #line inside a block the variant leaves out is skipped with it: say again
                # where the text goes on.
                out.append(f"#line {i + 1} {number}")
            continue
        included = m.group(1)
        if included in seen:
            out.append(f"// ({included}: included above)")
            continue
        out.append(f"#line 1 {_file_numbers()[included]}")
        out += _expand(included, _file_numbers()[included], seen)
        out.append(f"#line {i + 1} {number}")
    return out


@cache
def _defines() -> str:
    return "\n".join(f"#define {k} {v}" for k, v in constants.defines().items())


def shader_source(name: str, features: tuple[str, ...] = ()) -> str:
    """A shader's text with its #include "file.glsl" lines replaced by those files, and the
    constants' table (constants.py) #defined after its #version line — then each of
    ``features`` #defined, for the shader's #ifdef variants."""
    version, _, rest = _expanded(name, 0).partition("\n")
    assert version.startswith("#version"), f"{name}: the first line is its #version"
    extra = "".join(f"#define {f} 1\n" for f in features)
    return f"{version}\n{_defines()}\n{extra}#line 2 0\n{rest}\n"


def _named(error: Exception, top: str) -> str:
    """The compiler's message with source-string numbers turned into file names."""

    def name(m: re.Match[str]) -> str:
        line = m.group(2) or m.group(3)
        return f"{_file_of(int(m.group(1)), top)}:{line}"

    return _LOCATION.sub(name, str(error))


@cache
def declared_uniforms() -> frozenset[str]:
    """Every uniform name a shader file here declares."""
    return frozenset(
        n for p in SHADER_DIR.glob("*.glsl") for n in _DECLARED.findall(p.read_text("utf-8"))
    )


def program(
    ctx: moderngl.Context, vertex: str, fragment: str, features: tuple[str, ...] = ()
) -> moderngl.Program:
    """The program of two shader files; ``features``: the fragment shader's #ifdef variant."""
    vs, fs = shader_source(vertex), shader_source(fragment, features)
    try:
        prog = ctx.program(vertex_shader=vs, fragment_shader=fs)
    except moderngl.Error as e:
        top = fragment if "fragment_shader" in str(e) else vertex
        raise moderngl.Error(_named(e, top)) from None
    return prog


def compute_shader(ctx: moderngl.Context, name: str) -> moderngl.ComputeShader:
    source = shader_source(name)
    try:
        shader = ctx.compute_shader(source)
    except moderngl.Error as e:
        raise moderngl.Error(_named(e, name)) from None
    return shader


def strict_uniforms() -> bool:
    return os.environ.get("RELIEF_STRICT_UNIFORMS", "") == "1"


def set_uniform(prog: moderngl.Program | moderngl.ComputeShader, name: str, value: object) -> None:
    """Set a uniform if the program uses it; in strict mode, fail on a name no shader
    declares."""
    # (get, not ``in``: a program's ``in`` walks its members one by one; the bundled scene's
    # 466 calls a frame took 0.80 ms that way, 0.29 this way)
    member = prog.get(name, None)
    if member is not None:
        member.value = value
    elif strict_uniforms() and name not in declared_uniforms():
        raise KeyError(f"uniform {name!r} is declared by no shader in {SHADER_DIR}")
