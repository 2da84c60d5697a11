"""The Segment statistics table: one row per object — voxels, mL, the image's mean / SD / min /
max inside it, the surface area (marching cubes, mm²) — computed on demand (Compute) and
exported as CSV (written atomically; an existing file only with the panel's overwrite box)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.segmentation.editing import object_stats, stats_csv
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import EditorState, Tool
from tagcast.wording import count

HEADERS = ("value", "name", "voxels", "mL", "mean", "SD", "min", "max", "surface mm²")


@dataclass
class StatsOptions:
    rows: list = field(default_factory=list)
    labels_revision: int | None = None
    path: str = ""


def compute_stats(state: ViewerState) -> list:
    """The statistics of every object of the labels (file values), kept for the table."""
    lab = state.labels
    if lab is None or lab.n_ids < 2:
        raise TagcastError("no objects to measure")
    image = state.volume.data if state.volume is not None and state.volume.data.ndim == 3 else None
    rows = object_stats(lab.ids, image, spacing=lab.spacing)
    rows = [replace(r, value=int(lab.values[r.value])) for r in rows]
    o = lt.options(state, Tool.STATISTICS, StatsOptions)
    o.rows, o.labels_revision = rows, state.labels_revision
    state.status = f"statistics of {count(len(rows), 'object')}{_level_note(state)}"
    return rows


def _level_note(state: ViewerState) -> str:
    """Where the table is made on a brick-cache scene's coarse level (the state's labels), what
    its voxel counts count — the file's voxels are finer (mL are the same either way)."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None:
        return ""
    f = fine.factor
    return f" (on level {fine.level}, whose voxels are {f}×{f}×{f} of the file's)"


def set_stats_path(state: ViewerState, path: str) -> None:
    """The CSV file the Export button writes."""
    lt.options(state, Tool.STATISTICS, StatsOptions).path = str(path)


def export_csv(state: ViewerState, path: str, *, force: bool = False):
    """Write the table (computed now if it is not up to date) as CSV; returns the path."""
    from tagcast.atomic import atomic_write_text, check_writable
    from tagcast.viewer.actions.files import refuse_overwrite

    state.status = "the statistics CSV is not saved"   # not an earlier "saved …" after a refusal
    if not str(path).strip():
        raise TagcastError("give a file name for the statistics CSV")
    if not str(path).lower().endswith(".csv"):
        raise TagcastError(f"{path}: give a file name ending in .csv")
    refuse_overwrite(path, force)         # the switch's name, not the CLI's --force
    check_writable(path, force=force, what="the statistics CSV")
    o = lt.options(state, Tool.STATISTICS, StatsOptions)
    if o.labels_revision != state.labels_revision or not o.rows:
        compute_stats(state)
    names = {r.value: lt.name(state, r.value) for r in o.rows}
    out = atomic_write_text(path, stats_csv(o.rows, names), force=force)
    state.status = f"saved the statistics of {count(len(o.rows), 'object')} to {out}{_level_note(state)}"
    return out


def _cell(x) -> str:
    if isinstance(x, float):
        return "" if x != x else f"{x:.4g}"
    return str(x)


class StatisticsEffect(lt.LabelToolEffect):
    """Statistics: Compute, the table, Export CSV."""

    tool = Tool.STATISTICS
    label = "Stats"
    section = "statistics"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, StatsOptions)
        imgui.begin_disabled(st.labels is None)
        if imgui.button("Compute##stats"):
            popup.report(st, compute_stats)
        ui._rect(imgui, "edit:stats_compute")
        imgui.end_disabled()
        if o.rows and o.labels_revision != st.labels_revision:
            imgui.same_line()
            imgui.text_disabled("(the labels changed since: Compute again)")
        # the export row before the table (41 rows push anything under it off the screen), the
        # path as wide as leaves room for the button and the switch
        style = imgui.get_style()
        room = (imgui.calc_text_size("Export CSV").x + 2 * style.frame_padding.x
                + imgui.get_frame_height() + style.item_inner_spacing.x
                + imgui.calc_text_size("overwrite").x + 2 * style.item_spacing.x)
        imgui.set_next_item_width(-room)
        changed, path = imgui.input_text("##statscsv", o.path)
        ui._rect(imgui, "edit:stats_path")
        if changed:
            popup.report(st, set_stats_path, path)
        imgui.same_line()
        imgui.begin_disabled(st.labels is None)
        if imgui.button("Export CSV##stats"):
            popup.report(st, export_csv, o.path, force=ui.panel.force_overwrite)
        ui._rect(imgui, "edit:stats_export")
        imgui.end_disabled()
        imgui.same_line()
        ui.panel.overwrite_checkbox(imgui, "stats")
        if o.rows and imgui.begin_table("##stats", len(HEADERS), imgui.TableFlags_.borders
                                        | imgui.TableFlags_.row_bg):
            for h in HEADERS:
                imgui.table_setup_column(h)
            imgui.table_headers_row()
            for r in o.rows:
                imgui.table_next_row()
                cells = (r.value, lt.name(st, r.value), r.voxels, r.volume_ml, r.mean, r.sd,
                         r.min, r.max, r.surface_mm2)
                for c in cells:
                    imgui.table_next_column()
                    imgui.text(_cell(c))
            imgui.end_table()
        self.draw_job(ui, imgui, st)
