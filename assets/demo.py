"""The embedded demo: the procedural torso phantom as a Volume + LabelVolume + LookupTable.

``load_demo()`` is what ``tagcast`` with no arguments shows.  Generating the phantom takes about a
second at 192³ on a slow machine, so the arrays are cached per (generator version, size, seed) as
an uncompressed ``.npz`` (keyed by :func:`cache_key`) in the user cache folder (``$XDG_CACHE_HOME/tagcast`` or
``~/.cache/tagcast``; ``$TAGCAST_CACHE_DIR`` overrides it).  The cache file is written to a
temporary name and renamed, so a crash never leaves a half-written file behind; an unreadable
or stale cache file is regenerated, and an unwritable cache folder just means no cache.

The LUT presets live beside this module as JSON in our LUT format (:mod:`app.lut_files`):
``demo_lut.json`` (the phantom's organs), ``figure17_lut.json`` (the paper's Figure 17 table) and
``totalseg_names.json`` (TotalSegmentator "total" task class names; their colours are rules in
:func:`totalseg_colour`).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from tagcast.io.atomic import atomic_write
from tagcast.errors import TagcastError
from tagcast.model.labels import LabelVolume, labels_from_array
from tagcast.model.lut import LookupTable, LutEntry, default_colour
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

# ---------------------------------------------------------------------------------------------
# LUT presets
# ---------------------------------------------------------------------------------------------
def _preset(filename: str) -> LookupTable:
    with open(ASSETS / filename, encoding="utf-8") as f:
        return LookupTable.from_dict(json.load(f))


def demo_lut() -> LookupTable:
    """The demo phantom's LUT: named organs; skin and fat faint, bone opaque, organs in between."""
    return _preset("demo_lut.json")


def figure17_lut() -> LookupTable:
    """The paper's Figure 17 texture-assignment table: IDs 1–5, RGB/255, alphas 0.2–0.7."""
    return _preset("figure17_lut.json")


def totalseg_names() -> dict[int, str]:
    """TotalSegmentator v2 "total" task class names, label value → name (1..117)."""
    with open(ASSETS / "totalseg_names.json", encoding="utf-8") as f:
        return {int(k): str(v) for k, v in json.load(f)["names"].items()}


# (name prefix or substring, RGBA): the first rule whose pattern occurs in the class name wins.
# Bones ivory and nearly opaque, arteries red, veins blue, lungs faint blue, muscles faint red,
# solid organs in their textbook colours at mid opacity.
_TOTALSEG_RULES: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
    ("kidney_cyst", (0.95, 0.92, 0.55, 0.6)),
    ("kidney", (0.84, 0.50, 0.24, 0.55)),
    ("spleen", (0.60, 0.24, 0.55, 0.5)),
    ("gallbladder", (0.35, 0.66, 0.26, 0.55)),
    ("liver", (0.64, 0.30, 0.19, 0.45)),
    ("stomach", (0.90, 0.72, 0.50, 0.4)),
    ("pancreas", (0.95, 0.80, 0.42, 0.5)),
    ("adrenal", (0.96, 0.62, 0.30, 0.6)),
    ("lung_", (0.55, 0.74, 0.95, 0.12)),
    ("esophagus", (0.86, 0.56, 0.55, 0.5)),
    ("trachea", (0.40, 0.86, 0.90, 0.5)),
    ("thyroid", (0.76, 0.44, 0.62, 0.55)),
    ("small_bowel", (0.95, 0.70, 0.60, 0.35)),
    ("duodenum", (0.90, 0.64, 0.48, 0.4)),
    ("colon", (0.80, 0.60, 0.38, 0.35)),
    ("urinary_bladder", (0.95, 0.90, 0.40, 0.45)),
    ("prostate", (0.80, 0.50, 0.66, 0.5)),
    ("costal_cartilage", (0.70, 0.86, 0.90, 0.6)),
    ("spinal_cord", (0.96, 0.86, 0.45, 0.7)),
    ("heart", (0.86, 0.20, 0.22, 0.5)),
    ("atrial_appendage", (0.80, 0.30, 0.36, 0.5)),
    ("pulmonary_vein", (0.62, 0.30, 0.75, 0.6)),
    ("vein", (0.22, 0.36, 0.86, 0.6)),
    ("vena", (0.22, 0.36, 0.86, 0.6)),
    ("aorta", (0.92, 0.16, 0.16, 0.65)),
    ("artery", (0.92, 0.22, 0.20, 0.65)),
    ("brachiocephalic_trunk", (0.92, 0.22, 0.20, 0.65)),
    ("gluteus", (0.74, 0.30, 0.26, 0.2)),
    ("autochthon", (0.72, 0.28, 0.24, 0.2)),
    ("iliopsoas", (0.78, 0.32, 0.28, 0.2)),
    ("brain", (0.95, 0.76, 0.76, 0.4)),
    ("vertebrae", (0.97, 0.94, 0.84, 0.9)),
    ("sacrum", (0.95, 0.92, 0.80, 0.9)),
    ("rib_", (0.96, 0.93, 0.82, 0.9)),
    ("sternum", (0.93, 0.90, 0.80, 0.9)),
    ("", (0.94, 0.90, 0.78, 0.9)),  # remaining classes are bones: skull, humerus, femur, hip, ...
)


def totalseg_colour(name: str, value: int = 0) -> tuple[float, float, float, float]:
    """Anatomical RGBA for a TotalSegmentator class name.

    Paired structures differ slightly (right a little lighter than left) and neighbouring
    vertebrae / ribs alternate in brightness so that adjacent bones stay distinguishable.
    """
    for pattern, rgba in _TOTALSEG_RULES:
        if pattern in name:
            break
    r, g, b, a = rgba
    shade = 1.0
    if name.endswith("_right"):
        shade = 1.06
    if name.startswith(("vertebrae", "rib_")) and value % 2:
        shade *= 0.9
    if name.startswith("lung_"):   # lobes: alternate the blue a little
        shade *= (0.88, 1.0, 1.08)[value % 3]
    return (min(r * shade, 1.0), min(g * shade, 1.0), min(b * shade, 1.0), a)


def totalseg_lut(values=None) -> LookupTable:
    """A LUT for TotalSegmentator "total" labels with their names and anatomical colours.

    ``values``: the label values to include (e.g. ``LabelVolume.values``; 0 is skipped);
    ``None`` gives all 117 classes.  Values outside the class map get "label N" and a default colour.

    >>> lut = totalseg_lut([0, 1, 5])
    >>> sorted(lut.entries), lut.entry(5).name
    ([1, 5], 'liver')
    """
    names = totalseg_names()
    if values is None:
        values = sorted(names)
    lut = LookupTable(name="TotalSegmentator total")
    for v in np.asarray(values).ravel().tolist():
        v = int(v)
        if v == 0:
            continue
        if v in names:
            lut.entries[v] = LutEntry(v, names[v], totalseg_colour(names[v], v))
        else:
            lut.entries[v] = LutEntry(v, f"label {v}", default_colour(v))
    return lut
