"""Edits of a label array as pure numpy/scipy functions: brush, islands, merge, relabel.

Every function works on a plain integer array (file label values, or the viewer's compact IDs —
the functions do not care) and changes it **in place**; it returns a :class:`LabelChange`: the
bounding box of the voxels that changed with that box's content before and after, or ``None``
when nothing changed.  The viewer uploads only that box to the GPU and keeps the change for
undo (:mod:`tagcast.viewer.editor`); the CLI (``tagcast islands`` / ``relabel``) just writes
the array.

Masking rules follow 3D Slicer's Segment editor ("editable area"): a brush may paint
``everywhere``, only where the labels are ``empty`` (0), or only ``over`` one chosen object;
an optional intensity range restricts it further to voxels whose image value lies inside.

>>> lab = np.zeros((5, 5, 5), np.uint8)
>>> mask = brush_mask(lab.shape, (2, 2, 2), radius_mm=1.0, spacing=(1, 1, 1))
>>> ch = paint(lab, mask, 4)
>>> int((lab == 4).sum()), ch.box
(7, (slice(1, 4, None), slice(1, 4, None), slice(1, 4, None)))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi
from tagcast.errors import TagcastError

EDITABLE = ("everywhere", "empty", "over")
CONNECTIVITY = (6, 26)
#: islands' default: 26, the neighbourhood grow from seeds floods with — a freshly grown organ
#: touches itself by edges and corners too, and at 6 it fell apart into crumbs
DEFAULT_CONNECTIVITY = 26
Box = tuple  # a tuple of slices with concrete start/stop, one per axis


@dataclass
class LabelChange:
    """What an edit did: ``labels[box]`` was ``before`` and is now ``after``."""

    box: Box
    before: np.ndarray
    after: np.ndarray

    @property
    def nbytes(self) -> int:
        return int(self.before.nbytes + self.after.nbytes)

    @property
    def voxels(self) -> int:
        """Number of voxels whose value changed."""
        return int(np.count_nonzero(self.before != self.after))


@dataclass
class BrushMask:
    """A brush footprint: ``mask`` (bool) covers ``labels[box]``."""

    box: Box
    mask: np.ndarray


# ---- boxes -------------------------------------------------------------------------------------
def bbox(mask: np.ndarray, offset: Box | None = None) -> Box | None:
    """Tight box (slices) of the True voxels of ``mask``, shifted by ``offset``'s starts."""
    sl = ndi.find_objects(np.asarray(mask, np.uint8))
    if not sl or sl[0] is None:
        return None
    if offset is None:
        return tuple(slice(s.start, s.stop) for s in sl[0])
    return tuple(slice(s.start + o.start, s.stop + o.start) for s, o in zip(sl[0], offset))


def union_box(a: Box | None, b: Box | None) -> Box | None:
    """The smallest box holding both boxes (None counts as empty)."""
    if a is None:
        return b
    if b is None:
        return a
    return tuple(slice(min(x.start, y.start), max(x.stop, y.stop)) for x, y in zip(a, b))


def _change(labels: np.ndarray, box: Box | None, before: np.ndarray | None) -> LabelChange | None:
    """The change inside ``box`` (``before`` = its old content), shrunk to the voxels that differ."""
    if box is None:
        return None
    after = labels[box]
    diff = before != after
    tight = bbox(diff, box)
    if tight is None:
        return None
    inner = tuple(slice(t.start - b.start, t.stop - b.start) for t, b in zip(tight, box))
    return LabelChange(tight, before[inner].copy(), after[inner].copy())


def _check_labels(labels: np.ndarray) -> np.ndarray:
    if not isinstance(labels, np.ndarray) or labels.dtype.kind not in "iu":
        raise TagcastError(f"labels must be an integer array, got "
                           f"{getattr(labels, 'dtype', type(labels).__name__)}")
    if labels.ndim not in (2, 3):
        raise TagcastError(f"labels must be 2D or 3D, got shape {labels.shape}")
    return labels


