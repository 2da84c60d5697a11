"""The seeds effect: paint grow seeds on their own layer, then grow a preview from them.

The seed layer (:attr:`~tagcast.viewer.editor.state.EditorState.seeds`) holds file label
values, ``BACKGROUND_SEED`` for background, 0 for none; a stroke is one undo step of that layer
(it changes no labels, so nothing is uploaded).  The slice views draw the seeds
(:func:`decorate_slice`), the 3D view draws them as points (:mod:`tagcast.viewer.editor.seeds3d`).
The grow and its preview are :mod:`tagcast.viewer.editor.grow_preview`; this module's panel
section holds both, and :meth:`SeedsEffect.poll` shows a finished grow and — with "update after
each stroke" — starts the next (incremental) grow after a new stroke during the preview.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model import slices
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer import disabled
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import cuts, grow_preview
from tagcast.viewer.editor.brush import BrushEffect
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import (
    BACKGROUND_SEED,
    EditorState,
    Tool,
    editor,
    lut_row,
    seed_layer,
    seeds_touched,
)
from tagcast.wording import count


class SeedsEffect(BrushEffect):
    """The Seeds tool: the brush paints seeds for ``ed.seed_value`` (or erases seeds)."""

    tool = Tool.SEEDS
    label = "Seeds"
    key = "g"
    section = "seeds and grow"
    layer = "seeds"

    def start_stroke(self, state: ViewerState, ed: EditorState) -> PendingEdit:
        if ed.seed_value is None and not ed.seed_erase:
            raise TagcastError("choose the object the seeds are for (or Background) first")
        seed_layer(state, 0 if ed.seed_erase else ed.seed_value)
        ed.seeds_in_3d = True
        return PendingEdit(state, "seeds")

    def paint_dab(self, state, ed, brush, pending) -> None:
        val = 0 if ed.seed_erase else ed.seed_value
        ok = brush.mask
        if val == 0:         # erasing seeds leaves the markers (cuts, additions: no seeds)
            ok = ok & ~cuts.is_marker(ed.seeds[brush.box])
        if ed.intensity_range is not None:
            ok = ok & le.editable(ed.seeds[brush.box], image_block=state.volume.data[brush.box],
                                  intensity_range=ed.intensity_range)
        change = le.paint(ed.seeds, le.BrushMask(brush.box, ok), val)
        if change is not None:
            # the objects whose seeds this dab changed re-grow at the next Grow
            diff = change.before != change.after
            touched = np.unique(np.concatenate([change.before[diff], change.after[diff]]))
            ed.regrow_values.update(int(v) for v in touched if v > 0)
            pending.add(change, upload=False)
            seeds_touched(ed, change.box)
            ed.seeds_wiped += val == 0       # painting only adds points over the picture

    def brush_value(self, ed: EditorState) -> int | None:
        return None if ed.seed_erase else ed.seed_value

    def poll(self, state: ViewerState, *, grower_factory=None) -> None:
        """A finished grow becomes the preview; with "update after each stroke" a new seed
        stroke during the preview starts the next grow: a quick one that continues the last
        front, then — once no stroke came meanwhile — the exact one, so what stays on show is
        voxel for voxel what Grow gives for these seeds."""
        ed = state.editor
        if ed is None:
            return
        grow_preview.poll(state)
        job = ed.job
        if (ed.live and ed.preview is not None and job is not None and job.done
                and ed.stroke is None and job.seeds_revision != ed.seeds_revision
                and ed.seeds is not None and ed.seeds.any()):
            popup.report(state, grow_preview.start, factory=grower_factory, exact=False)
        elif ed.live and grow_preview.needs_exact_follow_up(state):
            popup.report(state, grow_preview.start, factory=grower_factory, exact=True)
        if ed.accept_pending:            # Accept pressed while the last strokes re-grew
            if ed.preview is None or state.error:   # dropped, or the re-grow could not run
                ed.accept_pending = False
            elif grow_preview.preview_is_current(state):
                popup.report(state, grow_preview.accept)

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        """Seeds for which object, erase, the grow method, Grow/Cancel, Accept/Discard, Clear."""
        values = st.object_values() if st.labels is not None else []
        items = ["Background"] + [f"{v}: {st.entry(v).name}" for v in values]
        keys = [BACKGROUND_SEED] + values
        cur = keys.index(ed.seed_value) if ed.seed_value in keys else -1
        imgui.set_next_item_width(200)
        changed, i = imgui.combo("seeds for", cur, items)
        ui._rect(imgui, "edit:seed_for")
        if changed and 0 <= i < len(keys):
            popup.report(st, set_seed_value, keys[i])
        imgui.same_line()
        changed, erase = imgui.checkbox("erase seeds", ed.seed_erase)
        if changed:
            set_seed_erase(st, erase)
        ui._rect(imgui, "edit:seed_erase")
        n_seeds = ui._seed_count(ed)
        n_cut = ui._cut_count(ed)        # voxels cut from accepted objects: no Grow refills them
        n_kept = ui._kept_count(ed)      # voxels added to them: every Grow keeps them theirs
        kept = [f"{count(n, 'voxel')} kept {how}" for n, how in ((n_cut, "cut"), (n_kept, "added"))
                if n]
        # wrapped at the panel's edge, as it grows with the corrections (MR walk: the end cut)
        disabled.wrapped_line(imgui, count(n_seeds, "seed voxel")
                              + (f", {', '.join(kept)} since Accept" if kept else ""))
        ui._rect(imgui, "edit:seeds_line")
        names, default = grow_preview.methods()
        if names:
            cur = names.index(ed.grow_method or default) if (ed.grow_method or default) in names else 0
            imgui.set_next_item_width(200)
            changed, i = imgui.combo("method", cur, list(names))
            ui._rect(imgui, "edit:method")
            if changed:
                popup.report(st, set_grow_method, names[i])
        changed, over = imgui.checkbox("grow over other objects", ed.grow_overwrite)
        if changed:
            set_grow_overwrite(st, over)
        ui._rect(imgui, "edit:overwrite_objects")
        job = ed.job
        running = job is not None and job.running
        # a Grow that cannot run for want of seeds says why in the error popup; on a scan of
        # one value it is grey, the reason on the row below
        no_edges = grow_preview.no_edges(st)
        why = "a grow is running: wait for it, or Cancel it" if running else no_edges
        disabled.begin(imgui, why)
        if imgui.button("Grow"):
            popup.report(st, grow_preview.start, factory=ui.grower_factory)
        ui._rect(imgui, "edit:grow")
        disabled.end(imgui, ui.panel, why, "edit:grow")
        imgui.same_line()
        changed, live = imgui.checkbox("update after each stroke", ed.live)
        if changed:
            set_live(st, live)
        ui._rect(imgui, "edit:live")
        # one row that is always there — the bar while a grow runs, the preview's hint, or
        # nothing — with Cancel at its end, so the buttons below do not jump under the cursor
        # when a grow ends or is discarded
        cancel_w = imgui.calc_text_size("Cancel").x + 2 * imgui.get_style().frame_padding.x
        bar_w = imgui.get_content_region_avail().x - cancel_w - imgui.get_style().item_spacing.x
        if job is not None and (running or not job.taken) and ed.preview is None:
            imgui.progress_bar(job.fraction, imgui.ImVec2(bar_w, 0), grow_preview.bar_label(job))
        elif ed.preview is not None and ed.preview.alone is not None:
            # a grow of one object's seeds alone took the whole volume: say so where the
            # user looks, in the warning colour (the whole sentence in the tooltip)
            imgui.align_text_to_frame_padding()
            imgui.text_colored(imgui.ImVec4(1.0, 0.75, 0.2, 1.0),
                               f"{lut_row(st, ed.preview.alone).name} grew alone: paint Background seeds")
            ui._rect(imgui, "edit:preview_hint")
            if imgui.is_item_hovered():
                imgui.set_tooltip(grow_preview.alone_warning(st))
        elif ed.preview is not None:
            imgui.align_text_to_frame_padding()
            imgui.text_disabled("preview: Accept or Discard it to edit objects")
            ui._rect(imgui, "edit:preview_hint")
        elif no_edges is not None:
            imgui.align_text_to_frame_padding()
            disabled.reason_line(imgui, ui.panel, no_edges, "edit:grow", width=bar_w)
        else:
            imgui.dummy(imgui.ImVec2(bar_w, imgui.get_frame_height()))
        imgui.same_line(imgui.get_cursor_start_pos().x + bar_w + imgui.get_style().item_spacing.x)
        why = None if running else "no grow is running"
        disabled.begin(imgui, why)
        if imgui.button("Cancel") and running:
            job.cancel()
        ui._rect(imgui, "edit:cancel")
        disabled.end(imgui, ui.panel, why, "edit:cancel")
        why = (None if ed.preview is not None else
               "a grow still runs: its preview comes next" if running else
               # seeds painted after an Accept (corrections) wait for Grow: 'update after each
               # stroke' re-grows only while a preview is on show (MR walk, walk-session9.md)
               "no grow preview yet: press Grow (strokes re-grow by themselves only while a "
               "preview is on show)" if n_seeds else
               "no grow preview yet: paint seeds for an object and for Background, then Grow")
        disabled.begin(imgui, why)
        if imgui.button("Accept"):
            popup.report(st, grow_preview.accept)
        ui._rect(imgui, "edit:accept")
        disabled.explain(imgui, ui.panel, why, "edit:accept")
        imgui.same_line()
        if imgui.button("Discard"):
            popup.report(st, grow_preview.discard)
        ui._rect(imgui, "edit:discard")
        disabled.end(imgui, ui.panel, why, "edit:discard")
        imgui.same_line()
        why_clear = None if n_seeds else "no seeds to clear: the Seeds tool (g) paints them"
        disabled.begin(imgui, why_clear)
        if imgui.button("Clear seeds"):
            popup.report(st, clear_seeds)
        ui._rect(imgui, "edit:clear_seeds")
        disabled.end(imgui, ui.panel, why_clear, "edit:clear_seeds")
        if why is not None and not running:     # the row's one line: why Accept is grey
            disabled.reason_line(imgui, ui.panel, why, "edit:accept")


# ---- settings ------------------------------------------------------------------------------------
def set_seed_value(state: ViewerState, value) -> None:
    """The object the seed brush paints for; ``BACKGROUND_SEED`` (-1) for background seeds."""
    editor(state).seed_value = BACKGROUND_SEED if value == BACKGROUND_SEED else label_value(value)


def set_seed_erase(state: ViewerState, erase: bool) -> None:
    """The Seeds tool removes seeds (True) or paints them (False)."""
    editor(state).seed_erase = bool(erase)


def set_grow_method(state: ViewerState, method: str | None) -> None:
    """The grow method (one of ``tagcast.segmentation.grow.METHODS``; None: the default)."""
    names, _ = grow_preview.methods()
    if method is not None and names and method not in names:
        raise TagcastError(f"grow method {method!r}: use one of {', '.join(names)}")
    editor(state).grow_method = method


def set_grow_overwrite(state: ViewerState, overwrite: bool) -> None:
    """Whether the grow may take voxels of the other objects too."""
    editor(state).grow_overwrite = bool(overwrite)


def set_live(state: ViewerState, live: bool) -> None:
    """Re-grow after each seed stroke while a preview is on show."""
    editor(state).live = bool(live)


# ---- the layer -----------------------------------------------------------------------------------
def clear_seeds(state: ViewerState) -> None:
    """Remove every seed (one undo step); the cut markers stay (they record the user's cuts,
    :mod:`tagcast.viewer.editor.cuts`)."""
    ed = editor(state)
    if ed.seeds is None:
        return
    seeded = cuts.is_seed(ed.seeds)
    if not seeded.any():
        return
    pending = PendingEdit(state, "seeds")
    box = le.bbox(seeded)
    before = ed.seeds[box].copy()
    ed.seeds[box][seeded[box]] = 0
    pending.add(le.LabelChange(box, before, ed.seeds[box].copy()), upload=False)
    pending.commit("clear seeds")
    seeds_touched(ed, box)
    ed.seeds_wiped += 1


def overlay_key(state: ViewerState) -> tuple:
    """What the seed overlay of the slice views depends on (part of their texture key)."""
    ed = state.editor
    return (None,) if ed is None else (ed.seeds_revision, id(ed.seeds))


#: The one-pixel ring drawn around the seeds, so that a white background seed shows on bright
#: skin or fat and an object's seed shows over its own preview (WALK8, docs/walk-session11.md).
SEED_RIM_RGB = (0, 0, 0)


def decorate_slice(state: ViewerState, view: str, img: np.ndarray) -> np.ndarray:
    """Draw the seeds of this slice into the slice picture, opaque in their object's colour
    (background seeds white), with a dark one-pixel rim outside them."""
    ed = state.editor
    if ed is None or ed.seeds is None:
        return img
    index = int(state.cursor[slices.fixed_axis(view)])
    sl = slices.extract(ed.seeds, view, index)
    painted = cuts.is_seed(sl)                   # cut markers are not drawn
    if not painted.any():
        return img
    rim = ndi.binary_dilation(painted, np.ones((3, 3), bool)) & ~painted
    img[rim, :3] = SEED_RIM_RGB
    for v in np.unique(sl[painted]):
        if v == BACKGROUND_SEED:
            rgb = (255, 255, 255)
        else:
            rgba = lut_row(state, int(v)).rgba
            rgb = tuple(int(c * 255 + 0.5) for c in rgba[:3])
        img[sl == v, :3] = rgb
    return img
