"""The layer rules of docs/architecture.md, read from every module's imports."""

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
    "tagcast.model": ("tagcast.renderer", "tagcast.viewer", "tagcast.cli", "tagcast.api",
                      "moderngl", "glfw", "imgui_bundle", "OpenGL"),
    "tagcast.io": ("tagcast.renderer", "tagcast.viewer", "tagcast.cli", "tagcast.api", "glfw",
                   "imgui_bundle", "OpenGL"),
    "tagcast.renderer": ("tagcast.viewer", "tagcast.cli", "tagcast.api", "glfw", "imgui_bundle"),
    "tagcast.assets": ("tagcast.renderer", "tagcast.viewer", "tagcast.cli", "moderngl", "glfw",
                       "imgui_bundle"),
}
ONLY_GLFW = "tagcast.viewer.window"   # the one module that imports glfw


def _modules():
    for folder, package in ROOTS.items():
        for path in sorted((REPO / folder).rglob("*.py")):
            rel = path.relative_to(REPO / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield ".".join([package, *parts]), path


def _imports(name: str, path: Path):
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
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
