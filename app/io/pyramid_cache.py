"""On-disk cache of pyramid levels (and their per-brick occupancy), keyed by the source file.

Building a coarse level of a big file is a slab-by-slab pass over all of it (74 s for the 4 GB
NIfTI of ``benchmarks/bigvolume_bench``); the result depends only on the file and the build
rule, so it is kept in the user's cache folder and the next render maps it from disk instead.

Layout: ``$XDG_CACHE_HOME/tagcast/pyramids/`` (``~/.cache/...`` when XDG_CACHE_HOME is unset;
``TAGCAST_PYRAMID_CACHE`` overrides the folder),
one folder per entry, named by a hash of the key: the file's resolved path, size and mtime (ns; a
file modified in the last :data:`RACY_S` seconds is not cached),
what was built from it (``kind`` plus the caller's details, e.g. the loaded shape and dtype) and
:data:`tagcast.model.pyramid.PYRAMID_RULE_VERSION`.  A changed file, a changed rule or another
reading of the file gives another key; stale entries are never read, only evicted.  In an entry:
``entry.json`` (the key, for people), ``level<L>.npy`` per level, ``level<L>.<name>.npz`` for
arrays stored beside a level (the brick occupancy).  Every file is written atomically
(:mod:`tagcast.atomic`); a level is read memory-mapped.  A level is stored only once it is
built whole (:func:`tagcast.model.pyramid.cached_level`), so a Cancel during the build (the
progress hook raising :class:`~tagcast.progress.Cancelled` between slabs) leaves nothing
of that level, not even a temporary file; finer levels stored before it stay, complete.

The cache is capped (``TAGCAST_CACHE_MB``, default 8192; 0 turns it off): after each store the
least recently used entries (by ``entry.json``'s mtime, touched on every hit) are removed until
the total fits.  An entry that cannot be read (truncated, wrong shape or dtype, not a .npy) is
reported as a warning and removed; the caller builds the level again.  Never an error: a cache
that cannot be written (read-only home, full disk) is a warning and the work goes on uncached.

Anchors: neuroglancer's precomputed multiscale chunks and ilastik's on-disk feature cache (keyed
by the input and the filter's parameters); XDG Base Directory for the location.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

#: default size cap of the whole cache, MB
DEFAULT_MAX_MB = 8192

#: a file modified less than this many seconds ago is not cached (nor read from the cache): file
#: times are only as fine as the kernel's clock tick, so a same-size rewrite within one tick
#: would keep the key of what was computed from the old content ("racy" timestamps, as git
#: calls them); once the file is older, a rewrite always moves its mtime
RACY_S = 2.0


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/tagcast/pyramids`` (``~/.cache/tagcast/pyramids`` by default);
    ``TAGCAST_PYRAMID_CACHE`` names another folder (the test suite points it at a temporary one)."""
    own = os.environ.get("TAGCAST_PYRAMID_CACHE", "").strip()
    if own:
        return Path(own).expanduser()
    base = os.environ.get("XDG_CACHE_HOME", "").strip()
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache"
    return root / "tagcast" / "pyramids"


def _stderr_warning(msg: str) -> None:
    sys.stderr.write(f"tagcast: warning: {msg}\n")


def file_identity(path) -> dict | None:
    """``{"path", "size", "mtime_ns"}`` of a regular file, or None (no file: nothing to key by)."""
    if path is None:
        return None
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        return None
    if not p.is_file():
        return None
    return {"path": str(p.resolve()), "size": int(st.st_size), "mtime_ns": int(st.st_mtime_ns)}