def _check_value(labels: np.ndarray, value, what: str = "value") -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TagcastError(f"{what} {value!r}: expected an integer label value")
    info = np.iinfo(labels.dtype)
    if not info.min <= int(value) <= info.max:
        raise TagcastError(f"{what} {value} does not fit the {labels.dtype} labels "
                           f"({info.min}..{info.max})")
    return int(value)


def _structure(ndim: int, connectivity: int) -> np.ndarray:
    if connectivity not in CONNECTIVITY and connectivity not in (4, 8):
        raise TagcastError(f"connectivity {connectivity!r}: use 6 (faces) or 26 (faces, edges "
                           "and corners)")
    full = connectivity in (26, 8)
    return ndi.generate_binary_structure(ndim, ndim if full else 1)


# ---- brush -------------------------------------------------------------------------------------
def brush_mask(shape, centre, *, radius_mm: float, spacing, plane_axis: int | None = None) -> BrushMask:
    """The voxels within ``radius_mm`` of voxel ``centre`` (millimetres through ``spacing``).

    Parameters
    ----------
    shape : tuple of int
        The label array's shape.
    centre : sequence of int
        The voxel under the mouse (inside ``shape``).
    radius_mm : float
        Brush radius in millimetres, ≥ 0; the centre voxel is always inside, however small.
    spacing : sequence of float
        Voxel size in mm per axis.
    plane_axis : int, optional
        A disc one voxel thick in the plane of that fixed axis (a slice view); None: a sphere
        (the 3D view).

    Returns
    -------
    BrushMask
        The footprint's box (clipped to the array) and a bool mask over it.

    >>> b = brush_mask((9, 9, 9), (4, 4, 4), radius_mm=2.0, spacing=(1, 1, 2), plane_axis=2)
    >>> b.box, int(b.mask.sum())
    ((slice(2, 7, None), slice(2, 7, None), slice(4, 5, None)), 13)
    """
    shape = tuple(int(n) for n in shape)
    spacing = np.asarray(spacing, float)[: len(shape)]
    r = float(radius_mm)
    if not np.isfinite(r) or r < 0:
        raise TagcastError(f"brush radius {radius_mm!r} mm: expected a number ≥ 0")
    if np.any(spacing <= 0):
        raise TagcastError(f"voxel spacing {tuple(spacing)} must be positive")
    c = np.asarray(centre, int)
    if c.shape != (len(shape),) or np.any(c < 0) or np.any(c >= shape):
        raise TagcastError(f"brush centre {tuple(c.tolist())} lies outside the volume {shape}")
    half = np.floor(r / spacing).astype(int)
    if plane_axis is not None:
        half[int(plane_axis)] = 0
    lo = np.maximum(c - half, 0)
    hi = np.minimum(c + half + 1, shape)
    box = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
    grids = np.ogrid[box]
    d2 = sum(((g - ci) * s) ** 2 for g, ci, s in zip(grids, c, spacing))
    mask = np.asarray(d2 <= r * r + 1e-9)
    mask = np.broadcast_to(mask, tuple(b - a for a, b in zip(lo, hi))).copy()
    mask[tuple(int(ci - a) for ci, a in zip(c, lo))] = True
    return BrushMask(box, mask)


