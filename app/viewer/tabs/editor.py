"""The Edit tab: the Segment editor — the tools, the objects, each effect's options, saving.

The tab draws the tool buttons and the objects row; each effect of
:data:`tagcast.viewer.editor.tools.EFFECTS` draws its own options section
(:meth:`~tagcast.viewer.editor.effect.Effect.draw_options`).  Every widget calls a function of
:mod:`tagcast.viewer.editor`; the tab writes no editor field itself.  The views get the mouse
through :mod:`tagcast.viewer.editor.mouse` while a tool other than *navigate* is chosen.
Rectangles are recorded as ``edit:<name>`` for the headless tests.
"""

from __future__ import annotations

from tagcast.model.state import ViewerState
from tagcast.viewer.editor.cuts import cut_counts, kept_counts, seed_count
from tagcast.viewer import disabled
from tagcast.viewer.actions import files, popup
from tagcast.viewer.editor import objects, tools
from tagcast.viewer.editor import state as editor_state
from tagcast.viewer.editor.state import editor, set_value
from tagcast.viewer.tabs.edit_region import RegionRow
from tagcast.viewer.tabs.base import Tab


class EditTab(Tab):
    """Paint/erase, seeds + grow preview (Accept/Discard), islands, create/delete/merge."""

    name = "Edit"

    def __init__(self, panel):
        super().__init__(panel)
        self.grower_factory = None        # None: tagcast.segmentation.grow.SeedGrower
        self.merge_target = None          # the object "Merge object into this" merges into
        self.new_object_text = ""         # New object's name or value field
        self.notice: str | None = None    # why editing is off here (shown at the top), or None
        self.region_row = RegionRow()     # Edit region here / Write back / Accept region
        self.state: ViewerState | None = None

    def busy(self) -> bool:
        """Whether a grow or an islands job runs (the window keeps drawing to show progress)."""
        return self.state is not None and (tools.busy(self.state) or self.region_row.busy())

    # ---- drawing ---------------------------------------------------------------------------
    def draw(self, imgui, st: ViewerState, frame) -> None:
        self.state = st
        if st.volume is None:
            imgui.text_wrapped("Open a volume to edit its labels.")
            return
        ed = editor(st)
        self._edit_off_notice(imgui, st)
        self.region_row.draw(self, imgui, st)      # a brick-cache scene: edit a box at level 0
        self._tools(imgui, st, ed)
        self._objects(imgui, st, ed)
        for effect in tools.sections(st):
            if imgui.collapsing_header(effect.section, imgui.TreeNodeFlags_.default_open):
                effect.draw_options(self, imgui, st, ed)
        self._save(imgui, st)

    def _edit_off_notice(self, imgui, st) -> None:
        """In a brick-cache scene, the editor's refusal at the top of the tab, so that it is read
        before a tool is tried (each edit is refused with it in the error popup)."""
        from tagcast.viewer.fine_levels import edit_refusal

        self.notice = edit_refusal(st)
        if self.notice is None:
            return
        imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(1.0, 0.75, 0.3, 1.0))
        imgui.text_wrapped(self.notice[0].upper() + self.notice[1:] + ".")
        imgui.pop_style_color()
        self._rect(imgui, "edit:off")
        imgui.separator()

    def _tools(self, imgui, st, ed) -> None:
        style = imgui.get_style()
        for n, (tool, effect) in enumerate(tools.EFFECTS.items()):
            if n:                          # on the same row while the button fits the panel
                imgui.same_line()
                need = (imgui.calc_text_size(effect.label).x + imgui.get_frame_height()
                        + style.item_inner_spacing.x)
                if imgui.get_content_region_avail().x < need:
                    imgui.new_line()
            if imgui.radio_button(effect.label, ed.tool == tool):
                popup.report(st, tools.set_tool, tool)
            self._rect(imgui, f"edit:tool:{tool.value}")
        imgui.text_disabled("B paint, E erase, G seeds, N navigate, [ ] brush size")

    def _objects(self, imgui, st, ed) -> None:
        values = st.object_values() if st.labels is not None else []
        names = [f"{v}: {st.entry(v).name}" for v in values]
        cur = values.index(ed.value) if ed.value in values else -1
        imgui.set_next_item_width(200)
        changed, i = imgui.combo("object", cur, names)
        self._rect(imgui, "edit:object")
        if changed and 0 <= i < len(values):
            set_value(st, values[i])
        if ed.value in values:
            imgui.same_line()
            imgui.color_button("##objcolour", _vec4(imgui, st.entry(ed.value).rgba))
        previewing = editor_state.previewing(st)   # the preview's labels are not edited
        why = disabled.PREVIEW if previewing else None
        disabled.begin(imgui, why)
        if imgui.button("New object"):
            if popup.report(st, objects.create_object_from_text, self.new_object_text) is not None:
                self.new_object_text = ""     # made: the next New object takes the next class
        self._rect(imgui, "edit:new")
        disabled.end(imgui, self.panel, why, "edit:new")
        imgui.same_line()
        # the new object's class: a colour table's name ("liver": TotalSegmentator's 5) or a
        # value ("5", "5 liver"); empty: the table's next free class
        imgui.set_next_item_width(160)
        # a click selects the whole field: after a refused value, typing replaces it ("5" then
        # "lesion" gave "5lesion")
        _, self.new_object_text = imgui.input_text_with_hint(
            "##newobject", "name or value", self.new_object_text,
            imgui.InputTextFlags_.auto_select_all)
        self._rect(imgui, "edit:new_name")
        if imgui.is_item_hovered():
            imgui.set_tooltip("New object takes this: a class name of the colour table (liver), "
                              "a value (5) or both (5 liver); empty: the next free class")
        why = disabled.first(why, disabled.object_missing(st, ed))
        disabled.begin(imgui, why)
        if imgui.button("Delete object"):
            popup.report(st, objects.delete_object, ed.value)
        self._rect(imgui, "edit:delete")
        disabled.end(imgui, self.panel, why, "edit:delete")
        imgui.same_line()
        selected = sorted(st.selection & set(values))
        why = disabled.first(disabled.PREVIEW if previewing else None,
                             None if len(selected) >= 2 else
                             "select two or more objects first: Ctrl+click their rows in the "
                             "Objects tab (or in the views); or use 'Merge into this' below")
        disabled.begin(imgui, why)
        if imgui.button(f"Merge selected ({len(selected)})"):
            popup.report(st, objects.merge_objects, selected)
        self._rect(imgui, "edit:merge")
        disabled.end(imgui, self.panel, why, "edit:merge")
        self._merge_into(imgui, st, ed, values, previewing)
        # (while a grow preview is shown, the Grow row says to Accept or Discard it first: a
        # line here that came and went moved every button below it)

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
        why = disabled.first(disabled.PREVIEW if previewing else None,
                             disabled.object_missing(st, ed),
                             None if self.merge_target is not None else
                             "no other object to merge into" if not others else
                             "choose the object to merge into in the menu on the left")
        disabled.begin(imgui, why)
        label = f"Merge {ed.value} into this" if ed.value in values else "Merge into this"
        if imgui.button(f"{label}##mergeinto"):
            popup.report(st, objects.merge_objects, [ed.value, self.merge_target],
                           into=self.merge_target)
            if ed.value not in st.object_values():
                set_value(st, self.merge_target)   # the brush goes on with the kept one
        self._rect(imgui, "edit:merge_into")
        disabled.end(imgui, self.panel, why, "edit:merge_into")

    def _seed_count(self, ed) -> int:
        """Seed voxels, counted once per change of the layer (a whole-volume pass: at 512³
        every frame it would cost the UI ~0.1 s)."""
        return self._layer_counts(ed)[0]

    def _cut_count(self, ed) -> int:
        """Voxels the seed layer marks as cut from accepted objects (kept cut by a re-grow)."""
        return self._layer_counts(ed)[1]

    def _kept_count(self, ed) -> int:
        """Voxels the seed layer marks as added to accepted objects (kept theirs by every Grow)."""
        return self._layer_counts(ed)[2]

    def _layer_counts(self, ed) -> tuple[int, int, int]:
        key = (id(ed.seeds), ed.seeds_revision)
        if getattr(self, "_seeds_counted", (None, (0, 0, 0)))[0] != key:
            n = seed_count(ed.seeds)          # cut and kept markers are not seeds
            self._seeds_counted = (key, (n, sum(cut_counts(ed.seeds).values()),
                                         sum(kept_counts(ed.seeds).values())))
        return self._seeds_counted[1]

    def _save(self, imgui, st) -> None:
        imgui.separator_text("save labels")
        imgui.set_next_item_width(-190)
        _, self.panel.paths["save_labels"] = imgui.input_text("##editsave", self.panel.paths["save_labels"])
        self._rect(imgui, "edit:save_path")
        imgui.same_line()
        why = disabled.first(disabled.PREVIEW if editor_state.previewing(st) else None,
                             None if st.labels is not None else
                             "no labels to save yet: paint or grow an object first")
        disabled.begin(imgui, why)
        if imgui.button("Save##edit"):
            if self.panel.paths["save_labels"]:
                popup.report(st, files.save_labels_file, self.panel.paths["save_labels"],
                               force=self.panel.force_overwrite)
            else:
                self.panel.save_dialog("save_labels", "Save the labels")
        self._rect(imgui, "edit:save")
        disabled.end(imgui, self.panel, why, "edit:save")
        imgui.same_line()
        self.panel.overwrite_checkbox(imgui, "edit")

    # ---- every frame -----------------------------------------------------------------------
    def poll(self, st: ViewerState) -> None:
        """Each effect applies what finished in the background (a grow becomes the preview; a
        live re-grow after a seed stroke; an islands result)."""
        self.state = st
        tools.poll(st, grower_factory=self.grower_factory)
        self.region_row.poll(st)            # an edit region read on a thread: shown when done


def _vec4(imgui, rgba):
    return imgui.ImVec4(*[float(c) for c in rgba])
