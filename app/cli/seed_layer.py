"""The grow seeds a ``.seg.nrrd`` carries (its second layer of ``TagcastSeedsFor`` segments, see
:mod:`tagcast.io.seg_nrrd`) through the label commands: read on the labels' grid, their targets
moved along with the objects, written back into a ``.seg.nrrd`` OUT — or one warning line when
OUT's format cannot hold them.

A seed layer is sparse (strokes on a volume), so every step here works on its painted voxels
(``np.nonzero`` once), never a whole-volume pass per object.
"""

from __future__ import annotations

import sys

import numpy as np

from tagcast.errors import TagcastError
from tagcast.wording import count


def read_seed_layer(path, labels, kind: str):
    """The seed layer of label file ``path`` on the grid ``labels`` were read onto (canonical
    RAS+ order, as ``labels.ids``), or None when it holds none.  ``kind`` is OUT's format
    (:func:`tagcast.cli.options.check_output`): any but ``seg-nrrd`` cannot keep seeds, which
    one ``tagcast: warning:`` line says (what is lost, and the name that keeps them)."""
    from tagcast.io.geometry import to_canonical
    from tagcast.io.seg_nrrd import is_seg_nrrd_name, read_seeds

    if labels.ids.ndim != 3 or not is_seg_nrrd_name(path):
        return None
    found = read_seeds(path)
    if found is None:
        return None
    seeds, _ = to_canonical(*found)
    if seeds.shape != labels.ids.shape:
        raise TagcastError(f"the seed layer has shape {seeds.shape}, the labels "
                           f"{labels.ids.shape}; the file is inconsistent", path=path)
    if kind != "seg-nrrd":
        sys.stderr.write(f"tagcast: warning: {path} holds a seed layer ({describe(seed_counts(seeds))}); "
                         "only a .seg.nrrd output keeps seeds: the output is written without "
                         "them (name it .seg.nrrd to keep them)\n")
        return None
    return seeds


def seed_counts(seeds) -> dict[int, int]:
    """``{target: seed voxels}`` of a seed layer (-1 = background), targets in ascending order."""
    painted = np.asarray(seeds)[np.nonzero(seeds)]
    targets, counts = np.unique(painted, return_counts=True)
    return {int(t): int(c) for t, c in zip(targets, counts)}


def describe(counts: dict[int, int], names: dict | None = None) -> str:
    """``"7 seed voxels: 3 for 5 'liver', 4 for background"`` of :func:`seed_counts`."""
    from tagcast.io.seg_nrrd import BACKGROUND_SEED

    from tagcast.io.seed_codes import is_cut, marker_object

    names = names or {}
    parts = []
    cut = 0
    for target, n in counts.items():
        if target == BACKGROUND_SEED:
            parts.append(f"{n} for background")
        elif target < BACKGROUND_SEED:       # a marker: voxels cut from / added to an object
            obj = marker_object(target)
            name = names.get(obj)
            how = "cut from" if is_cut(target) else "added to"
            parts.append(f"{count(n, 'voxel')} {how} {obj}" + (f" '{name}'" if name else ""))
            cut += n
        else:
            name = names.get(target)
            parts.append(f"{n} for {target}" + (f" '{name}'" if name else ""))
    total = sum(counts.values()) - cut
    return f"{count(total, 'seed voxel')}: " + ", ".join(parts)


def retarget(seeds, mapping: dict[int, int]) -> dict[int, int]:
    """Move seed targets in place along ``mapping`` ``{old value: new value}`` (relabel's map):
    seeds of a merged object grow the object it went into, of a renumbered one its new value;
    seeds of a deleted object (new value 0) go.  Background seeds stay.  Returns
    ``{deleted value: seed voxels removed}``."""
    if seeds is None or not mapping:
        return {}
    where = np.nonzero(seeds)
    targets = seeds[where]
    moved = targets.copy()
    removed = {}
    from tagcast.io.seed_codes import cut_marker, kept_marker

    for old, new in mapping.items():
        hit = targets == old
        moved[hit] = new
        if new == 0 and hit.any():
            removed[old] = int(hit.sum())
        # the voxels marked cut from or added to the object follow it, or go with it
        moved[targets == cut_marker(old)] = cut_marker(new) if new else 0
        moved[targets == kept_marker(old)] = kept_marker(new) if new else 0
    seeds[where] = moved
    return removed


def follow_pieces(seeds, labels, pieces: dict[int, list[int]], gone: set[int]) -> dict[int, int]:
    """Seed targets after islands split objects: ``pieces`` ``{value: [new piece values]}``.

    A seed of an object lying on one of its new pieces now grows that piece (so a re-grow from
    these seeds gives the same pieces back); other seeds of a surviving object stay its own.
    Seeds of the objects in ``gone`` (every piece under ``--min-voxels``) go.  ``labels`` are
    the split labels on the seeds' grid.  Returns ``{gone value: seed voxels removed}``."""
    if seeds is None:
        return {}
    where = np.nonzero(seeds)
    targets = seeds[where]
    moved = targets.copy()
    under = np.asarray(labels)[where]
    from tagcast.io.seed_codes import cut_marker, kept_marker

    for value, news in pieces.items():
        if news:
            hit = (targets == value) & np.isin(under, news)
            moved[hit] = under[hit]
            added = (targets == kept_marker(value)) & np.isin(under, news)   # added to the piece
            moved[added] = kept_marker(under[added].astype(np.int64))

    removed = {}
    for value in gone:
        hit = targets == value
        if hit.any():
            moved[hit] = 0
            removed[value] = int(hit.sum())
        moved[np.isin(targets, [cut_marker(value), kept_marker(value)])] = 0   # its markers too
    seeds[where] = moved
    return removed
