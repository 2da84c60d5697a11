"""The Segment statistics table: one row per object — voxels, mL, the image's mean / SD / min /
max inside it, the surface area (marching cubes, mm²) — computed on demand (Compute) and
exported as CSV (written atomically; an existing file only with the panel's overwrite box)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.model.label_stats import label_stats
from tagcast.segmentation.editing import stats_csv
from tagcast.viewer import disabled
from tagcast.viewer.actions import popup
from tagcast.viewer.editor import label_tools as lt
from tagcast.viewer.editor.state import EditorState, Tool
from tagcast.wording import count

NO_LABELS = "no labels yet: open a label file, or make an object with New object"
HEADERS = ("value", "name", "voxels", "mL", "mean", "SD", "min", "max", "surface mm²")


@dataclass
class StatsOptions:
    rows: list = field(default_factory=list)
    labels_revision: int | None = None
    path: str = ""
    reveal: bool = False    # scroll the panel to the whole table at its next frame (Compute)
    #: a brick-cache scene's full-resolution measurement (viewer.level0_stats), None elsewhere
    level0: object = None
    on_level0: bool = False  # the rows are level 0's (the file's full resolution)


def compute_stats(state: ViewerState) -> list:
    """The statistics of every object of the labels (file values), kept for the table."""
    lab = state.labels
    if lab is None or lab.n_ids < 2:
        raise TagcastError("no objects to measure")
    image = state.volume.data if state.volume is not None and state.volume.data.ndim == 3 else None
    rows = label_stats(lab, image)      # empty objects too, as tagcast stats lists them
    o = lt.options(state, Tool.STATISTICS, StatsOptions)
    o.rows, o.labels_revision, o.reveal, o.on_level0 = rows, state.labels_revision, True, False
    from tagcast.viewer import level0_stats

    o.level0 = level0_stats.start_for(state)   # a brick-cache scene: measured again at level 0
    state.status = f"statistics of {count(len(rows), 'object')}{_level_note(state)}"
    return rows


def poll_level0(state: ViewerState) -> bool:
    """Every frame: once the full-resolution measurement is done, its rows replace the coarse
    level's (True then).  Rows of labels changed since Compute are not put in."""
    o = lt.options(state, Tool.STATISTICS, StatsOptions)
    job = o.level0
    if job is None or o.on_level0 or job.rows is None:
        return False
    if o.labels_revision != state.labels_revision:
        return False
    o.rows, o.on_level0 = job.rows, True
    state.status = f"statistics of {count(len(o.rows), 'object')}{_level_note(state)}"
    return True


def level0_line(state: ViewerState) -> str:
    """The line under Compute in a brick-cache scene: measuring full resolution (and how far),
    measured, or why not ('' elsewhere)."""
    o = lt.options(state, Tool.STATISTICS, StatsOptions)
    job = o.level0
    if job is None or not o.rows:
        return ""
    if o.on_level0:
        return "measured on level 0 (the file's full resolution)"
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    level = f"level {fine.level}" if fine is not None else "the shown level"
    if job.error:
        return f"level 0 could not be measured: {job.error}; the table is {level}'s"
    return (f"measuring full resolution (level 0)... {100 * job.fraction:.0f} %; until then the "
            f"table is {level}'s, an estimate")


def _level_note(state: ViewerState) -> str:
    """Where the table is made on a brick-cache scene's coarse level (the state's labels), what
    its voxel counts count — the file's voxels are finer (mL are the same either way)."""
    from tagcast.viewer.fine_levels import fine_levels

    fine = fine_levels(state)
    if fine is None:
        return ""
    o = lt.options(state, Tool.STATISTICS, StatsOptions)
    if o.on_level0:
        return " (measured on level 0, the file's full resolution)"
    f = fine.factor
    note = f" (on level {fine.level}, whose voxels are {f}×{f}×{f} of the file's"
    return note + ("; measuring full resolution...)" if o.level0 is not None else ")")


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
    poll_level0(state)
    if o.level0 is not None and not o.on_level0 and o.level0.error is None:
        # a CSV is read as the file's figures: not the coarse level's estimate
        raise TagcastError(f"the statistics are being measured at full resolution "
                           f"({100 * o.level0.fraction:.0f} %); export when the table says "
                           "'measured on level 0'")
    names = {r.value: lt.name(state, r.value) for r in o.rows}
    out = atomic_write_text(path, stats_csv(o.rows, names), force=force)
    state.status = f"saved the statistics of {count(len(o.rows), 'object')} to {out}{_level_note(state)}"
    return out


