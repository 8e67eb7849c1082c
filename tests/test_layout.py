"""The arrows point one way (docs/design.md, "Layout"): no import cycles in the engine or
the viewer, lazy imports and packages' __init__ included; scene data over numpy alone; the
engine neither reaching into its tools nor into the window."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("relief_core", "viewer")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def _run_nodes(tree: ast.AST) -> list[ast.AST]:
    """ast.walk, less what sits under ``if TYPE_CHECKING:``."""
    out, todo = [], [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            todo += node.orelse
            continue
        todo += ast.iter_child_nodes(node)
    return out


def _imported(name: str, path: Path) -> set[str]:
    """Every module ``name`` imports, anywhere in it (inside functions too), absolute;
    not those under ``if TYPE_CHECKING:``, which never run."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in _run_nodes(ast.parse(path.read_text(encoding="utf-8"))):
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


@pytest.mark.xdist_group("install")  # (pip builds in the checkout: one install at a time)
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


def _method_mentions(source: str, names: set[str], classes: set[str]) -> list[str]:
    """Where a module names methods: an import of a method's class, or a tuple, list, set
    or dict of two or more method names (a list of methods of its own)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
            "relief_core.render.methods"
        ):
            out += [f"{node.lineno}: imports {a.name}" for a in node.names if a.name in classes]
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            elts: list[ast.expr | None] = list(node.elts)
        elif isinstance(node, ast.Dict):
            elts = list(node.keys)
        else:
            continue
        found = {e.value for e in elts if isinstance(e, ast.Constant) and e.value in names}
        if len(found) >= 2:
            out.append(f"{node.lineno}: lists {', '.join(sorted(found))}")
    return out


def test_no_module_outside_the_methods_names_a_method() -> None:
    """A method is one place (render/methods/, its registry entry): the lists of methods
    that the command line, the panel, the tools and the benchmarks offer come from
    render.registry. (One name may appear: a default, or the subject of one picture.)"""
    from relief_core.render import registry

    names = set(registry.names())
    classes = {c.__name__ for c in registry.method_classes()}
    bad = [
        f"{path.relative_to(ROOT)}:{hit}"
        for mod, path in sorted(_modules().items())
        if not mod.startswith("relief_core.render.methods")
        for hit in _method_mentions(path.read_text(encoding="utf-8"), names, classes)
    ]
    assert not bad, "\n".join(bad)


def test_the_method_finder_finds_lists_and_imports() -> None:
    names, classes = {"a", "b", "c"}, {"Alpha"}
    src = (
        "from relief_core.render.methods.x import Alpha\n"
        "A = ('a', 'b')\nB = {'a': 1, 'c': 2}\nC = ['a', 'z']\n"
    )
    assert _method_mentions(src, names, classes) == [
        "1: imports Alpha",
        "2: lists a, b",
        "3: lists a, c",
    ]