def cache_mb_from_env(warn: Callable[[str], None]) -> float:
    """``TAGCAST_CACHE_MB`` as a size in MB; a value that is not a finite number ≥ 0 (``abc``,
    ``nan``, ``inf``, ``-5``) is reported once through ``warn`` and the default is used."""
    text = os.environ.get("TAGCAST_CACHE_MB", "").strip()
    if not text:
        return float(DEFAULT_MAX_MB)
    try:
        value = float(text) if len(text) < 40 else float("nan")
    except ValueError:
        value = float("nan")
    if not math.isfinite(value) or value < 0:
        warn(f"TAGCAST_CACHE_MB={text[:40]!r} is not a size in MB (a number, 0 or more); "
             f"the default {DEFAULT_MAX_MB} MB is used")
        return float(DEFAULT_MAX_MB)
    return value


class PyramidCache:
    """Pyramid levels of files, stored under ``root`` within ``max_bytes``.

    Parameters
    ----------
    root : path, optional
        The cache folder (default :func:`cache_root`).
    max_bytes : int, optional
        Size cap of everything under ``root`` (default ``TAGCAST_CACHE_MB`` or 8192 MB).
    warn : callable, optional
        Receives one-line warnings (default: ``tagcast: warning: …`` on stderr).
    """

    def __init__(self, root=None, *, max_bytes: int | None = None,
                 warn: Callable[[str], None] | None = None):
        self.root = Path(root) if root is not None else cache_root()
        self.warn = warn or _stderr_warning
        if max_bytes is None:
            max_bytes = int(cache_mb_from_env(self.warn) * 2 ** 20)
        self.max_bytes = int(max_bytes)
        self.hits = 0
        self.misses = 0
        self._write_failed = False

    # ---- keys ------------------------------------------------------------------------------
    def key(self, path, *, kind: str, **details) -> str | None:
        """The entry key of what ``kind`` builds from file ``path`` with ``details``; None when
        ``path`` is not a regular file (a folder, an in-memory array: not cached)."""
        from tagcast.model.pyramid import PYRAMID_RULE_VERSION

        ident = file_identity(path)
        if ident is None or time.time() - ident["mtime_ns"] / 1e9 < RACY_S:
            return None
        doc = dict(ident, kind=str(kind), rule=PYRAMID_RULE_VERSION, **details)
        text = json.dumps(doc, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def _entry(self, key: str) -> Path:
        return self.root / key

    # ---- levels ----------------------------------------------------------------------------
    def load(self, key: str | None, level: int, *, shape, dtype, writable: bool = False) -> np.ndarray | None:
        """Level ``level`` of entry ``key`` memory-mapped — read-only, or copy-on-write with
        ``writable`` (edits stay in memory, the cache file never changes) — or None (not
        there, or unreadable: then it is removed with a warning)."""
        if key is None:
            return None
        f = self._entry(key) / f"level{int(level)}.npy"
        if not f.is_file():
            self.misses += 1
            return None
        try:
            arr = np.load(f, mmap_mode="c" if writable else "r", allow_pickle=False)
            if tuple(arr.shape) != tuple(int(v) for v in shape) or arr.dtype != np.dtype(dtype):
                raise ValueError(f"holds {arr.dtype} {tuple(arr.shape)}, expected {np.dtype(dtype)} "
                                 f"{tuple(shape)}")
        except Exception as err:  # noqa: BLE001 - any damage means: drop it and rebuild
            self.warn(f"pyramid cache entry {f} is unreadable ({' '.join(str(err).split())[:160]}); "
                      "removed, the level is built again")
            self.drop(key)
            self.misses += 1
            return None
        self.hits += 1
        self._touch(key)
        return arr

    def store(self, key: str | None, level: int, array: np.ndarray, *, describe: dict | None = None) -> bool:
        """Write ``array`` as level ``level`` of entry ``key`` (atomically); evict to the cap.

        Returns False when nothing was stored (no key, the cache is off, the array alone is over
        the cap, or the folder cannot be written — a warning, once).
        """
        array = np.asarray(array)
        if key is None or self.max_bytes <= 0 or array.nbytes > self.max_bytes:
            return False

        def write_npy(tmp: Path) -> None:
            with open(tmp, "wb") as fh:  # C or Fortran order as it is: no copy of the level
                np.lib.format.write_array(fh, array, allow_pickle=False)

        return self._write(key, f"level{int(level)}.npy", write_npy, describe)

    def load_arrays(self, key: str | None, level: int, name: str) -> dict | None:
        """The arrays stored by :meth:`store_arrays` beside level ``level``, or None."""
        if key is None:
            return None
        f = self._entry(key) / f"level{int(level)}.{name}.npz"
        if not f.is_file():
            return None
        try:
            with np.load(f, allow_pickle=False) as z:
                out = {k: z[k] for k in z.files}
        except Exception as err:  # noqa: BLE001
            self.warn(f"pyramid cache entry {f} is unreadable ({' '.join(str(err).split())[:160]}); "
                      "removed, it is built again")
            self.drop(key)
            return None
        self._touch(key)
        return out

    def store_arrays(self, key: str | None, level: int, name: str, arrays: dict) -> bool:
        """Store a few named arrays beside level ``level`` (e.g. its brick occupancy)."""
        if key is None or self.max_bytes <= 0:
            return False

        def write_npz(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **{k: np.asarray(v) for k, v in arrays.items()})

        return self._write(key, f"level{int(level)}.{name}.npz", write_npz, None)

    # ---- housekeeping ----------------------------------------------------------------------
    def _write(self, key: str, name: str, write, describe) -> bool:
        from tagcast.errors import TagcastError
        from tagcast.atomic import atomic_write, atomic_write_text

        entry = self._entry(key)
        try:
            entry.mkdir(parents=True, exist_ok=True)
            atomic_write(entry / name, write, force=True)
            if describe is not None or not (entry / "entry.json").exists():
                atomic_write_text(entry / "entry.json", json.dumps(describe or {}, indent=1, default=str),
                                  force=True)
        except (OSError, TagcastError) as err:
            if not self._write_failed:
                self.warn(f"the pyramid cache {self.root} cannot be written ({' '.join(str(err).split())[:160]}); "
                          "going on without it")
            self._write_failed = True
            return False
        self._touch(key)
        self.evict(keep=key)
        return True

    def _touch(self, key: str) -> None:
        try:
            os.utime(self._entry(key) / "entry.json")
        except OSError:
            pass

    def drop(self, key: str) -> None:
        """Remove entry ``key`` (all its levels)."""
        shutil.rmtree(self._entry(key), ignore_errors=True)

    def entries(self) -> list[tuple[float, int, Path]]:
        """``(last use, bytes, folder)`` of every entry, least recently used first."""
        out = []
        if not self.root.is_dir():
            return out
        for entry in self.root.iterdir():
            if not entry.is_dir():
                continue
            size = sum(f.stat().st_size for f in entry.iterdir() if f.is_file())
            stamp = entry / "entry.json"
            used = stamp.stat().st_mtime if stamp.exists() else 0.0
            out.append((used, size, entry))
        return sorted(out, key=lambda e: (e[0], e[2].name))

    def total_bytes(self) -> int:
        """Bytes of all entries."""
        return sum(size for _, size, _ in self.entries())

    def evict(self, *, keep: str | None = None) -> list[Path]:
        """Remove least recently used entries until the cache fits ``max_bytes``; returns them.

        ``keep`` (the entry just written) goes last of all.
        """
        entries = self.entries()
        total = sum(size for _, size, _ in entries)
        removed = []
        order = [e for e in entries if e[2].name != keep] + [e for e in entries if e[2].name == keep]
        for _, size, entry in order:
            if total <= self.max_bytes:
                break
            shutil.rmtree(entry, ignore_errors=True)
            total -= size
            removed.append(entry)
        return removed


def default_cache() -> PyramidCache | None:
    """The user's pyramid cache, or None when ``TAGCAST_CACHE_MB=0`` turns it off."""
    cache = PyramidCache()
    return cache if cache.max_bytes > 0 else None
