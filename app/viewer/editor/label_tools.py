"""What the Segment Editor's label tools (threshold, scissors, fill between slices, smoothing,
margin, hollow, logical operators) share: each runs one pure operation of
:mod:`tagcast.segmentation.editing` on the labels' compact IDs (a label map like any other, so
no copy in file values is made) and commits the voxels that changed as **one undo step**.

The operations speak label values; here the object's compact ID stands in for its value, and a
new object gets its value added to the table (and a LUT row) inside the same step.  In volumes
of :data:`BACKGROUND_VOXELS` or more an operation on existing objects runs on a thread (a
:class:`LabelToolJob`, with Cancel); :func:`poll_job` commits its result every frame, unless the
labels changed meanwhile (then it is dropped and the status line says so).  The brush's editable
area and intensity range (the Edit tab's masking) limit every tool, as Slicer's masking does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le
from tagcast.model.labels import LabelVolume, has_object
from tagcast.model.state import Edit, ViewerState, label_value
from tagcast.segmentation.errors import SegmentationError
from tagcast.viewer.actions import popup
from tagcast.viewer.editor.effect import Effect
from tagcast.viewer.editor import seed_follow
from tagcast.viewer.editor.history import PendingEdit
from tagcast.viewer.editor.state import add_value, editor, ensure_labels, lut_row, no_preview
from tagcast.viewer.jobs import ProgressJob
from tagcast.wording import count

# From 256³ voxels on, an operation runs on a thread: `python3 -m benchmarks.label_tools_bench`
# (2 loaded cores) puts every tool at 256³ at 0.02-0.71 s CPU (joint smoothing the slowest),
# at 128³ under 0.08 s — below 256³ they stay on the UI thread.
BACKGROUND_VOXELS = 256 ** 3
_JOB = "job"     # the key of the running job in EditorState.options


@dataclass(kw_only=True)
class LabelToolJob(ProgressJob):
    """A label tool's operation on a thread; committed by :func:`poll_job` only if ``labels`` is
    still the state's labels at ``labels_revision``."""

    what: ClassVar[str] = "label tool"
    description: str
    labels: LabelVolume
    labels_revision: int
    status: str | None = None


def options(state: ViewerState, tool, factory):
    """The per-viewer settings of one effect (made by ``factory`` on first use)."""
    store = editor(state).options
    if tool not in store:
        store[tool] = factory()
    return store[tool]


def object_id(state: ViewerState, value, what: str = "object",
              where: str = "the Edit tab's object menu") -> int:
    """The compact ID of an existing object ``value`` (a one-line error when there is none;
    ``where`` says where the user chooses it)."""
    if value is None:
        raise TagcastError(f"choose the {what} first ({where})")
    value = label_value(value)
    if not has_object(state.labels, value):
        raise TagcastError(f"no object with label {value}")
    c = state.labels.compact_of(value)
    if not (state.labels.ids == c).any():   # in the table, but every voxel was taken or erased
        raise TagcastError(f"{what} {value} '{name(state, value)}' has no voxels")
    return c


def _changed_box(before: np.ndarray, after: np.ndarray):
    changed = before != after
    if not changed.any():
        return None
    return le.bbox(changed)


def apply(state: ViewerState, operation, description: str, *, new_value: int | None = None,
          status: str | None = None, background: bool | None = None):
    """Run ``operation(ids, new_id)`` → new IDs (``new_id``: the compact ID of ``new_value``,
    added to the table first when it is new, or None) and commit what changed as one step.

    Returns the Edit, or None (and says so in the status line) when nothing changed — or, in
    the background (volumes of ``BACKGROUND_VOXELS`` or more, never for a new object), the job."""
    no_preview(state)
    lab = ensure_labels(state)
    ed = editor(state)
    if running(state):
        raise TagcastError("a label tool is still running; wait for it or cancel it")
    if background is None:
        background = new_value is None and int(lab.ids.size) >= BACKGROUND_VOXELS
    if background and new_value is None:
        ids = lab.ids
        job = LabelToolJob(fn=lambda progress, cancel: operation(ids, None), description=description,
                           labels=lab, labels_revision=state.labels_revision, status=status).start()
        ed.options[_JOB] = job
        state.status = f"{description}..."
        return job
    pending = PendingEdit(state)          # before a new value changes the table
    new_id = None
    if new_value is not None:
        new_value = label_value(new_value)
        if new_value == 0:
            raise TagcastError("0 is the background; choose an object")
        if new_value not in state.lut.entries:
            pending.lut(new_value, lut_row(state, new_value))
        new_id = add_value(state, new_value)
        lab = state.labels
    try:
        out = operation(lab.ids, new_id)
    except SegmentationError as err:      # the backend's one-line EditingError
        pending.commit(description)       # a new empty object stays undoable
        raise TagcastError(str(err)) from None
    return _commit(state, pending, out, description, status)


def _editable(state: ViewerState, box, before: np.ndarray) -> np.ndarray | None:
    """Where the brush's editable area and intensity range (the Edit tab's masking, which
    Slicer applies to every effect) let a tool change voxels; None: everywhere."""
    ed = state.editor
    if ed is None or (ed.rule == "everywhere" and ed.intensity_range is None):
        return None
    over = None
    if ed.rule == "over":
        if ed.over is None or not has_object(state.labels, ed.over):
            return np.zeros(before.shape, bool)
        over = state.labels.compact_of(ed.over)
    image = state.volume.data[box] if ed.intensity_range is not None else None
    return le.editable(before, rule=ed.rule, over=over, image_block=image,
                       intensity_range=ed.intensity_range)


