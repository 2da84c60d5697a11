"""One entry point for the speed and memory benchmarks (the paper's figures and the method
studies are ``python3 -m evaluation``, which runs through the same code).

    python3 -m benchmarks                  # every script, one line each (from its docstring)
    python3 -m benchmarks NAME [ARGS...]   # run one, as python3 -m benchmarks.NAME ARGS... does

A script is a module of this folder (or of a sub-folder) with an ``if __name__ ==
"__main__":`` block or top-level code that reads ``sys.argv``; the others (``phantoms``,
``_metrics``, …) are helpers.  The list is read
from the files' source, nothing is imported, so it is instant and needs no GL or extras.
``benchmarks/README.md`` says what each script measures, its runtime and which doc it feeds.
"""

from __future__ import annotations

import ast
import runpy
import sys
import textwrap
from pathlib import Path

HERE = Path(__file__).resolve().parent
WIDTH = 110


def _runs_as_script(node: ast.stmt) -> bool:
    """An ``if __name__ == "__main__":`` block, or top-level code that reads ``sys.argv``."""
    if isinstance(node, ast.If) and "__name__" in (test := ast.unparse(node.test)) \
            and "__main__" in test:
        return True
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return False
    return "sys.argv" in ast.unparse(node)


def _module_info(path: Path) -> tuple[bool, str]:
    """(has a ``__main__`` block, the first paragraph of its docstring on one line)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    doc = (ast.get_docstring(tree) or "").strip().split("\n\n")[0]
    runnable = any(_runs_as_script(node) for node in tree.body)
    return runnable, " ".join(doc.split())


def scripts(folder: Path = HERE) -> dict[str, str]:
    """Script name (``segment_bench``, ``eval_report.run_all``) → its one-line summary."""
    out = {}
    for path in sorted(folder.glob("*.py")) + sorted(folder.glob("*/*.py")):
        if path.name.startswith("__"):
            continue
        runnable, summary = _module_info(path)
        if runnable:
            out[".".join(path.relative_to(folder).with_suffix("").parts)] = summary
    return out


def print_list(found: dict[str, str], package: str = "benchmarks") -> None:
    print(f"python3 -m {package} NAME [ARGS...] runs one of these (NAME --help: its options):\n")
    pad = max(len(name) for name in found) + 2
    for name, summary in found.items():
        line = textwrap.shorten(summary or "(no docstring)", width=WIDTH - pad, placeholder=" …")
        print(f"  {name:<{pad}}{line}")
    print(f"\nWhat each measures, its command, runtime and the doc it feeds: {package}/README.md")


def main(argv: list[str] | None = None, *, package: str = "benchmarks",
         folder: Path = HERE) -> int:
    """List the scripts of ``package`` (the folder ``folder``) or run one by name."""
    argv = sys.argv[1:] if argv is None else argv
    found = scripts(folder)
    if not argv or argv[0] in ("-h", "--help", "list"):
        print_list(found, package)
        return 0
    name = argv[0].removesuffix(".py").replace("/", ".").removeprefix(f"{package}.")
    if name not in found:
        helper = (folder / (name.replace(".", "/") + ".py")).exists()
        why = "is a helper module, not a script" if helper else "is not a script here"
        print(f"{package}: error: {argv[0]!r} {why}; `python3 -m {package}` lists the scripts",
              file=sys.stderr)
        return 2
    sys.argv = [f"{package}.{name}", *argv[1:]]
    runpy.run_module(f"{package}.{name}", run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
