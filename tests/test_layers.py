"""The layer rules of docs/architecture.md, read from every module's imports — and no import
cycle between modules, imports inside functions counted (only ``if TYPE_CHECKING:`` blocks are
left out: they never run)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# folder → package, as pyproject.toml maps them
ROOTS = {"app": "tagcast", "segmentation": "tagcast.segmentation", "assets": "tagcast.assets"}

# package prefix → imports it must never make (module name prefixes)
FORBIDDEN = {
    "tagcast.segmentation": ("tagcast.io", "tagcast.model", "tagcast.renderer", "tagcast.viewer",
                             "tagcast.cli", "tagcast.api", "moderngl", "glfw", "imgui_bundle", "OpenGL"),
    "tagcast.model": ("tagcast.io", "tagcast.scene_open", "tagcast.renderer", "tagcast.viewer",
                      "tagcast.cli", "tagcast.api", "moderngl", "glfw", "imgui_bundle", "OpenGL"),
    "tagcast.io": ("tagcast.renderer", "tagcast.viewer", "tagcast.cli", "tagcast.api", "glfw",
                   "imgui_bundle", "OpenGL"),
    "tagcast.renderer": ("tagcast.viewer", "tagcast.cli", "tagcast.api", "glfw", "imgui_bundle"),
    "tagcast.scene_open": ("tagcast.viewer", "tagcast.cli", "tagcast.api", "glfw", "imgui_bundle"),
    "tagcast.scene_file": ("tagcast.viewer", "tagcast.cli", "tagcast.api", "tagcast.renderer", "glfw",
                           "imgui_bundle"),
    "tagcast.assets": ("tagcast.renderer", "tagcast.viewer", "tagcast.cli", "moderngl", "glfw",
                       "imgui_bundle"),
}
# the bottom layer, beside errors.py: what every layer may use to write files, report progress
# and word counts
for _base in ("tagcast.errors", "tagcast.atomic", "tagcast.progress", "tagcast.output_claim",
              "tagcast.wording"):
    FORBIDDEN[_base] = ("tagcast.io", "tagcast.model", "tagcast.scene_open", "tagcast.renderer",
                        "tagcast.viewer", "tagcast.cli", "tagcast.api", "tagcast.segmentation",
                        "moderngl", "glfw", "imgui_bundle", "OpenGL")
ONLY_GLFW = "tagcast.viewer.window"   # the one module that imports glfw


def _modules():
    for folder, package in ROOTS.items():
        for path in sorted((REPO / folder).rglob("*.py")):
            rel = path.relative_to(REPO / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield ".".join([package, *parts]), path


def _nodes(tree):
    """Every node of ``tree`` except those under ``if TYPE_CHECKING:`` (annotations only)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                todo.extend(child.orelse)
                continue
            todo.append(child)


def _imports(name: str, path: Path):
    is_pkg = path.name == "__init__.py"
    for node in _nodes(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            yield mod
            yield from (f"{mod}.{a.name}" for a in node.names)


MODULES = list(_modules())


@pytest.mark.parametrize("name,path", MODULES, ids=[m for m, _ in MODULES])
def test_module_respects_its_layer(name, path):
    imported = set(_imports(name, path))
    for prefix, banned in FORBIDDEN.items():
        if name == prefix or name.startswith(prefix + "."):
            bad = sorted(i for i in imported for b in banned if i == b or i.startswith(b + "."))
            assert not bad, f"{name} imports {bad}, which its layer must not"
    if name != ONLY_GLFW:
        assert "glfw" not in imported, f"{name} imports glfw; only {ONLY_GLFW} may"


def test_the_rules_see_every_layer():
    names = {m for m, _ in MODULES}
    for prefix in FORBIDDEN:
        assert any(n.startswith(prefix) for n in names), prefix


def _graph() -> dict[str, set[str]]:
    """module -> the package modules it imports (``from a import b``: ``a.b`` when that is a
    module, else ``a``), imports inside functions included."""
    names = {m for m, _ in MODULES}
    graph = {}
    for name, path in MODULES:
        graph[name] = {i for i in _imports(name, path) if i in names and i != name}
        # "from a import b" where b is a name, not a module, yields "a.b" (unknown) and "a"
        # (kept); where b is a module, "a" is the package it sits in: drop that edge unless the
        # package is imported for itself
        pkgs = {i.rsplit(".", 1)[0] for i in graph[name]} & graph[name]
        graph[name] -= {p for p in pkgs if not _imports_package_itself(name, path, p, names)}
    return graph


def _imports_package_itself(name, path, package, names) -> bool:
    """Whether the module imports a name from ``package`` that is not one of its submodules."""
    for node in _nodes(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and not node.level and node.module == package:
            if any(f"{package}.{a.name}" not in names for a in node.names):
                return True
        if isinstance(node, ast.Import) and any(a.name == package for a in node.names):
            return True
    return False


def _cycles(graph) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    import sys

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_between_modules():
    """A cycle held open only by an import inside a function is still a cycle: the modules
    cannot be understood (or tested) one without the other."""
    cycles = _cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_check_sees_an_import_inside_a_function(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("import pkg.b\n")
    b.write_text("def f():\n    from pkg import a\n")
    graph = {"pkg.a": set(_imports("pkg.a", a)) & {"pkg.b"},
             "pkg.b": set(_imports("pkg.b", b)) & {"pkg.a"}}
    assert _cycles(graph) == [["pkg.a", "pkg.b"]]
