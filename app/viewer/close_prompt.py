"""Nothing lost, in the window: closing with unsaved work asks (Save / Discard / Cancel), and an
autosave left by a crash is offered back when its volume is opened again.

:class:`NothingLost` belongs to the host (:class:`tagcast.viewer.host.ViewerHost`): every frame
:meth:`NothingLost.poll` runs the autosave (:mod:`tagcast.viewer.autosave`) and
:meth:`NothingLost.draw` its two modals; the host asks :meth:`NothingLost.may_close` before it
lets the window close (the window's close button, Ctrl+Q through ``state.quit_requested``).
"""

from __future__ import annotations

import os
from contextlib import contextmanager

from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.viewer import autosave
from tagcast.viewer.actions import files

UNSAVED = "Unsaved edits"
RESTORE = "Restore autosave"

#: the modal's field and box colours: the style's frame colour on the modal's near-black
#: background was 26 on 23 (out of 255) — the overwrite box and the file field could not be
#: seen (under Xvfb, 1280×800).  This grey, with a light 1-px border, stands out ≥ 3:1 (WCAG's
#: contrast for a control) against that background; hovered and pressed a step lighter.
FIELD_BG = (0.42, 0.42, 0.42, 1.0)
FIELD_HOVERED = (0.50, 0.50, 0.50, 1.0)
FIELD_ACTIVE = (0.56, 0.56, 0.56, 1.0)
FIELD_BORDER = (0.80, 0.80, 0.80, 1.0)


def default_save_path(st: ViewerState) -> str:
    """Where Save proposes to write: the file the labels were opened from or last saved to in
    this session (``--labels work.seg.nrrd``), or
    the scene the volume was opened from or saved as (``NAME.tagcast.json``), whichever is the
    later — Save saves it again; else beside the volume, ``<stem>-labels.seg.nrrd`` (a Slicer
    segmentation keeps names and colours), with a number added while the name is taken — in
    the working folder when the volume's folder is read-only."""
    from tagcast.viewer.actions.scene_file import current_scene
    from tagcast.viewer.editor import region

    if region.active(st) is not None:   # a brick-cache scene's box: back into its label image
        return region.label_image_path(st)
    if files.last_labels_file(st):
        return files.last_labels_file(st)
    if current_scene(st):
        return current_scene(st)
    vol = st.volume
    path = getattr(vol, "path", None) if vol is not None else None
    folder = os.path.dirname(os.path.abspath(str(path))) if path else os.getcwd()
    if not files.writable(folder):       # a read-only data folder: the working folder instead
        folder = os.getcwd() if files.writable(os.getcwd()) else os.path.expanduser("~")
    stem = os.path.basename(os.path.normpath(str(path))) if path else "tagcast"
    for ext in (".nii.gz", ".nii", ".nrrd", ".mha", ".mhd", ".npy", ".npz", ".tif", ".tiff",
                ".ome.zarr", ".zarr"):
        if stem.lower().endswith(ext):
            stem = stem[: -len(ext)]
            break
    candidate, n = os.path.join(folder, f"{stem}-labels.seg.nrrd"), 2
    while os.path.lexists(candidate):
        candidate, n = os.path.join(folder, f"{stem}-labels-{n}.seg.nrrd"), n + 1
    return candidate


