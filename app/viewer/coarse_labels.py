"""Labels shown at a coarser level than the labels file they came from, without the brick cache.

A saved scene whose image is an OME-Zarr and whose labels are a full-resolution file (its
``.seg.nrrd``), opened where level 0 does not fit the GPU budget, shows level L > 0 of both
(:func:`tagcast.scene_open.open_zarr_with_labels`).  An edit there would change level L only:
a scene is saved on the full grid (:func:`tagcast.scene_file.coarse_level_refusal`) and the
image does not take level-L labels back, so the work could not be kept.  :func:`refusal` says
so before the first stroke (the editor's ``check_editable`` and the Edit tab's notice use it
through :func:`tagcast.viewer.fine_levels.edit_refusal`).  An OME-Zarr's own label image shown
at level L is not refused here: its levels are stored in the image ('--no-brick-cache' edits
one on purpose).
"""

from __future__ import annotations

import math
import os


def coarse_level(labels) -> int:
    """The OME-Zarr level ``labels`` are shown at when they came from a labels FILE of the
    finer grid (a scene's ``.seg.nrrd``); 0 otherwise (level 0, new labels, a label image)."""
    if labels is None:
        return 0
    level = int((getattr(labels, "metadata", None) or {}).get("zarr_level", 0) or 0)
    path = getattr(labels, "path", None)
    if level <= 0 or not path or os.path.isdir(str(path)):
        return 0
    return level


def refusal(state) -> str | None:
    """Why the editor must not change the state's labels (one line), or None where it may."""
    labels = state.labels
    level = coarse_level(labels)
    if level == 0 or state.volume is None:
        return None
    from tagcast.model.pyramid import texture_bytes

    here = tuple(int(n) for n in labels.ids.shape[:3])
    levels = (state.volume.metadata or {}).get("zarr_levels")
    full = tuple(int(n) for n in levels[0]) if levels else tuple(n << level for n in here)
    need_mb = math.ceil(texture_bytes(full, ids_dtype=labels.ids.dtype, normals=True) / 2 ** 20)
    name = os.path.basename(str(labels.path))
    image = os.path.basename(str(getattr(state.volume, "path", None) or "IMAGE.ome.zarr"))
    return (f"editing is off in this view: its labels are level {level} ({_fmt(here)}) of the "
            f"{_fmt(full)} labels file {name}, and an edit would stay on that coarse grid, which "
            "the scene cannot save; wait until the view has refined to level 0, or, where level 0 "
            f"does not fit the GPU budget, open the scene again with --gpu-budget {need_mb} or "
            f"more, or put the labels into an OME-Zarr ('tagcast convert {image} --labels {name} "
            "-o NEW.ome.zarr', then 'tagcast view NEW.ome.zarr') and edit level-0 boxes of it "
            "with 'Edit region here' (Edit tab)")


def _fmt(shape) -> str:
    return "×".join(str(n) for n in shape)
