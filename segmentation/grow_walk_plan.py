"""What an ``"adaptive-walk"`` re-grow must solve again (:mod:`.grow_walk`): the band, and the
labels whose systems changed since the last walk.

Why it is exact: label v's unknowns are the band voxels within ``width + 1`` of it, inside its
box (its bounding box grown by ``width + 1``); the band at a voxel depends on the labels within
``width`` of it and on its own fixed flag, and an unknown's row on its face neighbours' labels
and the intensity.  So v's system depends on nothing outside its box grown by ``width + 2``.
Where v's box is the same and no changed label or fixed voxel lies within ``width + 2`` of it
(the *zone*: the changed voxels grown by ``width + 2``), the system is the same, and so is its
solution (the solver is deterministic): it is kept, and a re-grow gives what a full walk gives,
voxel for voxel.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi


def dilated(mask, by):
    """``mask`` grown by ``by`` voxels (chessboard), nothing beyond its edges: what
    ``binary_dilation`` with a full 3×3×3 structure and ``iterations=by`` gives, as three 1D
    running maxima (the cube is separable) — a pass per axis instead of ``by`` passes of 27
    neighbours (the walk's fixed cost on small crops, docs/grow.md)."""
    out = np.asarray(mask, bool).view(np.uint8)
    if by < 1:
        return out.astype(bool)
    for axis in range(out.ndim):
        out = ndi.maximum_filter1d(out, 2 * int(by) + 1, axis=axis, mode="constant", cval=0)
    return out.view(bool)


def boundary_band(labels, width, skip=None):
    """Voxels within ``width`` voxels (chessboard) of a face between two different labels
    (faces that touch label ``skip`` left out, if given)."""
    edge = np.zeros(labels.shape, bool)
    for axis in range(labels.ndim):
        lo = [slice(None)] * labels.ndim
        hi = [slice(None)] * labels.ndim
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        a, b = labels[tuple(lo)], labels[tuple(hi)]
        differ = a != b
        if skip is not None:
            differ &= (a != skip) & (b != skip)
        edge[tuple(lo)] |= differ
        edge[tuple(hi)] |= differ
    return dilated(edge, int(width) - 1) if width > 1 else edge


def grown(box, by, shape):
    """``box`` (slices) grown by ``by`` voxels on every side, clipped to ``shape``."""
    return tuple(slice(max(s.start - by, 0), min(s.stop + by, n)) for s, n in zip(box, shape))


def within(inner, outer):
    """``inner`` (slices, absolute) as slices relative to ``outer``."""
    return tuple(slice(i.start - o.start, i.stop - o.start) for i, o in zip(inner, outer))


def _bbox(mask):
    """Bounding box (slices) of ``mask``'s set voxels, or None."""
    if not mask.any():
        return None
    out = []
    for axis in range(mask.ndim):
        hit = np.flatnonzero(mask.any(axis=tuple(a for a in range(mask.ndim) if a != axis)))
        out.append(slice(int(hit[0]), int(hit[-1]) + 1))
    return tuple(out)


def _band(labels, fixed, width, skip, box=None):
    """:func:`boundary_band` less fixed and unlabelled voxels, on ``box`` (None: everywhere);
    exact there (computed on ``box`` grown by ``width``, all ``box``'s voxels can see)."""
    if box is None:
        return boundary_band(labels, width, skip) & ~fixed & (labels >= 0)
    wide = grown(box, int(width), labels.shape)
    sub = within(box, wide)
    lab = labels[wide]
    return boundary_band(lab, width, skip)[sub] & ~fixed[box] & (lab[sub] >= 0)


class Solved:
    """One label's solution: its box, its unknowns (flat indices of the volume) and their
    probabilities (none where the label has no unknowns)."""

    def __init__(self, box, at=None, prob=None):
        self.box = box
        self.at = np.zeros(0, np.int64) if at is None else at
        self.prob = np.zeros(0) if prob is None else prob


class WalkMemo:
    """What the last :func:`.grow_walk.refine_band` solved, so the next one solves only the
    labels whose systems changed: the flood labels and fixed voxels it walked, its band, and
    each label's :class:`Solved`.  Pass the same memo to each call of one grower (same image);
    a call with another shape, other constants or another intensity array starts afresh."""

    def __init__(self):
        self.key = self.intensity = self.labels = self.fixed = self.band = self.barred = None
        self.solved = {}
        self.systems = 0     # label systems the last call solved (what a test counts)

    def fits(self, key, intensity) -> bool:
        """Whether a call with these constants and this intensity array may use the memo."""
        return self.labels is not None and self.key == key and self.intensity is intensity


def _zone(labels, fixed, memo, width, barred=None):
    """Where the last walk may no longer hold: ``(changed box, zone box, zone)`` — the voxels
    within ``width + 2`` of a changed label, fixed voxel or barred label, on the zone's box — or
    None where nothing changed.  (A voxel barred for v is in v's box if it is one of v's
    unknowns at all, so a change of it reaches v's box and v is solved again.)"""
    changed = labels != memo.labels
    changed |= fixed != memo.fixed
    if barred is not None or memo.barred is not None:
        changed |= (-1 if barred is None else barred) != (-1 if memo.barred is None
                                                           else memo.barred)
    box = _bbox(changed)
    if box is None:
        return None
    zbox = grown(box, int(width) + 2, labels.shape)
    zone = dilated(changed[zbox], int(width) + 2)
    return box, zbox, zone


def _reached(box, zbox, zone):
    """Whether the zone has a voxel in ``box``."""
    meet = tuple(slice(max(b.start, z.start), min(b.stop, z.stop)) for b, z in zip(box, zbox))
    if any(s.start >= s.stop for s in meet):
        return False
    return bool(zone[within(meet, zbox)].any())


def plan_walk(labels, fixed, memo, key, intensity, width, skip, barred=None):
    """``(band, work, kept)``: the band; the labels to solve (label -> box); and the labels
    whose last solution still holds (label -> :class:`Solved`) — none on a first walk
    (``barred``: per voxel the label index barred from it, -1 none, or None)."""
    shape = labels.shape
    fresh = memo is None or not memo.fits(key, intensity)
    zone = None if fresh else _zone(labels, fixed, memo, width, barred)
    if fresh:
        band = _band(labels, fixed, width, skip)
    elif zone is None:
        return memo.band, {}, dict(memo.solved)
    else:
        band = memo.band.copy()
        near = grown(zone[0], int(width), shape)   # where the band itself may differ
        band[near] = _band(labels, fixed, width, skip, near)
    work, kept = {}, {}
    for value, box in enumerate(ndi.find_objects(labels + 1)):
        if box is None:
            continue
        box = grown(box, int(width) + 1, shape)    # the label's unknowns lie within width + 1
        last = None if fresh else memo.solved.get(value)
        if last is not None and last.box == box and not _reached(
                grown(box, 1, shape), zone[1], zone[2]):
            kept[value] = last
        else:
            work[value] = box
    return band, work, kept
