"""The one way tagcast writes a file: never half-written, never silently overwritten.

The data goes to a hidden temporary file in the target folder, which replaces the target with
``os.replace`` only once it is complete (same folder, so the rename is atomic).  On failure the
temporary file is removed and an existing target is untouched.  An existing target is only
replaced with ``force=True`` (the CLI's ``--force``).  Files get the usual permissions (umask),
not the 0600 that ``tempfile.mkstemp`` would leave.
"""

from __future__ import annotations

import io
import os
import secrets
from pathlib import Path
from typing import Callable

from tagcast.errors import TagcastError


def atomic_write(path, write: Callable[[Path], None], *, force: bool = False) -> Path:
    """Call ``write(tmp_path)`` and move the result onto ``path`` atomically; return ``path``."""
    target = Path(path).expanduser()
    if target.is_dir():
        raise TagcastError("is a folder; give a file name to write", path=target)
    if not target.parent.is_dir():
        raise TagcastError(f"the folder {target.parent} does not exist; create it first", path=target)
    if target.exists() and not force:
        raise TagcastError("already exists; use --force to overwrite it", path=target)
    tmp = target.parent / f".tagcast-{secrets.token_hex(4)}-{target.name}"
    try:
        write(tmp)
        os.replace(tmp, target)
    except BaseException as err:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        if isinstance(err, (KeyboardInterrupt, SystemExit)):
            raise
        reason = " ".join(str(err).split()) or type(err).__name__
        raise TagcastError(f"could not write the file ({reason}); nothing was written"
                           + (" and the existing file is unchanged" if target.exists() else ""),
                           path=target) from err
    return target


def atomic_write_text(path, text: str, *, force: bool = False) -> Path:
    """Write UTF-8 text (``\\n`` line ends) atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8", newline="\n"),
                        force=force)


def atomic_write_bytes(path, data: bytes, *, force: bool = False) -> Path:
    """Write bytes atomically."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data), force=force)


def atomic_write_png(path, image, *, force: bool = False) -> Path:
    """Write an (H, W[, 3|4]) uint8 array as PNG atomically (row 0 is the top of the picture)."""
    from PIL import Image

    def write(tmp: Path) -> None:
        buf = io.BytesIO()
        Image.fromarray(image).save(buf, format="PNG")
        tmp.write_bytes(buf.getvalue())

    return atomic_write(path, write, force=force)
