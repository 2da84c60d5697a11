"""The Edit tab: the Segment editor — brush, seeds and grow preview, islands, objects.

Every widget calls :mod:`tagcast.viewer.editing` / :mod:`tagcast.viewer.grow_preview`; the
views get the mouse through :mod:`tagcast.viewer.edit_mouse` while a tool other than
*navigate* is chosen.  Rectangles are recorded as ``edit:<name>`` for the headless tests.
"""

from __future__ import annotations

import numpy as np
from tagcast.model import label_edits as le
from tagcast.model.state import ViewerState
from tagcast.viewer import actions, edit_islands, editing, grow_preview
from tagcast.viewer.tabs.base import Tab

TOOL_LABELS = {"navigate": "Navigate", "paint": "Paint", "erase": "Erase", "seeds": "Seeds",
               "islands": "Islands (click)"}
RULE_LABELS = {"everywhere": "everywhere", "empty": "only where empty", "over": "only over object"}


class EditTab(Tab):
    """Paint/erase, seeds + grow preview (Accept/Discard), islands, create/delete/merge."""

    name = "Edit"

    def __init__(self, panel):
        super().__init__(panel)
        self.grower_factory = None        # None: tagcast.segmentation.grow.SeedGrower
        self.merge_target = None          # the object "Merge object into this" merges into
        self.state: ViewerState | None = None

    def busy(self) -> bool:
        """Whether a grow or an islands job runs (the window keeps drawing to show progress)."""
        ed = self.state.editor if self.state is not None else None
        return ed is not None and ((ed.job is not None and ed.job.running)
                                   or ed.islands_job is not None)

    # ---- drawing ---------------------------------------------------------------------------
    def draw(self, imgui, st: ViewerState, frame) -> None:
        self.state = st
        if st.volume is None:
            imgui.text_wrapped("Open a volume to edit its labels.")
            return
        ed = editing.editor(st)
        self._tools(imgui, st, ed)
        self._objects(imgui, st, ed)
        if imgui.collapsing_header("brush", imgui.TreeNodeFlags_.default_open):
            self._brush(imgui, st, ed)
        if imgui.collapsing_header("seeds and grow", imgui.TreeNodeFlags_.default_open):
            self._seeds(imgui, st, ed)
        if imgui.collapsing_header("islands", imgui.TreeNodeFlags_.default_open):
            self._islands(imgui, st, ed)
        self._save(imgui, st)

    def _tools(self, imgui, st, ed) -> None:
        for n, (tool, label) in enumerate(TOOL_LABELS.items()):
            if n:
                imgui.same_line()
            if imgui.radio_button(label, ed.tool == tool):
                actions.report(st, editing.set_tool, tool)
            self._rect(imgui, f"edit:tool:{tool}")
        imgui.text_disabled("B paint, E erase, G seeds, N navigate, [ ] brush size")

    def _objects(self, imgui, st, ed) -> None:
        values = st.object_values() if st.labels is not None else []
        names = [f"{v}: {st.entry(v).name}" for v in values]
        cur = values.index(ed.value) if ed.value in values else -1
        imgui.set_next_item_width(200)
        changed, i = imgui.combo("object", cur, names)
        self._rect(imgui, "edit:object")
        if changed and 0 <= i < len(values):
            editing.set_value(st, values[i])
        if ed.value in values:
            imgui.same_line()
            imgui.color_button("##objcolour", _vec4(imgui, st.entry(ed.value).rgba))
        if imgui.button("New object"):
            actions.report(st, editing.create_object)
        self._rect(imgui, "edit:new")
        imgui.same_line()
        previewing = grow_preview.active(st)   # the preview's labels are not edited
        imgui.begin_disabled(ed.value not in values or previewing)
        if imgui.button("Delete object"):
            actions.report(st, editing.delete_object, ed.value)
        self._rect(imgui, "edit:delete")
        imgui.end_disabled()
        imgui.same_line()
        selected = sorted(st.selection & set(values))
        imgui.begin_disabled(len(selected) < 2 or previewing)
        if imgui.button(f"Merge selected ({len(selected)})"):
            actions.report(st, editing.merge_objects, selected)
        self._rect(imgui, "edit:merge")
        imgui.end_disabled()
        self._merge_into(imgui, st, ed, values, previewing)
        if previewing:
            imgui.text_disabled("Accept or Discard the grow preview to edit objects")
            self._rect(imgui, "edit:preview_hint")

    def _merge_into(self, imgui, st, ed, values, previewing) -> None:
        """Merge the brush's object into another chosen here, without going to the Objects tab
        to select rows (Slicer's Logical operators → Add, then delete the source)."""
        others = [v for v in values if v != ed.value]
        if self.merge_target not in others:
            self.merge_target = None
        imgui.set_next_item_width(200)
        cur = others.index(self.merge_target) if self.merge_target in others else -1
        changed, i = imgui.combo("##mergeinto", cur, [f"{v}: {st.entry(v).name}" for v in others])
        self._rect(imgui, "edit:merge_target")
        if changed and 0 <= i < len(others):
            self.merge_target = others[i]
        imgui.same_line()
        imgui.begin_disabled(ed.value not in values or self.merge_target is None or previewing)
        label = f"Merge {ed.value} into this" if ed.value in values else "Merge into this"
        if imgui.button(f"{label}##mergeinto"):
            actions.report(st, editing.merge_objects, [ed.value, self.merge_target],
                           into=self.merge_target)
            if ed.value not in st.object_values():
                editing.set_value(st, self.merge_target)   # the brush goes on with the kept one
        self._rect(imgui, "edit:merge_into")
        imgui.end_disabled()

    def _brush(self, imgui, st, ed) -> None:
        imgui.set_next_item_width(200)
        changed, r = imgui.slider_float("radius (mm)", ed.radius_mm, 0.5, 50.0, "%.1f",
                                        imgui.SliderFlags_.logarithmic)
        self._rect(imgui, "edit:radius")
        if changed:
            actions.report(st, editing.set_brush, radius_mm=r)
        rules = list(RULE_LABELS)
        imgui.set_next_item_width(200)
        changed, i = imgui.combo("editable area", rules.index(ed.rule), list(RULE_LABELS.values()))
        self._rect(imgui, "edit:rule")
        if changed:
            actions.report(st, editing.set_brush, rule=rules[i])
        if ed.rule == "over" and st.labels is not None:
            values = st.object_values()
            cur = values.index(ed.over) if ed.over in values else -1
            imgui.set_next_item_width(200)
            changed, i = imgui.combo("over object", cur, [f"{v}: {st.entry(v).name}" for v in values])
            self._rect(imgui, "edit:over")
            if changed and 0 <= i < len(values):
                actions.report(st, editing.set_brush, over=values[i])
        on = ed.intensity_range is not None
        changed, on2 = imgui.checkbox("intensity range", on)
        self._rect(imgui, "edit:range")
        lo_v, hi_v = st.volume.value_range()
        if changed:
            actions.report(st, editing.set_brush,
                           intensity_range=((st.level - st.window / 2, st.level + st.window / 2)
                                            if on2 else None))
        if ed.intensity_range is not None:
            lo, hi = ed.intensity_range
            imgui.set_next_item_width(200)
            changed, (lo, hi) = _drag_range(imgui, lo, hi, lo_v, hi_v)
            self._rect(imgui, "edit:range_values")
            if changed and lo <= hi:
                actions.report(st, editing.set_brush, intensity_range=(lo, hi))

    def _seeds(self, imgui, st, ed) -> None:
        values = st.object_values() if st.labels is not None else []
        items = ["Background"] + [f"{v}: {st.entry(v).name}" for v in values]
        keys = [editing.BACKGROUND_SEED] + values
        cur = keys.index(ed.seed_value) if ed.seed_value in keys else -1
        imgui.set_next_item_width(200)
        changed, i = imgui.combo("seeds for", cur, items)
        self._rect(imgui, "edit:seed_for")
        if changed and 0 <= i < len(keys):
            actions.report(st, editing.set_seed_value, keys[i])
        imgui.same_line()
        _, ed.seed_erase = imgui.checkbox("erase seeds", ed.seed_erase)
        self._rect(imgui, "edit:seed_erase")
        n_seeds = self._seed_count(ed)
        imgui.text_disabled(f"{n_seeds} seed voxels")
        if not grow_preview.backend_available() and self.grower_factory is None:
            imgui.text_wrapped("Grow from seeds is not part of this build (tagcast.segmentation.grow).")
            return
        names, default = grow_preview.methods()
        if names:
            cur = names.index(ed.grow_method or default) if (ed.grow_method or default) in names else 0
            imgui.set_next_item_width(200)
            changed, i = imgui.combo("method", cur, list(names))
            self._rect(imgui, "edit:method")
            if changed:
                ed.grow_method = names[i]
        _, ed.grow_overwrite = imgui.checkbox("grow over other objects", ed.grow_overwrite)
        self._rect(imgui, "edit:overwrite_objects")
        job = ed.job
        running = job is not None and job.running
        imgui.begin_disabled(running or n_seeds == 0)
        if imgui.button("Grow"):
            actions.report(st, grow_preview.start, factory=self.grower_factory)
        self._rect(imgui, "edit:grow")
        imgui.end_disabled()
        imgui.same_line()
        _, ed.live = imgui.checkbox("update after each stroke", ed.live)
        self._rect(imgui, "edit:live")
        if job is not None and (running or not job.taken or ed.preview is not None):
            imgui.progress_bar(job.fraction, imgui.ImVec2(-1, 0), f"grow {job.fraction * 100:.0f}%")
        if running:
            if imgui.button("Cancel"):
                job.cancel()
            self._rect(imgui, "edit:cancel")
        imgui.begin_disabled(ed.preview is None)
        if imgui.button("Accept"):
            actions.report(st, grow_preview.accept)
        self._rect(imgui, "edit:accept")
        imgui.same_line()
        if imgui.button("Discard"):
            actions.report(st, grow_preview.discard)
        self._rect(imgui, "edit:discard")
        imgui.end_disabled()
        imgui.same_line()
        imgui.begin_disabled(n_seeds == 0)
        if imgui.button("Clear seeds"):
            actions.report(st, editing.clear_seeds)
        self._rect(imgui, "edit:clear_seeds")
        imgui.end_disabled()

    def _seed_count(self, ed) -> int:
        """Seed voxels, counted once per change of the layer (a whole-volume pass: at 512³
        every frame it would cost the UI ~0.1 s)."""
        key = (id(ed.seeds), ed.seeds_revision)
        if getattr(self, "_seeds_counted", (None, 0))[0] != key:
            n = 0 if ed.seeds is None else int(np.count_nonzero(ed.seeds))
            self._seeds_counted = (key, n)
        return self._seeds_counted[1]

    def _islands(self, imgui, st, ed) -> None:
        for conn in le.CONNECTIVITY:
            if imgui.radio_button(f"{conn}-connected", ed.connectivity == conn):
                ed.connectivity = conn
            self._rect(imgui, f"edit:conn{conn}")
            imgui.same_line()
        imgui.set_next_item_width(120)
        changed, n = imgui.input_int("min voxels", ed.min_voxels)
        self._rect(imgui, "edit:min_voxels")
        if changed:
            ed.min_voxels = max(0, int(n))
        has = st.labels is not None and ed.value in st.object_values()
        imgui.begin_disabled(not has or grow_preview.active(st) or ed.islands_job is not None)
        if imgui.button("Split into objects"):
            actions.report(st, edit_islands.split_islands, ed.value)
        self._rect(imgui, "edit:split")
        imgui.same_line()
        if imgui.button("Keep largest"):
            actions.report(st, edit_islands.keep_largest, ed.value)
        self._rect(imgui, "edit:keep_largest")
        imgui.same_line()
        if imgui.button("Remove small"):
            actions.report(st, edit_islands.remove_small, ed.value)
        self._rect(imgui, "edit:remove_small")
        imgui.end_disabled()
        if ed.islands_job is not None:
            job = ed.islands_job[0]
            imgui.progress_bar(job.fraction, imgui.ImVec2(-90, 0), "finding the pieces")
            imgui.same_line()
            if imgui.button("Cancel##islands"):
                job.cancel()
            self._rect(imgui, "edit:cancel_islands")
        imgui.text("click (Islands tool):")
        for what in editing.ISLAND_CLICK:
            imgui.same_line()
            if imgui.radio_button(f"{what} the piece", ed.island_click == what):
                ed.island_click = what
            self._rect(imgui, f"edit:click_{what}")

    def _save(self, imgui, st) -> None:
        imgui.separator_text("save labels")
        imgui.set_next_item_width(-190)
        _, self.panel.paths["save_labels"] = imgui.input_text("##editsave", self.panel.paths["save_labels"])
        self._rect(imgui, "edit:save_path")
        imgui.same_line()
        imgui.begin_disabled(st.labels is None or grow_preview.active(st))
        if imgui.button("Save##edit"):
            if self.panel.paths["save_labels"]:
                actions.report(st, actions.save_labels_file, self.panel.paths["save_labels"],
                               force=self.panel.force_overwrite)
            else:
                self.panel.save_dialog("save_labels", "Save the labels")
        self._rect(imgui, "edit:save")
        imgui.end_disabled()
        imgui.same_line()
        self.panel.overwrite_checkbox(imgui, "edit")

    # ---- every frame -----------------------------------------------------------------------
    def poll(self, st: ViewerState) -> None:
        """A finished grow becomes the preview; with "update after each stroke" a new seed
        stroke during the preview starts the next (incremental) grow."""
        self.state = st
        ed = st.editor
        if ed is None:
            return
        grow_preview.poll(st)
        edit_islands.poll_islands(st)
        job = ed.job
        if (ed.live and ed.preview is not None and job is not None and job.done
                and ed._stroke is None and job.seeds_revision != ed.seeds_revision
                and ed.seeds is not None and ed.seeds.any()):
            actions.report(st, grow_preview.start, factory=self.grower_factory)


def _vec4(imgui, rgba):
    return imgui.ImVec4(*[float(c) for c in rgba])


def _drag_range(imgui, lo, hi, vmin, vmax):
    speed = max((vmax - vmin) / 500.0, 1e-3)
    changed, vals = imgui.drag_float2("low, high", [float(lo), float(hi)], speed, vmin, vmax, "%.0f")
    return changed, (float(vals[0]), float(vals[1]))

