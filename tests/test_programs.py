"""Shader programs: errors name the file and line they are in, includes too; a misspelled
uniform is an error (the tests run in strict mode, conftest.py)."""

from __future__ import annotations

from pathlib import Path

import moderngl
import pytest

from relief_core.render import programs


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