def editable(block: np.ndarray, *, rule: str = "everywhere", over: int | None = None,
             image_block: np.ndarray | None = None, intensity_range=None) -> np.ndarray:
    """Bool mask of the voxels of ``block`` a brush may change (Slicer's "editable area").

    ``rule``: ``everywhere``; ``empty`` (label 0 only); ``over`` (only voxels of object ``over``).
    ``intensity_range`` ``(low, high)`` (with ``image_block``) keeps only voxels whose image
    value lies in [low, high].
    """
    if rule not in EDITABLE:
        raise TagcastError(f"editable area {rule!r}: use one of {', '.join(EDITABLE)}")
    if rule == "everywhere":
        ok = np.ones(block.shape, bool)
    elif rule == "empty":
        ok = block == 0
    else:
        if over is None:
            raise TagcastError("editable area 'over' needs the object to paint over")
        ok = block == over
    if intensity_range is not None:
        if image_block is None:
            raise TagcastError("an intensity range needs the image")
        lo, hi = (float(v) for v in intensity_range)
        if not lo <= hi:
            raise TagcastError(f"intensity range {lo:g}..{hi:g}: the low end must not exceed the high end")
        ok &= (image_block >= lo) & (image_block <= hi)
    return ok


def paint(labels: np.ndarray, brush: BrushMask, value: int, *, rule: str = "everywhere",
          over: int | None = None, image: np.ndarray | None = None, intensity_range=None,
          erase_only: int | None = None) -> LabelChange | None:
    """Apply one brush dab: set the editable voxels under ``brush`` to ``value`` (in place).

    Parameters
    ----------
    labels : ndarray of int
        Changed in place.
    brush : BrushMask
        From :func:`brush_mask`.
    value : int
        The value painted; 0 erases.
    rule, over, intensity_range
        The editable area (see :func:`editable`); ``image`` is the intensity volume on the
        labels' grid, needed with ``intensity_range``.
    erase_only : int, optional
        Only voxels of this value may change (Slicer erases the selected segment only).

    Returns
    -------
    LabelChange or None
        The tight box of the voxels that changed, with its content before and after.
    """
    labels = _check_labels(labels)
    value = _check_value(labels, value)
    box = brush.box
    block = labels[box]
    before = block.copy()
    ok = brush.mask & editable(block, rule=rule, over=over,
                               image_block=None if image is None else image[box],
                               intensity_range=intensity_range)
    if erase_only is not None:
        ok &= block == erase_only
    block[ok] = value
    return _change(labels, box, before)