#: decimals per column (None: text or whole numbers as they are): mL, mean, SD to 0.1, the
#: surface in whole mm² — never the 4-digit exponent form ("2.61e+05" read as a cut number)
DECIMALS = (None, None, None, 1, 1, 1, None, None, 0)


def _cell(x, decimals=None) -> str:
    """One table cell: NaN empty, integral numbers whole, the others to ``decimals`` places."""
    if isinstance(x, (float, np.floating)):
        if x != x:
            return ""
        if decimals is None:
            return str(int(x)) if float(x).is_integer() else f"{x:.1f}"
        return f"{x:.{decimals}f}"
    return str(x)


class StatisticsEffect(lt.LabelToolEffect):
    """Statistics: Compute, the table, Export CSV."""

    tool = Tool.STATISTICS
    label = "Stats"
    section = "statistics"

    def draw_options(self, ui, imgui, st: ViewerState, ed: EditorState) -> None:
        o = lt.options(st, self.tool, StatsOptions)
        poll_level0(st)
        why = None if st.labels is not None else NO_LABELS
        disabled.begin(imgui, why)
        if imgui.button("Compute##stats"):
            popup.report(st, compute_stats)
        ui._rect(imgui, "edit:stats_compute")
        disabled.end(imgui, ui.panel, why, "edit:stats_compute", line=True)
        if o.rows and o.labels_revision != st.labels_revision:
            imgui.same_line()
            imgui.text_disabled("(the labels changed since: Compute again)")
        if level0_line(st):
            imgui.text_wrapped(level0_line(st))
            ui._rect(imgui, "edit:stats_level0")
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
        disabled.begin(imgui, why)
        if imgui.button("Export CSV##stats"):
            popup.report(st, export_csv, o.path, force=ui.panel.force_overwrite)
        ui._rect(imgui, "edit:stats_export")
        disabled.end(imgui, ui.panel, why, "edit:stats_export")
        imgui.same_line()
        ui.panel.overwrite_checkbox(imgui, "stats")
        if o.rows:
            self._table(ui, imgui, st, o.rows)
            if o.reveal:     # the section sits low in the tab: the table ran off the bottom
                o.reveal = False
                imgui.set_scroll_here_y(1.0)
        self.draw_job(ui, imgui, st)

    @staticmethod
    def _table(ui, imgui, st: ViewerState, rows) -> None:
        """The table: every column as wide as its widest cell (nothing cut: the panel is 460
        units and 9 columns of a 41-organ CT did not fit, the surface read "2.61e+"), scrolled
        sideways and down inside its own box, the header row and the names kept in view."""
        flags = (imgui.TableFlags_.borders | imgui.TableFlags_.row_bg
                 | imgui.TableFlags_.sizing_fixed_fit | imgui.TableFlags_.scroll_x
                 | imgui.TableFlags_.scroll_y)
        row_h = imgui.get_text_line_height_with_spacing() + 2 * imgui.get_style().cell_padding.y
        height = row_h * (min(len(rows), 12) + 1) + imgui.get_style().scrollbar_size + 4
        if not imgui.begin_table("##stats", len(HEADERS), flags, imgui.ImVec2(0, height)):
            return
        imgui.table_setup_scroll_freeze(2, 1)
        for h in HEADERS:
            imgui.table_setup_column(h)
        imgui.table_next_row(imgui.TableRowFlags_.headers)
        for i, h in enumerate(HEADERS):
            imgui.table_set_column_index(i)
            imgui.table_header(h)
            ui._rect(imgui, f"edit:stats_head:{i}")
        for n, r in enumerate(rows):
            imgui.table_next_row()
            cells = (r.value, lt.name(st, r.value), r.voxels, r.volume_ml, r.mean, r.sd,
                     r.min, r.max, r.surface_mm2)
            for i, (c, d) in enumerate(zip(cells, DECIMALS)):
                imgui.table_next_column()
                imgui.text(_cell(c, d))
                ui._rect(imgui, f"edit:stats_cell:{n}:{i}")
        imgui.end_table()
        ui._rect(imgui, "edit:stats_table")
