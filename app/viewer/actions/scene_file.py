"""Saving and opening a scene (``NAME.tagcast.json``, :mod:`tagcast.scene_file`) from the
viewer: File tab, Save scene / Open, and ``Ctrl+S``. (A section of the panel's actions:
:mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import copy
import os

from tagcast.model.state import ViewerState
from tagcast.wording import count


def save_scene(state: ViewerState, path, force: bool = False) -> str:
    """Write the open scene — image path, labels with the seed layer (``.seg.nrrd``), LUT, focus,
    camera, render settings, the Edit tab's object and seeds target — as ``path`` (the accepted
    labels: a grow preview on show is left out, and the status line says so)
    (``.tagcast.json`` added when missing); refuses to replace files unless ``force`` (the
    overwrite switch).  Clears the unsaved-edits state (the close prompt no longer asks);
    returns the manifest's path."""
    from tagcast.scene_file import write_scene
    from tagcast.viewer.actions.files import accepted_only
    from tagcast.viewer.editor.state import edit_choice

    seeds = getattr(state.editor, "seeds", None)
    with accepted_only(state) as preview_note:     # a grow preview on show is not saved
        written = write_scene(path, volume=state.volume, labels=state.labels, lut=state.lut,
                              seeds=seeds, camera=state.camera, settings=state.settings,
                              window_level=(state.window, state.level), edit=edit_choice(state),
                              force=force)
        what = "no labels" if state.labels is None else \
            f"{count(len(state.object_values()), 'object')}, {_seeds_said(seeds)}"
    state.history.mark_saved()
    _remember(state, written)
    state.status = f"saved scene {os.path.basename(str(written))} ({what}){preview_note}"
    return str(written)


def quick_save(state: ViewerState) -> bool:
    """``Ctrl+S``: save the scene again where it was opened from or last saved (it replaces that
    scene); without one, the status line says how to name it.  True when saved."""
    from tagcast.viewer.actions import popup

    target = current_scene(state)
    if not target:
        state.status = ("Ctrl+S saves the scene once it has a name: type one in the File tab "
                        "next to 'Save scene' (NAME.tagcast.json)")
        return False
    return popup.report(state, save_scene, target, True) is not None


def _seeds_said(seeds) -> str:
    """"N seed voxels" of a seed layer, and ", M voxels kept cut" / ", K voxels kept added" for
    its markers (voxels cut from / added to accepted objects, :mod:`tagcast.viewer.editor.cuts`:
    no seeds)."""
    from tagcast.viewer.editor.cuts import cut_counts, kept_counts, seed_count

    n_cut, n_kept = sum(cut_counts(seeds).values()), sum(kept_counts(seeds).values())
    return (count(seed_count(seeds), "seed voxel")
            + (f", {count(n_cut, 'voxel')} kept cut" if n_cut else "")
            + (f", {count(n_kept, 'voxel')} kept added" if n_kept else ""))


def show_scene(state: ViewerState, opened, scene) -> None:
    """Show a scene read by :func:`tagcast.scene_file.open_scene_file`: its image, objects and
    seeds (the next Grow competes with them all), LUT and focus, then its camera and render
    settings.  The view is checked before anything changes (a damaged one leaves the open scene
    as it was)."""
    from tagcast.scene_file import restore_view
    from tagcast.viewer.actions import scene as scene_actions

    restore_view(scene, copy.deepcopy(state.camera), state.settings)   # raises before any change
    scene_actions.show_opened(state, opened, scene.lut.copy() if scene.lut is not None else None)
    if scene.focus is not None and state.labels is not None:   # also over a --lut given instead
        keep = set(scene.focus)
        for v in state.object_values():
            state.lut.entry(int(v)).visible = int(v) in keep
        state.lut.revision += 1
    state.settings = restore_view(scene, state.camera, state.settings)
    if scene.window_level is not None:
        state.window, state.level = (float(x) for x in scene.window_level)
    state.history.mark_saved()
    if state.labels is not None:       # the Edit tab's menus: the object last worked on
        from tagcast.viewer.editor.state import choose_recorded_objects

        choose_recorded_objects(state, scene.edit)   # (an older scene: the first object)
    _remember(state, scene.path)
    n = len(state.object_values()) if state.labels is not None else 0
    seeds = getattr(state.editor, "seeds", None)
    state.status = (f"opened scene {os.path.basename(str(scene.path))}: {count(n, 'object')}, "
                    f"{_seeds_said(seeds)}") + (f"; {opened.note}" if opened.note else "")
    if scene.removed_leftover:
        state.status += (f"; removed {', '.join(scene.removed_leftover)}, left by a save that "
                         "was interrupted (the scene is as last saved)")


def _remember(state: ViewerState, manifest) -> None:
    """The scene the open volume was saved as or opened from (Ctrl+S saves it again)."""
    state.scene_file = (os.path.abspath(str(manifest)), _volume_file(state))


def current_scene(state: ViewerState) -> str | None:
    """The scene file of the open volume, or None (none yet, or another volume opened since)."""
    saved = getattr(state, "scene_file", None)
    if not saved or saved[1] is None or saved[1] != _volume_file(state):
        return None
    return saved[0]


def _volume_file(state: ViewerState) -> str | None:
    path = getattr(state.volume, "path", None)
    return os.path.abspath(str(path)) if path else None
