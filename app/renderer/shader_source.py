"""Load GLSL files from the ``shaders`` package and run a tiny pre-processor over them.

Pure text, no GL, so it is unit-tested without a context.  Two steps, both done before the source
reaches the driver:

* ``#include "file.glsl"`` on a line of its own is replaced by that file's (pre-processed) text;
  a file included twice is inserted once (include guards for free), a cycle or a missing file is
  a :class:`~tagcast.errors.TagcastError`.
* ``#define NAME VALUE`` lines for the caller's ``defines`` are injected right after the
  ``#version`` line (GLSL requires ``#version`` first), so one raymarch loop serves every
  sampling mode through ``#if``/``#ifdef`` branches.
"""

from __future__ import annotations

import re
from importlib import resources
from typing import Callable, Mapping

from tagcast.errors import TagcastError

_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]+"([^"]+)"[ \t]*(//.*)?$')
_VERSION = re.compile(r"^[ \t]*#[ \t]*version\b.*$", re.M)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def load_shader(name: str) -> str:
    """Text of ``shaders/<name>`` as shipped in the package (works from a wheel too)."""
    try:
        return resources.files("tagcast.shaders").joinpath(name).read_text(encoding="utf-8")
    except (FileNotFoundError, IsADirectoryError):
        raise TagcastError(f"shader file shaders/{name} is missing from the installation; "
                           "reinstall tagcast") from None


def resolve_includes(source: str, loader: Callable[[str], str] = load_shader, *,
                     _stack: tuple[str, ...] = (), _seen: set | None = None) -> str:
    """Replace every ``#include "x"`` line with the text of ``loader("x")``, recursively.

    >>> resolve_includes('a\\n#include "b"\\nc', loader={"b": "B"}.__getitem__)
    'a\\nB\\nc'
    """
    seen = set() if _seen is None else _seen
    out = []
    for line in source.split("\n"):
        m = _INCLUDE.match(line)
        if not m:
            out.append(line)
            continue
        name = m.group(1)
        if name in _stack:
            raise TagcastError(f"shader include cycle: {' -> '.join(_stack + (name,))}")
        if name in seen:
            continue  # already inserted once
        seen.add(name)
        try:
            text = loader(name)
        except KeyError:
            raise TagcastError(f"shader include {name!r} not found") from None
        out.append(resolve_includes(text, loader, _stack=_stack + (name,), _seen=seen))
    return "\n".join(out)


def inject_defines(source: str, defines: Mapping[str, object] | None) -> str:
    """Insert ``#define NAME VALUE`` lines after ``#version`` (or at the top if there is none).

    ``True`` becomes ``1``, ``False``/``None`` are left out (so ``#ifdef`` stays false), floats
    are written so GLSL reads them as floats.

    >>> inject_defines("#version 330\\nvoid main(){}", {"MODE_SNAP": True, "B": 16})
    '#version 330\\n#define MODE_SNAP 1\\n#define B 16\\nvoid main(){}'
    """
    if not defines:
        return source
    lines = []
    for name, value in defines.items():
        if not _NAME.match(str(name)):
            raise TagcastError(f"bad shader define name {name!r}")
        if value is None or value is False:
            continue
        if value is True:
            text = "1"
        elif isinstance(value, float):
            text = repr(value) if ("." in repr(value) or "e" in repr(value)) else f"{value}.0"
        else:
            text = str(value)
        if "\n" in text:
            raise TagcastError(f"shader define {name} must be one line")
        lines.append(f"#define {name} {text}")
    block = "\n".join(lines)
    m = _VERSION.search(source)
    if m is None:
        return block + "\n" + source
    end = m.end()
    return source[:end] + "\n" + block + source[end:]


def shader_source(name: str, defines: Mapping[str, object] | None = None,
                  loader: Callable[[str], str] = load_shader) -> str:
    """``shaders/<name>`` with includes resolved and ``defines`` injected: ready for the driver."""
    return inject_defines(resolve_includes(loader(name), loader), defines)