class NothingLost:
    """The close prompt and the autosave of one viewer."""

    def __init__(self, keeper: autosave.Autosave | None = None):
        self.autosave = keeper or autosave.Autosave()
        self.asking = False           # the "Unsaved edits" modal is up
        self.confirmed = False        # the user chose Save (and it worked) or Discard
        self.path = ""
        self.force = False
        self.message = ""

    # ---- the host's questions ------------------------------------------------------------------
    def may_close(self, st: ViewerState) -> bool:
        """True when the viewer may close now; otherwise the prompt opens and False."""
        if self.confirmed or not self._unsaved(st):
            return True
        if not self.asking:
            self.asking, self.message = True, ""
            self.path = default_save_path(st)
        return False

    @staticmethod
    def _unsaved(st: ViewerState) -> bool:
        # a grow preview on show asks too: closing would drop it without a word
        return st.volume is not None and (st.history.unsaved or _preview(st) is not None)

    def poll(self, st: ViewerState) -> None:
        """Every frame: the autosave (see :mod:`tagcast.viewer.autosave`)."""
        self.autosave.poll(st)
        if self.autosave.error:
            st.status, self.autosave.error = self.autosave.error, None

    def closing(self, st: ViewerState) -> None:
        """The viewer closes: a clean end removes this viewer's autosave; unsaved work (a close
        the prompt did not see, e.g. a signal) is snapshotted once more instead.  A snapshot
        left by a crash that was never answered (a scripted run on the same volume, a window
        closed while the offer was up) is kept for the next opening, and so is a restored one
        whose Restore was undone (the work is as opened, but the restored edits are in no file)."""
        self.autosave.join(10.0)
        if st.volume is None:
            return
        if self._unsaved(st) and not self.confirmed:
            self.autosave.save_now(st, ended="closed")   # the offer says it was a close, not a crash
        elif self.autosave.owns(st.volume) and not self.confirmed \
                and self.autosave.restore_undone(st.history):
            # Restore, then Ctrl+Z: the work is as opened, but the restored edits are in no
            # file — the snapshot is their only copy, offered again next time
            autosave.mark_kept(st.volume, "undone")
        elif self.autosave.owns(st.volume):
            autosave.remove(st.volume)

    # ---- the user's answers ----------------------------------------------------------------------
    def save(self, st: ViewerState, path: str, force: bool = False, *,
             accept: bool = False) -> bool:
        """Save the labels to ``path``, then close; False (and the reason shown) if it failed.

        With a grow preview on show, Save writes the *accepted* labels and the seeds, not the
        preview (it is not an edit until Accept: the labels saved are the ones the autosave
        keeps too); ``accept`` (the prompt's *Accept and save*) accepts it first."""
        from tagcast.scene_file import is_scene_name
        from tagcast.viewer.actions import scene_file
        from tagcast.viewer.editor import region

        if accept and not self._accept(st):
            return False
        try:
            with _without_preview(st, region_write=region.active(st) is not None
                                  and path == region.label_image_path(st)):
                if region.active(st) is not None and path == region.label_image_path(st):
                    region.write_back(st)     # the edit region: into the OME-Zarr's label image
                elif is_scene_name(path):   # the whole scene (the open one is saved over: the same)
                    same = scene_file.current_scene(st) == os.path.abspath(os.path.expanduser(path))
                    scene_file.save_scene(st, path, force=force or same)
                else:              # the file saved to before is saved over, as the scene is
                    same = files.last_labels_file(st) == files.labels_file_name(path)
                    files.save_labels_file(st, path, force=force or same)
        except TagcastError as err:
            self.message = str(err)
            return False
        st.history.mark_saved()
        autosave.remove(st.volume)
        self.asking, self.confirmed = False, True
        st.quit_requested = True
        return True

    def _accept(self, st: ViewerState) -> bool:
        """Accept the grow preview on show (one undo step, as the Edit tab's Accept); False, with
        the reason shown, while the grow of the last strokes is still to come."""
        from tagcast.viewer.editor import grow_preview

        if _preview(st) is None:
            return True
        if not grow_preview.preview_is_current(st):
            self.message = ("the grow of the last strokes is still running: wait until it is on "
                            "show, then press Accept and save again (Save keeps only what is "
                            "accepted)")
            return False
        return grow_preview.accept(st)

    def preview_line(self, st: ViewerState) -> str:
        """What the prompt says of a grow preview on show ('' when none): which objects it
        grows, that Save leaves it out, and what Accept and save does."""
        from tagcast.viewer.editor.grow_preview import pending_values

        if _preview(st) is None:
            return ""
        names = ", ".join(st.entry(v).name for v in pending_values(st)) or "the seeded objects"
        return (f"A grow preview of {names} is on show and not accepted. Save writes the accepted "
                "objects and the seeds without it (Grow shows it again from the saved seeds); "
                "Accept and save keeps the preview as accepted first; Discard drops both.")

    def discard(self, st: ViewerState) -> None:
        """Close without saving (the autosave goes too: the user chose to drop the work)."""
        autosave.remove(st.volume)
        self.asking, self.confirmed = False, True
        st.quit_requested = True

    def cancel(self) -> None:
        self.asking = False

    def restore(self, st: ViewerState) -> None:
        """Restore the snapshot on offer; the volume's other snapshots stay for the next
        opening (the status line says so)."""
        snap, self.autosave.offer = self.autosave.offer, None
        waiting, self.autosave.waiting = self.autosave.waiting, []
        if snap is not None:
            snap = autosave.take_main_slot(st.volume, snap)   # one set aside: the volume's own now
            autosave.restore(st, snap)
            # a clean end after this removes it, unless the Restore was undone (restore_undone)
            self.autosave.adopt(st.volume, st.history)
            if waiting:
                st.status += (f"; {_more(len(waiting))} of this volume {'is' if len(waiting) == 1 else 'are'} "
                              "kept (offered at the next opening)")

    def drop_offer(self, st: ViewerState) -> None:
        """Discard the snapshot on offer (only it); the next one waiting is offered then."""
        snap, self.autosave.offer = self.autosave.offer, None
        if snap is not None:
            autosave.remove_snapshot(st.volume, snap)
        if self.autosave.waiting:
            self.autosave.offer, self.autosave.waiting = (self.autosave.waiting[0],
                                                          self.autosave.waiting[1:])

    def waiting_line(self) -> str:
        """What the Restore modal says of the volume's other snapshots ('' when none)."""
        waiting = self.autosave.waiting
        if not waiting:
            return ""
        held = "; ".join(w.describe() + (", restored once and then undone"
                                          if autosave.is_set_aside(w) else "") for w in waiting)
        return (f"{_more(len(waiting))} of this volume {'waits' if len(waiting) == 1 else 'wait'}: "
                f"{held}. Discard this one to see {'it' if len(waiting) == 1 else 'the next'}; "
                "Restore keeps {} for the next opening.".format("it" if len(waiting) == 1 else "them"))

    # ---- the modals ----------------------------------------------------------------------------
    def draw(self, imgui, st: ViewerState, panel) -> None:
        """The two modals (one at a time); ``panel`` records the buttons' rectangles."""
        if self.asking:
            self._draw_unsaved(imgui, st, panel)
        elif self.autosave.offer is not None:
            self._draw_restore(imgui, st, panel)

    @staticmethod
    def _begin_modal(imgui, name: str) -> bool:
        """Open (once) and begin the modal ``name``; True while it is up."""
        if not imgui.is_popup_open(name):
            imgui.open_popup(name)
        opened, _ = imgui.begin_popup_modal(name, None, imgui.WindowFlags_.always_auto_resize)
        return opened

    @staticmethod
    def _button(imgui, panel, label: str, rect: str) -> bool:
        """One of a modal's buttons, all one width, its rectangle recorded as ``rect``."""
        clicked = imgui.button(label, imgui.ImVec2(110, 0))
        panel.rect(imgui, rect)
        return clicked

    def _draw_unsaved(self, imgui, st: ViewerState, panel) -> None:
        if not self._begin_modal(imgui, UNSAVED):
            return
        imgui.push_text_wrap_pos(imgui.get_font_size() * 35)
        imgui.text_wrapped("The labels or seeds have edits that are not saved."
                           if st.history.unsaved else "Nothing accepted is unsaved.")
        if self.preview_line(st):
            imgui.text_wrapped(self.preview_line(st))
        imgui.pop_text_wrap_pos()
        _push_visible_fields(imgui)
        imgui.set_next_item_width(420)
        _, self.path = imgui.input_text("file##unsaved", self.path)
        panel.rect(imgui, "unsaved:path")
        _, self.force = imgui.checkbox("overwrite##unsaved", self.force)
        panel.rect(imgui, "unsaved:overwrite")
        _pop_visible_fields(imgui)
        if self.message:
            imgui.push_text_wrap_pos(imgui.get_font_size() * 35)
            imgui.text_wrapped(self.message)
            imgui.pop_text_wrap_pos()
        if self._button(imgui, panel, "Save", "unsaved:save"):
            if self.save(st, self.path.strip(), force=self.force):
                imgui.close_current_popup()
        if self.preview_line(st):
            imgui.same_line()
            if imgui.button("Accept and save", imgui.ImVec2(150, 0)) \
                    and self.save(st, self.path.strip(), force=self.force, accept=True):
                imgui.close_current_popup()
            panel.rect(imgui, "unsaved:accept_save")
        imgui.same_line()
        if self._button(imgui, panel, "Discard", "unsaved:discard"):
            self.discard(st)
            imgui.close_current_popup()
        imgui.same_line()
        if self._button(imgui, panel, "Cancel", "unsaved:cancel") \
                or imgui.is_key_pressed(imgui.Key.escape):
            self.cancel()
            imgui.close_current_popup()
        imgui.end_popup()

    def _draw_restore(self, imgui, st: ViewerState, panel) -> None:
        if not self._begin_modal(imgui, RESTORE):
            return
        imgui.push_text_wrap_pos(imgui.get_font_size() * 35)   # a reason it cannot be restored is long
        imgui.text_wrapped(f"This volume has {self.autosave.offer.describe()}.")
        imgui.text_wrapped(self.autosave.offer.how_kept())    # a close or a crash, as it was
        if self.waiting_line():      # another snapshot: an undone Restore's work, set aside
            imgui.text_wrapped(self.waiting_line())
        imgui.pop_text_wrap_pos()
        if self._button(imgui, panel, "Restore", "restore:restore"):
            try:
                self.restore(st)
            except TagcastError as err:
                st.error = str(err)
            imgui.close_current_popup()
        imgui.same_line()
        if self._button(imgui, panel, "Discard##restore", "restore:discard"):
            self.drop_offer(st)
            imgui.close_current_popup()
        imgui.end_popup()


