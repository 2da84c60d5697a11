"""The viewer's side of coarse-first refinement (:mod:`tagcast.renderer.refine`).

:func:`open_scene` reads what ``tagcast view FILE [--labels L] [--gpu-budget MB]`` shows first:

* a multiscale OME-Zarr whose full resolution does not fit the GPU budget: its coarsest quick
  level at once, plus a :class:`~tagcast.renderer.refine.Refinement` that the frame pumps
  (:func:`step`) until the renderer holds the finest level that fits; then :func:`adopt` makes
  that level the state's volume (slices, picking, editing all see it);
* anything else that does not fit: the finest pyramid level that does (as ``tagcast render``);
* what fits: the file as today (the same path, the same picture).

The budget is decided before the window exists, so it follows the llvmpipe rule (a share of
the RAM available, capped for an OME-Zarr: :mod:`tagcast.renderer.budget`) unless
``--gpu-budget`` says otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tagcast.errors import TagcastError


@dataclass
class OpenedScene:
    """What :func:`open_scene` read: the first level to show and, if any, its refinement."""

    volume: object
    labels: object
    refinement: object = None
    note: str = ""          # one line for the status (the level shown when it is not level 0)
    indicator: str = ""     # the 3D view's level indicator for a fixed coarser level


def open_scene(path, labels_path=None, *, budget_mb: float | None = None,
               quick_voxels: int | None = None) -> OpenedScene:
    """Read ``path`` (and labels) for the viewer within the GPU budget (see the module doc).

    ``quick_voxels``: the most voxels of the level shown first (default
    :data:`tagcast.renderer.refine.QUICK_VOXELS`)."""
    from tagcast.io import load_labels, load_volume
    from tagcast.io.load import check_path, detect_format
    from tagcast.renderer.budget import budget_bytes

    # an OME-Zarr's stored levels are used only with its own (or zarr) labels: labels in another
    # format exist at full resolution only, so the pair is opened as a single-resolution one
    if detect_format(check_path(path)) == "zarr" and _labels_are_zarr(labels_path):
        budget = budget_bytes(None, budget_mb, multiscale=True)
        return _open_zarr(path, labels_path, budget, quick_voxels)
    vol = load_volume(path)
    labels = load_labels(labels_path, like=vol) if labels_path else None
    return scene_for_volume(vol, labels, budget_mb=budget_mb)


def scene_for_volume(vol, labels=None, *, budget_mb: float | None = None) -> OpenedScene:
    """A single-resolution volume (and labels) already read, at the finest pyramid level that
    fits the GPU budget; the very same objects when it fits (the picture of today's path)."""
    from tagcast.io.pyramid_cache import default_cache
    from tagcast.model.pyramid import fit_to_budget
    from tagcast.renderer.budget import budget_bytes

    budget = budget_bytes(None, budget_mb)
    # a coarser level of the file comes from the pyramid cache (copy-on-write: edits stay here)
    vol, labels, info = fit_to_budget(vol, labels, budget_bytes=budget, normals=labels is not None,
                                      cache=default_cache(), writable=True)
    note = indicator = ""
    if info["level"] > 0:
        note = (f"level {info['level']} ({'×'.join(map(str, info['level_shape']))}): full resolution "
                f"needs {info['full_texture_mb']:.0f} MB of GPU textures, the budget is "
                f"{info['gpu_budget_mb']:.0f} MB (--gpu-budget)")
        indicator = f"level {info['level']} (the finest that fits the GPU budget)"
    return OpenedScene(vol, labels, None, note, indicator)


def _open_zarr(path, labels_path, budget: int, quick_voxels=None) -> OpenedScene:
    from tagcast.io import load_labels, load_volume
    from tagcast.io.zarr_io import labels_path as zarr_labels
    from tagcast.io.zarr_io import level_shapes_and_affines
    from tagcast.renderer.refine import QUICK_VOXELS, Refinement, plan_refinement

    if labels_path is None:
        labels_path = zarr_labels(path)
    levels = level_shapes_and_affines(path)
    quick = QUICK_VOXELS if quick_voxels is None else quick_voxels
    ids_dtype = np.uint8 if labels_path is not None else None
    while True:   # planned with 1-byte IDs; again with 2 when the labels turn out to need them
        plan = plan_refinement([s for s, _ in levels], budget, ids_dtype=ids_dtype, quick_voxels=quick)
        _report_step(path, 0)
        vol = load_volume(path, level=plan.coarse)
        _report_step(path, 1 if labels_path is not None else 2)
        labels = load_labels(labels_path, like=vol, level=plan.coarse) if labels_path is not None else None
        _report_step(path, 2)
        if labels is None or ids_dtype == np.uint16 or _n_label_values(labels, labels_path) <= 256:
            break
        ids_dtype = np.uint16
    # refinement writes the file's blocks where they lie: only when reading did not reorient
    same_grid = (tuple(vol.data.shape) == levels[plan.coarse][0]
                 and np.allclose(vol.affine, levels[plan.coarse][1]))
    if plan.refines and same_grid:
        return OpenedScene(vol, labels, Refinement(path, labels_path, plan, vol, labels))
    if plan.refines:   # reading reoriented the grid: the target level, read whole
        vol = load_volume(path, level=plan.target)
        _report_step(path, 2)
        labels = load_labels(labels_path, like=vol, level=plan.target) if labels_path is not None else None
    note = indicator = ""
    if plan.target > 0:
        indicator = f"level {plan.target} of 0-{len(levels) - 1} (the finest that fits the GPU budget)"
        note = f"{indicator}; raise --gpu-budget for more detail"
    return OpenedScene(vol, labels, None, note, indicator)


def _report_step(path, done: int, total: int = 2) -> None:
    """Tell the reading-progress hook, if any, how far the zarr open got (image, labels): zarr
    levels are read without progress of their own, and the File tab's Cancel is honoured here."""
    from tagcast.io.progress import current_hook

    hook = current_hook()
    if hook is not None:
        hook(str(path), done, total)


def _n_label_values(labels, labels_path) -> int:
    """How many compact IDs the target level may need: the coarse level's values and those the
    label image's metadata lists (what the refinement compacts with)."""
    from tagcast.io.zarr_io import open_image
    from tagcast.renderer.refine import label_values

    return len(label_values(labels.values, open_image(labels_path)[1].get("image_label")))


def _labels_are_zarr(labels_path) -> bool:
    """No labels given (the image's own are used), or a zarr label image."""
    if labels_path is None:
        return True
    from tagcast.io.zarr_io import is_zarr_folder

    return is_zarr_folder(labels_path)


def adopt(state, refinement) -> None:
    """Make the refined target level the state's volume and labels (the renderer holds it
    already); the crosshair keeps its place, the LUT gets rows for values new at this level."""
    from tagcast.model.lut import LookupTable

    old = np.array(state.volume.data.shape[:3], float)
    new = np.array(refinement.volume.data.shape[:3])
    cursor = np.asarray(state.cursor, float)
    state.cursor = np.minimum(((cursor + 0.5) * new / old).astype(int), new - 1)
    state.volume = refinement.volume
    state.labels = refinement.labels
    if state.labels is not None:
        missing = [int(v) for v in state.labels.values[1:] if int(v) not in state.lut.entries]
        if missing:
            state.lut.entries.update(LookupTable.for_values(missing).entries)
            state.lut.revision += 1
    state.volume_revision += 1
    state.labels_changed(None)


def take_opened(frame) -> None:
    """Hand a scene the File tab opened (``state.opened_scene``) to the frame: its refinement
    replaces the one running (whose reader is stopped and joined), its level indicator the old."""
    st = frame.state
    opened, st.opened_scene = st.opened_scene, None
    if opened is None or opened.volume is not st.volume:
        return          # nothing new, or already replaced by another scene
    old = frame.refinement
    if old is not None and old is not opened.refinement:
        old.cancel()
    frame.refinement = opened.refinement
    frame.level_indicator = (opened.volume, opened.indicator) if opened.indicator else None


def step(frame) -> int | None:
    """One frame of ``frame.refinement`` (called by ViewerFrame.render_3d before it decides
    whether to draw); returns a revision that changes whenever the picture may have."""
    take_opened(frame)
    ref = frame.refinement
    st = frame.state
    r = frame.renderer
    if ref is None or not ref.active or r is None or r.volume is None:
        return None if ref is None else ref.revision
    if frame._uploaded != (st.volume_revision, st.labels_revision):
        return ref.revision   # the scene changed under it: _sync_scene stops it
    from tagcast.viewer.frame import _camera_key

    view = (_camera_key(st.camera), id(st.lut), st.lut.revision)
    if ref.uploaded and view != getattr(frame, "_refine_view", None):
        ref.reorder(r, st.camera, st.lut)   # a camera move or focus edit re-orders what is left
    frame._refine_view = view
    if ref.notes and not ref.reader_started:
        st.status = f"refining level {ref.plan.target}: {'; '.join(ref.notes)}"
    try:
        last = frame.last_render_stats
        shaded = (st.settings.shading and st.settings.mode != "baseline"
                  and st.settings.normals_from == "membership")
        ref.pump(r, st.camera, st.lut, apply_ms=None if last is None else last.wall_ms, normals=shaded)
    except TagcastError as err:
        ref.error = str(err)
    if ref.error:
        st.error = f"refinement stopped: {ref.error}"
        ref.cancel()
    elif ref.done:
        adopt(st, ref)
        frame._uploaded = (st.volume_revision, st.labels_revision)
        if ref.warning:
            st.error = ref.warning
    return ref.revision


def stop_if_scene_changed(frame) -> None:
    """The user opened another scene or edited labels while refining: stop, and let the frame
    upload the state's scene plainly (the renderer's partial target level is dropped)."""
    ref = frame.refinement
    st = frame.state
    if ref is None or not ref.active:
        return
    if ref.reader_started:
        changed = frame._uploaded != (st.volume_revision, st.labels_revision)
    else:   # not started yet: the frame has still to upload the coarse level it was made for
        changed = st.volume is not ref.coarse_volume or st.labels is not ref.coarse_labels
    if changed:
        ref.cancel()
        frame._uploaded = (None, None)


def indicator(frame) -> str:
    """The 3D view's level indicator: the refinement's progress, or the fixed level a big
    volume was opened at — only while the state still shows that scene."""
    st = frame.state
    ref = frame.refinement
    if ref is not None and any(st.volume is v for v in (ref.coarse_volume, ref.volume)):
        return ref.status_text()
    fixed = frame.level_indicator
    if fixed is not None and fixed[0] is st.volume:
        return fixed[1]
    return ""
