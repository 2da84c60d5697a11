"""The embedded demo: the procedural torso phantom as a Volume + LabelVolume + LookupTable.

``load_demo()`` is what ``tagcast`` with no arguments shows.  Generating the phantom takes about a
second at 192³ on a slow machine, so the arrays are cached per (generator version, size, seed) as
an uncompressed ``.npz`` (keyed by :func:`cache_key`) in the user cache folder (``$XDG_CACHE_HOME/tagcast`` or
``~/.cache/tagcast``; ``$TAGCAST_CACHE_DIR`` overrides it).  The cache file is written to a
temporary name and renamed, so a crash never leaves a half-written file behind; an unreadable
or stale cache file is regenerated, and an unwritable cache folder just means no cache.

The LUT presets' JSON tables (``demo_lut.json``, ``figure17_lut.json``, ``totalseg_names.json``)
are package data beside this module; :mod:`tagcast.model.lut_presets` reads them.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from tagcast.atomic import atomic_write
from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume, labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.lut_presets import demo_lut
from tagcast.model.volume import Volume

from . import phantom

ASSETS = Path(__file__).resolve().parent
DEFAULT_SIZE = 192
MIN_SIZE, MAX_SIZE = 16, 512   # below 16 the organs vanish; above 512 generation needs many GB


# ---------------------------------------------------------------------------------------------
# the demo volume
# ---------------------------------------------------------------------------------------------
def load_demo(size: int = DEFAULT_SIZE, *, seed: int = 0, cache: bool = True
              ) -> tuple[Volume, LabelVolume, LookupTable]:
    """The demo torso: CT-like volume in HU, its ground-truth labels and the demo LUT.

    Parameters
    ----------
    size : int
        Voxels per axis (192 by default; the field of view is fixed, so this sets the spacing).
    seed : int
        Noise / vessel seed of the phantom (keyword-only).
    cache : bool
        Read and write the on-disk cache (keyword-only; ``False`` always regenerates).

    Returns
    -------
    (Volume, LabelVolume, LookupTable)
        The volume is centred on the origin (RAS mm), ``source_orientation`` "RAS", ``path`` None,
        ``metadata`` with ``demo: True``, ``modality`` "CT", ``units`` "HU" and ``label_names``.

    Examples
    --------
    >>> vol, labels, lut = load_demo(48, cache=False)
    >>> vol.data.shape, labels.ids.shape, lut.entry(14).name
    ((48, 48, 48), (48, 48, 48), 'liver')
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not MIN_SIZE <= size <= MAX_SIZE:
        raise TagcastError(f"demo size must be an integer from {MIN_SIZE} to {MAX_SIZE} voxels, got {size!r}")
    hu, labels, spacing, names = demo_arrays(int(size), seed=seed, cache=cache)
    affine = demo_affine(hu.shape, spacing)
    meta = {"demo": True, "modality": "CT", "units": "HU", "label_names": dict(names),
            "generator": phantom.GENERATOR_VERSION, "seed": int(seed)}
    vol = Volume(data=hu, spacing=tuple(spacing), affine=affine, source_orientation="RAS",
                 path=None, metadata=meta)
    lab = labels_from_array(labels, affine=affine, spacing=spacing, path=None,
                            metadata={"demo": True, "label_names": dict(names)})
    return vol, lab, demo_lut()


def demo_affine(shape, spacing) -> np.ndarray:
    """Voxel index → RAS mm for a grid of ``shape`` and ``spacing`` centred on the origin."""
    sp = np.asarray(spacing, float)
    affine = np.diag([*sp, 1.0])
    affine[:3, 3] = -(np.asarray(shape[:3], float) - 1.0) / 2.0 * sp
    return affine


def demo_arrays(size: int = DEFAULT_SIZE, *, seed: int = 0, cache: bool = True):
    """``(hu, labels, spacing, label_names)`` of the phantom, from the cache when possible."""
    size = int(size)
    path = cache_path(size, seed) if cache else None
    if path is not None:
        got = _read_cache(path, size)
        if got is not None:
            return got
    hu, labels, spacing, names = phantom.make_torso_phantom(size, seed=seed)
    if path is not None:
        _write_cache(path, hu, labels, spacing, names)
    return hu, labels, spacing, names


def cache_dir() -> Path:
    """Where cached phantoms live: $TAGCAST_CACHE_DIR, else $XDG_CACHE_HOME/tagcast, else ~/.cache/tagcast."""
    if os.environ.get("TAGCAST_CACHE_DIR"):
        return Path(os.environ["TAGCAST_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tagcast"


def cache_key() -> str:
    """The generator version plus a digest of the generator's source, so that any edit of
    assets/phantom.py invalidates old cache files even if nobody bumped the version."""
    digest = hashlib.sha1(Path(phantom.__file__).read_bytes()).hexdigest()[:10]
    return f"{phantom.GENERATOR_VERSION}-{digest}"


def cache_path(size: int, seed: int = 0) -> Path:
    """The cache file of one phantom (keyed by :func:`cache_key`, size and seed)."""
    return cache_dir() / f"demo-{cache_key()}-{int(size)}-seed{int(seed)}.npz"


def _read_cache(path: Path, size: int):
    """The cached arrays, or None when absent, unreadable, stale or of the wrong shape."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["version"]) != cache_key():
                return None
            hu, labels = z["hu"], z["labels"]
            spacing = tuple(float(s) for s in z["spacing"])
            names = json.loads(str(z["names"]))
    except Exception:  # noqa: BLE001 - the cache is only a shortcut: anything wrong → regenerate
        return None
    shape = (size,) * 3
    if hu.shape != shape or labels.shape != shape or hu.dtype != np.float32 or labels.dtype != np.uint8:
        return None
    return hu, labels, spacing, {int(k): str(v) for k, v in names.items()}


def _write_cache(path: Path, hu, labels, spacing, names) -> bool:
    """Write the cache atomically; False if impossible (the cache is only a shortcut)."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, hu=hu, labels=labels, spacing=np.asarray(spacing, float),
                     version=np.array(cache_key()),
                     names=np.array(json.dumps({str(k): v for k, v in names.items()})))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, write, force=True)
        return True
    except (OSError, TagcastError):
        return False
