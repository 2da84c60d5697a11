"""The values of a seed layer — the viewer's grow seeds and the records it keeps beside them —
one integer per voxel, shared by the viewer, ``.seg.nrrd`` files, ``tagcast grow`` and the API.

* ``0``: nothing;
* ``V > 0``: a seed of object V ("this voxel is V", and V grows from it);
* ``-1`` (:data:`BACKGROUND_SEED`): a background seed;
* ``-2V`` (:func:`cut_marker`): the voxel was cut from accepted object V after its Accept —
  no later Grow gives it back to V;
* ``-2V - 1`` (:func:`kept_marker`): the voxel was added to accepted object V after its Accept
  (paint, Threshold, Margin…) — it stays V through later Grows (kept as it is: no object grows
  into it, nor from it).

Both markers are records, not seeds: they are not drawn, counted or cleared as seeds.  One value
per voxel: a voxel is a seed, a cut or an addition, whichever the user's newest word made it.
The interleaving keeps every code apart for every object value (an ``int16`` layer holds the
markers of objects up to 16 383; the viewer widens the layer beyond).

Until session 8 a cut from V was coded ``-1 - V`` (no kept markers): :func:`from_first_codes`
reads a layer written so (an autosave from then).  Files never held these codes: a ``.seg.nrrd``
names each record by its segment's tag (``cut-from-V``, ``kept-for-V``).
"""

from __future__ import annotations

import numpy as np

BACKGROUND_SEED = -1
#: the code scheme of this module (autosave manifests record it; 1: the first, cuts -1-V only)
CODES = 2


def cut_marker(value):
    """The code of a voxel cut from object ``value`` (scalar or array) since its Accept."""
    return -2 * _wide(value)


def kept_marker(value):
    """The code of a voxel added to object ``value`` (scalar or array) since its Accept."""
    return -2 * _wide(value) - 1


def _wide(value):
    """``value`` as a Python int, or an int64 array (a code never overflows the caller's type)."""
    return np.asarray(value, np.int64) if np.ndim(value) else int(value)


def is_marker(seeds):
    """Where seed-layer values are records (cut or kept markers), not seeds."""
    return np.asarray(seeds) < BACKGROUND_SEED


def is_cut(seeds):
    """Where seed-layer values are cut markers."""
    s = np.asarray(seeds)
    return (s < BACKGROUND_SEED) & (s % 2 == 0)


def is_kept(seeds):
    """Where seed-layer values are kept markers (voxels added since an Accept)."""
    s = np.asarray(seeds)
    return (s < BACKGROUND_SEED) & (s % 2 != 0)


def marker_object(markers):
    """The object a cut or kept marker (or array of them) records."""
    return (-np.asarray(markers, np.int64)) // 2 if np.ndim(markers) else (-int(markers)) // 2


def is_seed(seeds):
    """Where seed-layer values are seeds (an object's or the background's)."""
    s = np.asarray(seeds)
    return (s != 0) & (s >= BACKGROUND_SEED)


def from_first_codes(seeds: np.ndarray) -> np.ndarray:
    """A seed layer written with the first codes (cut from V = ``-1 - V``) in these codes (the
    same array when it has no cuts; else a copy, widened when a code needs it)."""
    at = np.flatnonzero(seeds < BACKGROUND_SEED)
    if not at.size:
        return seeds
    codes = cut_marker(BACKGROUND_SEED - seeds.reshape(-1)[at].astype(np.int64))
    dtype = seeds.dtype if int(codes.min()) >= np.iinfo(seeds.dtype).min else np.int64
    out = seeds.astype(dtype)
    out.reshape(-1)[at] = codes
    return out


def grow_records(seeds: np.ndarray, *, cuts_barred: bool = False):
    """(seeds, keep-out mask or None, (flat indices, values) to write back) for a fresh grow of
    every object from a seed layer (``tagcast grow --seeds``, ``tagcast.grow``): the markers are
    no seeds and no object grows into their voxels; afterwards a voxel added to V since its
    Accept is V again (:func:`put_back`), one cut from V stays 0 — as the viewer keeps both
    when it re-grows V.  With ``cuts_barred`` (a grow method that honours a barrier) only the
    added voxels are kept out: the cut ones are the grower's ``barrier`` (:func:`grow_barrier`),
    barred for V alone — another object or the background may take them, as in the viewer."""
    at = np.flatnonzero(seeds < BACKGROUND_SEED)
    if not at.size:
        return seeds, None, (at, np.zeros(0, np.int64))
    codes = seeds.reshape(-1)[at].astype(np.int64)
    kept = codes % 2 != 0
    out = seeds.copy()
    out.reshape(-1)[at] = 0
    out_of_grow = at[kept] if cuts_barred else at
    mask = None
    if out_of_grow.size:
        mask = np.ones(seeds.shape, bool)
        mask.reshape(-1)[out_of_grow] = False
    return out, mask, (at[kept], marker_object(codes[kept]))


def grow_barrier(seeds: np.ndarray) -> np.ndarray | None:
    """The grower's ``barrier`` of a seed layer: per voxel the object it is marked cut from
    since that object's Accept (0 elsewhere), in a dtype that holds it; None without cuts."""
    at = np.flatnonzero(seeds < BACKGROUND_SEED)
    codes = seeds.reshape(-1)[at].astype(np.int64)
    at = at[codes % 2 == 0]
    if not at.size:
        return None
    objects = marker_object(seeds.reshape(-1)[at].astype(np.int64))
    out = np.zeros(seeds.shape, np.int64 if int(objects.max()) >= 2**31 else np.int32)
    out.reshape(-1)[at] = objects
    return out


def put_back(result: np.ndarray, back) -> np.ndarray:
    """``result`` with :func:`grow_records`' added voxels their objects again (in place)."""
    at, values = back
    if at.size:
        result.reshape(-1)[at] = values
    return result
