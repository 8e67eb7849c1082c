"""The arrows point one way (docs/design.md, "Layout"): no import cycles in the engine or
the viewer, lazy imports and packages' __init__ included; scene data over numpy alone; the
engine neither reaching into its tools nor into the window."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("relief_core", "viewer")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def _imported(name: str, path: Path) -> set[str]:
    """Every module ``name`` imports, anywhere in it (inside functions too), absolute."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([node.module] if node.module else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return out


def _graph() -> dict[str, set[str]]:
    """Module → the project's modules it imports; importing a.b.c also runs a and a.b."""
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        deps = set()
        for target in _imported(name, path):
            while target and target not in mods:
                target = target.rpartition(".")[0]
            while target:
                if target != name and not name.startswith(target + "."):
                    deps.add(target)
                target = target.rpartition(".")[0]
        graph[name] = {d for d in deps if d in mods}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle, or None (depth-first search, colours)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                return [*stack[stack.index(w) :], w]
            if w not in state and (found := visit(w)):
                return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(graph):
        if v not in state and (found := visit(v)):
            return found
    return None


def test_no_import_cycles() -> None:
    cycle = _cycle(_graph())
    assert cycle is None, " → ".join(cycle or [])


def test_the_cycle_finder_finds_one() -> None:
    """(It can fail: a made-up circle is found.)"""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_scene_data_imports_numpy_alone() -> None:
    path = ROOT / "relief_core" / "scene.py"
    tops = {m.split(".")[0] for m in _imported("relief_core.scene", path)}
    assert tops <= {"numpy", "__future__", *sys.stdlib_module_names}, tops


def test_the_engine_keeps_out_of_tools_and_the_window() -> None:
    graph = _graph()
    for name, path in _modules().items():
        if not name.startswith("relief_core") or name.startswith("relief_core.tools"):
            continue
        bad = {d for d in graph[name] if d.startswith(("relief_core.tools", "viewer"))}
        assert not bad, (name, bad)
        tops = {m.split(".")[0] for m in _imported(name, path)}
        assert not tops & {"glfw", "imgui_bundle", "matplotlib"}, (name, tops)
        assert "mallopt" not in path.read_text(), (name, "changes the allocator")


def test_an_editable_install_is_one_path_entry_and_says_nothing(tmp_path: Path) -> None:
    """`pip install -e .` (what ./dev does) prints no warning — setuptools' import hook warns
    about folders named like the package; the packages at the root make it one .pth entry —
    and the checkout's modules are what a process elsewhere imports."""
    import subprocess

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = subprocess.run(
        [str(venv / "bin" / "pip"), "install", "--quiet", "--no-deps", "-e", str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert pip.returncode == 0, pip.stderr[-2000:]
    assert "careful" not in pip.stderr + pip.stdout and "Warning" not in pip.stderr, pip.stderr
    pth = list((venv / "lib").glob("python3*/site-packages/__editable__.*.pth"))
    assert len(pth) == 1 and pth[0].read_text().strip() == str(ROOT.resolve())
    where = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import relief_core; print(relief_core.__file__)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert Path(where.stdout.strip()) == (ROOT / "relief_core" / "__init__.py").resolve()


def _docs() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_no_doc_links_outside_the_repository() -> None:
    """Every link of the README and docs/ names a file of the checkout (or a heading): a
    reader has the repository, not the notes it was written from."""
    import re

    bad, links = [], 0
    for doc in _docs():
        for target in re.findall(r"\]\(([^)\s]+)\)", doc.read_text()):
            links += 1
            path = target.split("#", 1)[0]
            if not path:
                continue  # (a heading of the same page)
            where = (doc.parent / path).resolve()
            if "://" in target or not where.is_relative_to(ROOT) or not where.exists():
                bad.append(f"{doc.name}: {target}")
    assert links > 20 and not bad, bad


def test_nothing_cites_notes_outside_the_repository() -> None:
    texts = [
        *_docs(),
        *(p for d in ("relief_core", "viewer", "tests") for p in (ROOT / d).rglob("*.py")),
    ]
    cited = [
        str(p.relative_to(ROOT))
        for p in texts
        if p.name != "test_layout.py"
        and any(
            k in p.read_text() for k in ("FIELD-NOTES", "HOUSE.md", "../shared", "shared/DESIGN")
        )
    ]
    assert not cited, cited