def _preview(st: ViewerState):
    """The grow preview on show (:class:`~tagcast.viewer.editor.state.GrowPreview`), or None."""
    ed = getattr(st, "editor", None)
    return getattr(ed, "preview", None)


@contextmanager
def _without_preview(st: ViewerState, *, region_write: bool = False):
    """While the body saves, the accepted work is what is saved (the labels and lookup table
    from before a grow preview: :func:`tagcast.viewer.actions.files.accepted_only`).  A
    write-back of a brick-cache edit region refuses while a preview is on show, and reads more
    of the state than the labels: there the preview is discarded instead (quietly: the seeds
    stay, and Grow brings it back)."""
    p = _preview(st)
    if p is not None and st.labels is p.labels and region_write:
        from tagcast.viewer.editor import grow_preview

        grow_preview.discard(st, quiet=True)
        yield
        return
    with files.accepted_only(st):
        yield


def _more(n: int) -> str:
    """'1 more autosave', '2 more autosaves'."""
    return f"{n} more autosave{'' if n == 1 else 's'}"


def _push_visible_fields(imgui) -> None:
    """The next fields and boxes in :data:`FIELD_BG` with a border (undone by the pop)."""
    for col, rgba in ((imgui.Col_.frame_bg, FIELD_BG), (imgui.Col_.frame_bg_hovered, FIELD_HOVERED),
                      (imgui.Col_.frame_bg_active, FIELD_ACTIVE), (imgui.Col_.border, FIELD_BORDER)):
        imgui.push_style_color(col, imgui.ImVec4(*rgba))
    imgui.push_style_var(imgui.StyleVar_.frame_border_size, 1.0)


def _pop_visible_fields(imgui) -> None:
    imgui.pop_style_var()
    imgui.pop_style_color(4)