def _commit(state: ViewerState, pending: PendingEdit, out: np.ndarray, description: str,
            status: str | None) -> Edit | None:
    lab = state.labels
    box = _changed_box(lab.ids, out)
    held = 0                  # voxels the operation changed that the masking kept as they were
    if box is not None:
        before = lab.ids[box].copy()
        ok = _editable(state, box, before)
        after = out[box] if ok is None else np.where(ok, out[box], before)
        if ok is not None:
            held = int(((out[box] != before) & ~ok).sum())
        if np.array_equal(after, before):
            box = None
    seeds = None
    if box is not None:
        lab.ids[box] = after
        pending.add(le.LabelChange(box, before, lab.ids[box].copy()))
        # the seeds on the voxels an object lost go (or follow the voxel's new object), in
        # the same undo step: else the next Grow of that object grew them back
        seeds = seed_follow.follow_voxels(state, box, before)
    edit = seed_follow.commit(state, [pending, seeds], description)
    if box is None:
        state.status = f"{description}: nothing changed"
        if held:
            state.status += f" — {masking_held(state, held)}"
    else:
        n = int((before != lab.ids[box]).sum())
        state.status = status or f"{description}: {count(n, 'voxel')} changed"
        if held:
            state.status += f" ({masking_held(state, held)})"
        state.status += seeds_removed_note(seeds)
    return edit


def seeds_removed_note(seeds: PendingEdit | None) -> str:
    """'; N seed voxels under them removed (…)' when the edit's seed-layer step removed seeds,
    else ''.  The seeds follow the voxels (:mod:`~tagcast.viewer.editor.seed_follow`: a
    background seed under a thresholded object would undo it at the next Grow), but the line said
    only "voxels changed": the CT walk (docs/walk-session10.md) saw the seed count fall from 971
    to 966 at a Threshold with no word why."""
    if seeds is None:
        return ""
    from tagcast.io.seed_codes import is_seed

    gone = sum(int((is_seed(c.before) & ~is_seed(c.after)).sum()) for c, _ in seeds.changes)
    if not gone:
        return ""
    return (f"; {count(gone, 'seed voxel')} under them removed (a seed there would undo "
            "this at the next Grow)")


def masking_held(state: ViewerState, held: int) -> str:
    """Why ``held`` voxels a tool would change were kept: the brush section's masking (editable
    area, intensity range), which applies to every tool — named, so that a cut or fill that
    "changed nothing" is not a mystery."""
    ed = state.editor
    why = []
    if ed.rule == "empty":
        why.append("editable area 'only where empty'")
    elif ed.rule == "over":
        why.append(f"editable area 'only over object {ed.over}'")
    if ed.intensity_range is not None:
        lo, hi = ed.intensity_range
        why.append(f"intensity range {lo:g} … {hi:g}")
    return (f"{count(held, 'voxel')} kept by the brush's {' and '.join(why)} "
            "(the brush section's masking applies to every tool)")


def running(state: ViewerState) -> bool:
    """Whether a label tool works in the background."""
    ed = state.editor
    job = None if ed is None else ed.options.get(_JOB)
    return job is not None and not job.done


def cancel_job(state: ViewerState) -> None:
    """Cancel the running label tool (its result is dropped)."""
    job = editor(state).options.get(_JOB)
    if job is not None:
        job.cancel()


def poll_job(state: ViewerState) -> bool:
    """Every frame: commit a finished background operation (True when it did)."""
    ed = state.editor
    job = None if ed is None else ed.options.get(_JOB)
    if job is None or not job.done:
        return False
    del ed.options[_JOB]
    if job.stopped:
        state.status = f"{job.description}: cancelled"
    elif job.error:
        state.error = job.error
    elif state.labels is not job.labels or state.labels_revision != job.labels_revision:
        state.status = f"{job.description}: dropped, the labels changed while it ran"
    else:
        _commit(state, PendingEdit(state), job.result, job.description, job.status)
        return True
    return False


class LabelToolEffect(Effect):
    """The base of the label tools: options shown only while chosen, no mouse (Scissors takes
    it), the background job committed by :meth:`poll` and shown (with Cancel) by
    :meth:`draw_job`."""

    options_when_chosen = True
    takes_mouse = False

    def poll(self, state: ViewerState, *, grower_factory=None) -> None:
        poll_job(state)

    @staticmethod
    def draw_job(ui, imgui, st: ViewerState) -> None:
        """A progress line and Cancel while a label tool runs in the background."""
        job = st.editor.options.get(_JOB) if st.editor is not None else None
        if job is None or job.done:
            return
        imgui.text(f"{job.description}...")
        imgui.same_line()
        if imgui.button("Cancel##labeltool"):
            popup.report(st, cancel_job)
        ui._rect(imgui, "edit:labeltool_cancel")


def name(state: ViewerState, value) -> str:
    return lut_row(state, int(value)).name if value is not None else ""
