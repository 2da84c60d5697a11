"""Code in this checkout imports the package as ``tagcast.…``, never its source folders by their
own names (``from segmentation import grow_kernels``).

Such an import loads a second copy of the module under another name; numba then writes that
copy's compiled kernels into the same cache entries as ``tagcast.segmentation``'s (the entry is
keyed by the source file, not the module name), and every later ``tagcast grow`` or viewer Grow
run from another folder failed loading them: "grow failed: ModuleNotFoundError: No module named
'segmentation'" (seen under Xvfb after tests/segmentation/test_grow_fused.py had run).
"""

import ast
from pathlib import Path

import pytest

from tests.conftest import REPO

#: the folders pyproject.toml maps into the package (tagcast = app/, tagcast.segmentation = …)
SOURCE_FOLDERS = ("app", "segmentation", "shaders", "assets")
CHECKED = ("app", "segmentation", "tests", "benchmarks", "evaluation")


def _bare_imports(path: Path, root: Path = REPO) -> list[str]:
    """The ``import X`` / ``from X import`` lines of ``path`` whose X is a source folder."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found += [f"{path.relative_to(root)}:{node.lineno}: {n}" for n in names
                  if n.split(".")[0] in SOURCE_FOLDERS]
    return found


def _python_files():
    for folder in CHECKED:
        yield from sorted((REPO / folder).rglob("*.py"))


def test_no_module_imports_a_source_folder_by_its_own_name():
    bad = [line for path in _python_files() for line in _bare_imports(path)]
    assert bad == [], "import these as tagcast.…: " + "; ".join(bad)


@pytest.mark.parametrize("line,flagged", [("from segmentation import grow_kernels as gk", True),
                                          ("import segmentation.grow", True),
                                          ("from tagcast.segmentation import grow", False),
                                          ("from .grow import SeedGrower", False)])
def test_the_check_sees_a_bare_import(tmp_path, line, flagged):
    f = tmp_path / "probe.py"
    f.write_text(f"def probe():\n    {line}\n")
    assert bool(_bare_imports(f, tmp_path)) is flagged
