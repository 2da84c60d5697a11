"""The statistics table of a loaded segmentation — one rule for ``tagcast stats``,
``tagcast.object_stats`` and the viewer's Stats table: every object of the value table is a row,
an object without voxels (a ``.seg.nrrd``'s empty segment, a New object not grown yet, one whose
voxels an edit moved away) as 0 voxels / 0 mL / 0 mm² with blank intensities; a deleted or
merged object's slot (:func:`tagcast.model.labels.unused`) is no object and no row."""

from __future__ import annotations

from dataclasses import replace

from tagcast.model.labels import LabelVolume, unused


def object_ids(labels: LabelVolume) -> list[int]:
    """The compact IDs of the objects of ``labels`` (every value of its table but 0 and the
    unused slots), ascending."""
    gone = unused(labels)
    return [i for i in range(1, labels.n_ids) if int(labels.values[i]) not in gone]


def label_stats(labels: LabelVolume, image=None, *, surface: bool = True) -> list:
    """:func:`tagcast.segmentation.editing.object_stats` rows of every object of ``labels``
    (file values, its spacing; ``image`` an array on its grid or None), empty objects included.
    Measured on the compact IDs (8/16-bit: one histogram pass), then named by file value."""
    from tagcast.segmentation.editing import object_stats

    rows = object_stats(labels.ids, image, spacing=labels.spacing, surface=surface,
                        values=object_ids(labels))
    # an unused slot has no voxels (so no row of its own) and is not in values=: no row
    return [replace(r, value=int(labels.values[r.value])) for r in rows]
