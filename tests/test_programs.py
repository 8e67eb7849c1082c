"""Shader programs: errors name the file and line they are in, includes too; a misspelled
uniform is an error (the tests run in strict mode, conftest.py)."""

from __future__ import annotations

import re
from pathlib import Path

import moderngl
import pytest

from relief_core.render import constants, programs


def _with_error(monkeypatch, tmp_path: Path, name: str, line: int) -> None:
    """The shader folder, copied, with a line that is not GLSL inserted before ``line``."""
    for p in programs.SHADER_DIR.glob("*.glsl"):
        (tmp_path / p.name).write_text(p.read_text())
    lines = (tmp_path / name).read_text().splitlines()
    lines.insert(line - 1, "this is not glsl;")
    (tmp_path / name).write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(programs, "SHADER_DIR", tmp_path)
    programs._expanded.cache_clear()
    programs._file_numbers.cache_clear()


@pytest.fixture
def fresh_sources():
    yield
    programs._expanded.cache_clear()
    programs._file_numbers.cache_clear()


@pytest.mark.parametrize(
    ("name", "line"),
    [("refine.glsl", 5), ("surface.glsl", 12), ("relief_offset.frag.glsl", 31)],
)
def test_a_compile_error_names_its_file_and_line(
    gl_ctx, monkeypatch, tmp_path, fresh_sources, name, line
) -> None:
    """An error in an included file (or after the includes, in the top one) is reported at
    that file's own line, as the text editor shows it."""
    _with_error(monkeypatch, tmp_path, name, line)
    with pytest.raises(moderngl.Error) as e:
        programs.program(gl_ctx, "relief.vert.glsl", "relief_offset.frag.glsl")
    errors = [ln for ln in str(e.value).splitlines() if "error" in ln.lower() and ":" in ln]
    assert errors and errors[0].startswith(f"{name}:{line}"), errors[:2]


def test_a_misspelled_uniform_is_an_error(gl_ctx) -> None:
    prog = programs.program(gl_ctx, "relief.vert.glsl", "relief_offset.frag.glsl")
    programs.set_uniform(prog, "u_k3", 0.5)  # declared and used
    programs.set_uniform(prog, "u_peer", 1)  # declared by another method's shader: skipped
    with pytest.raises(KeyError, match="u_k33"):
        programs.set_uniform(prog, "u_k33", 0.5)
    prog.release()


def test_shaders_name_the_constants_table_not_its_numbers() -> None:
    """Bindings and codes come from constants.py (#defined into every shader): a bare
    number in a binding, or a code compared as a number, would drift from the Python side."""
    names = set(constants.defines())
    bad = []
    for p in sorted(programs.SHADER_DIR.glob("*.glsl")):
        text = p.read_text(encoding="utf-8")
        for m in re.finditer(r"binding\s*=\s*(\w+)", text):
            if m.group(1) not in names:
                bad.append(f"{p.name}: binding = {m.group(1)}")
        for m in re.finditer(r"\b(u_layout|u_peer|u_mode|wrap\.[xy])\s*[=!<>]=?\s*(\w+)", text):
            if m.group(2) not in names:
                bad.append(f"{p.name}: {m.group(1)} against {m.group(2)}")
        for m in re.finditer(r"\bconst\s+int\s+(\w+)", text):
            if m.group(1) in names:
                bad.append(f"{p.name}: {m.group(1)} declared again")
    assert not bad, bad


def test_every_shader_gets_the_table_after_its_version() -> None:
    src = programs.shader_source("relief_software.frag.glsl").splitlines()
    assert src[0].startswith("#version")
    assert f"#define LAYOUT_NORMAL {constants.LAYOUT_NORMAL}" in src
    assert src[len(constants.defines()) + 1] == "#line 2 0"


def test_a_feature_is_defined_after_the_table_and_selects_its_code(gl_ctx) -> None:
    """A program variant (programs.program's features): each feature #defined once after the
    constants, before the source's first line; the offset shader's contours by ray are in
    the SHEET_CONTOURS variant alone, and both variants compile."""
    plain = programs.shader_source("relief_offset.frag.glsl").splitlines()
    variant = programs.shader_source("relief_offset.frag.glsl", ("SHEET_CONTOURS",)).splitlines()
    n = len(constants.defines())
    assert variant[n + 1] == "#define SHEET_CONTOURS 1" and variant[n + 2] == "#line 2 0"
    assert "#define SHEET_CONTOURS 1" not in plain
    assert any("vec3 contour_hit(" in line for line in variant)
    for features in ((), ("SHEET_CONTOURS",)):
        prog = programs.program(gl_ctx, "relief.vert.glsl", "relief_offset.frag.glsl", features)
        assert ("u_sheet_threshold" in prog) == bool(features)
        prog.release()


def test_a_file_is_included_once_however_many_include_it() -> None:
    """dependent_read.glsl includes reconstruct.glsl, as relief_offset.frag.glsl does: the
    struct is defined once (twice would not compile), and the order of includes is free."""
    src = programs.shader_source("relief_offset.frag.glsl")
    assert src.count("struct Quad4") == 1 and src.count("struct SourceRead") == 1
    assert "(reconstruct.glsl: included above)" in src