def stroke_points(a, b) -> list[tuple[int, ...]]:
    """Voxels on the segment from ``a`` to ``b`` (inclusive), one per step of the longest axis —
    so a fast mouse drag leaves a continuous stroke, not separate dabs."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.max(np.abs(b - a))) if a.size else 0
    ts = np.linspace(0.0, 1.0, n + 1) if n else np.zeros(1)
    pts = np.rint(a[None, :] + ts[:, None] * (b - a)[None, :]).astype(int)
    out: list[tuple[int, ...]] = []
    for p in map(tuple, pts.tolist()):
        if not out or out[-1] != p:
            out.append(p)
    return out


# ---- islands -----------------------------------------------------------------------------------
def _object_box(labels: np.ndarray, value: int) -> Box | None:
    return bbox(labels == value)


def islands(labels: np.ndarray, value: int, *, connectivity: int = DEFAULT_CONNECTIVITY):
    """Connected pieces of object ``value``.

    Parameters
    ----------
    labels : ndarray of int (2D or 3D)
    value : int
    connectivity : {6, 26}
        6: pieces touch by faces; 26 (the default, as grow from seeds floods): also by edges
        and corners (4 / 8 in 2D).

    Returns
    -------
    box : tuple of slice or None
        The object's bounding box (None when it is absent).
    pieces : ndarray of int32 over ``labels[box]``
        0 outside the object, 1..n the pieces, largest first (ties in scan order).
    sizes : ndarray of int64
        Voxel counts of the pieces, descending.

    >>> lab = np.array([[1, 0, 1, 1], [0, 0, 0, 1]])
    >>> islands(lab, 1)[2].tolist(), islands(lab, 1, connectivity=26)[2].tolist()
    ([3, 1], [3, 1])
    """
    labels = _check_labels(labels)
    value = _check_value(labels, value)
    box = _object_box(labels, value)
    if box is None:
        return None, None, np.zeros(0, np.int64)
    piece, n = ndi.label(labels[box] == value, structure=_structure(labels.ndim, connectivity))
    sizes = np.bincount(piece.ravel(), minlength=n + 1)[1:]
    order = np.argsort(-sizes, kind="stable")               # largest first, ties by position
    rank = np.zeros(n + 1, np.int32)
    rank[order + 1] = np.arange(1, n + 1)
    return box, rank[piece], sizes[order]


def keep_largest_island(labels: np.ndarray, value: int, *, connectivity: int = DEFAULT_CONNECTIVITY,
                        found=None) -> LabelChange | None:
    """Every piece of ``value`` but the largest becomes 0.

    ``found``: what :func:`islands` returned for this array and value, if it was already
    computed (the viewer runs that part on a thread); the same for the functions below."""
    box, pieces, sizes = found or islands(labels, value, connectivity=connectivity)
    if box is None or len(sizes) < 2:
        return None
    before = labels[box].copy()
    labels[box][pieces > 1] = 0
    return _change(labels, box, before)


def remove_small_islands(labels: np.ndarray, value: int, min_voxels: int, *,
                         connectivity: int = DEFAULT_CONNECTIVITY, found=None) -> LabelChange | None:
    """Pieces of ``value`` with fewer than ``min_voxels`` voxels become 0."""
    min_voxels = _check_min_voxels(min_voxels)
    box, pieces, sizes = found or islands(labels, value, connectivity=connectivity)
    if box is None:
        return None
    small = np.concatenate([[False], sizes < min_voxels])
    if not small.any():
        return None
    before = labels[box].copy()
    labels[box][small[pieces]] = 0
    return _change(labels, box, before)


def piece_name(name: str, n: int) -> str:
    """The name of piece ``n`` (2, 3, …) of the object called ``name`` after a split: "NAME N",
    or "NAME piece N" when NAME ends in a digit — "label 2" became "label 2 2", "vertebrae_L5"
    "vertebrae_L5 2", which read as one doubled or longer number.

    >>> piece_name("liver", 2), piece_name("label 2", 2), piece_name("vertebrae_L5", 3)
    ('liver 2', 'label 2 piece 2', 'vertebrae_L5 piece 3')
    """
    return f"{name} piece {n}" if name[-1:].isdigit() else f"{name} {n}"


def split_islands(labels: np.ndarray, value: int, new_values, *, min_voxels: int = 0,
                  connectivity: int = DEFAULT_CONNECTIVITY, found=None) -> tuple[LabelChange | None, list[tuple[int, int]]]:
    """Split object ``value`` into its pieces: the largest keeps ``value``, the next ones take
    ``new_values`` in turn (largest first), pieces under ``min_voxels`` become 0.

    ``new_values`` is an iterable of unused label values (at least as many as pieces kept
    beyond the first).  Returns ``(change, [(new value, voxels), …])``.
    """
    min_voxels = _check_min_voxels(min_voxels)
    box, pieces, sizes = found or islands(labels, value, connectivity=connectivity)
    if box is None:
        return None, []
    kept = [i for i, s in enumerate(sizes) if s >= min_voxels]
    table = np.zeros(len(sizes) + 1, labels.dtype)
    made: list[tuple[int, int]] = []
    it = iter(new_values)
    for rank in kept:
        if rank == 0:
            table[1] = value
            continue
        try:
            nv = _check_value(labels, next(it), "new label value")
        except StopIteration:
            raise TagcastError(f"splitting object {value}: not enough new label values for "
                               f"{len(kept)} pieces") from None
        table[rank + 1] = nv
        made.append((nv, int(sizes[rank])))
    before = labels[box].copy()
    inside = pieces > 0
    labels[box][inside] = table[pieces[inside]]
    return _change(labels, box, before), made


def island_at(labels: np.ndarray, ijk, *, connectivity: int = DEFAULT_CONNECTIVITY) -> tuple[int, Box, np.ndarray] | None:
    """The piece under voxel ``ijk``: ``(value, box, mask over labels[box])``; None on background."""
    labels = _check_labels(labels)
    ijk = tuple(int(v) for v in ijk)
    value = int(labels[ijk])
    if value == 0:
        return None
    box, pieces, _ = islands(labels, value, connectivity=connectivity)
    local = tuple(i - s.start for i, s in zip(ijk, box))
    return value, box, pieces == pieces[local]


def keep_island_at(labels: np.ndarray, ijk, *, connectivity: int = DEFAULT_CONNECTIVITY) -> LabelChange | None:
    """Keep only the piece under ``ijk`` of its object: the object's other pieces become 0."""
    hit = island_at(labels, ijk, connectivity=connectivity)
    if hit is None:
        return None
    value, box, mask = hit
    before = labels[box].copy()
    labels[box][(before == value) & ~mask] = 0
    return _change(labels, box, before)


