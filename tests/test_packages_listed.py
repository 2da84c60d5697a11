"""Every package folder of the source tree is in pyproject.toml's explicit ``packages`` list.

setuptools ships only the packages listed there, so a folder missing from the list is absent
from the wheel and from a non-editable install — while an editable install, which reads the
source tree, hides it (tagcast.viewer.actions and tagcast.viewer.editor were missing so)."""

from __future__ import annotations

import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _package_folders() -> set[str]:
    with open(REPO / "pyproject.toml", "rb") as fh:
        roots = tomllib.load(fh)["tool"]["setuptools"]["package-dir"]   # package -> folder
    found = set()
    for package, folder in roots.items():
        base = REPO / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base).parts
            found.add(".".join((package, *rel)))
    return found


def test_every_package_folder_is_listed_in_pyproject():
    with open(REPO / "pyproject.toml", "rb") as fh:
        listed = set(tomllib.load(fh)["tool"]["setuptools"]["packages"])
    folders = _package_folders()
    assert folders - listed == set(), "package folders missing from pyproject's packages list"
    assert listed - folders == set(), "pyproject lists packages with no folder"