def remove_island_at(labels: np.ndarray, ijk, *, connectivity: int = DEFAULT_CONNECTIVITY) -> LabelChange | None:
    """The piece under ``ijk`` becomes 0."""
    hit = island_at(labels, ijk, connectivity=connectivity)
    if hit is None:
        return None
    _, box, mask = hit
    before = labels[box].copy()
    labels[box][mask] = 0
    return _change(labels, box, before)


def _check_min_voxels(n) -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 0:
        raise TagcastError(f"minimum island size {n!r}: expected a whole number of voxels ≥ 0")
    return int(n)


# ---- merge / relabel ---------------------------------------------------------------------------
def relabel(labels: np.ndarray, mapping: dict) -> LabelChange | None:
    """Replace values by ``mapping`` in place, all at once (so ``{1: 2, 2: 1}`` swaps).

    Parameters
    ----------
    labels : ndarray of int
    mapping : dict of int to int
        ``{old: new}``; new 0 deletes an object, several olds to one new merge them; values not
        in the mapping stay.

    Returns
    -------
    LabelChange or None

    >>> lab = np.array([[1, 2], [3, 2]])
    >>> _ = relabel(lab, {2: 1, 3: 0}); lab.tolist()
    [[1, 1], [0, 1]]
    """
    labels = _check_labels(labels)
    mapping = {_check_value(labels, o, "old value"): _check_value(labels, n, "new value")
               for o, n in dict(mapping).items()}
    mapping = {o: n for o, n in mapping.items() if o != n}
    if not mapping:
        return None
    olds = np.fromiter(mapping, labels.dtype, len(mapping))
    hit = np.isin(labels, olds)
    box = bbox(hit)
    if box is None:
        return None
    before = labels[box].copy()
    block = labels[box]
    sub = hit[box]
    order = np.argsort(olds)
    news = np.array([mapping[int(o)] for o in olds], labels.dtype)[order]
    block[sub] = news[np.searchsorted(olds[order], block[sub])]
    return _change(labels, box, before)


def merge(labels: np.ndarray, values, into: int) -> LabelChange | None:
    """Every voxel of ``values`` becomes ``into``."""
    return relabel(labels, {int(v): int(into) for v in values})


def parse_map(text: str) -> dict[int, int]:
    """``"OLD:NEW,OLD:NEW"`` → ``{old: new}``; TagcastError naming the bad item."""
    out: dict[int, int] = {}
    items = [t.strip() for t in str(text).split(",")]
    if not any(items):
        raise TagcastError("--map is empty; give OLD:NEW pairs such as 3:1,4:0")
    for item in items:
        parts = item.split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            old, new = int(parts[0]), int(parts[1])
        except ValueError:
            raise TagcastError(f"--map item {item!r}: expected OLD:NEW with two integers, "
                               "e.g. 3:1 (merge 3 into 1) or 4:0 (delete 4)") from None
        if old in out:
            raise TagcastError(f"--map maps {old} twice ({old}:{out[old]} and {item}); give each "
                               "old value once")
        out[old] = new
    return out
