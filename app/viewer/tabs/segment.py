"""The Segment tab: the paper's automatic segmentation, run in the background."""

from __future__ import annotations

from dataclasses import fields as dc_fields

import numpy as np
from tagcast.model.state import ViewerState
from tagcast.viewer import disabled
from tagcast.viewer.actions import files, popup, scene
from tagcast.viewer.tabs.base import Tab
from tagcast.wording import count


class SegmentTab(Tab):
    """The Segment tab: parameters, preview on this slice, run on the volume (per-phase progress,
    Cancel), the trained SOM map, save labels."""

    name = "Segment"

    def __init__(self, panel):
        super().__init__(panel)
        self.job = None                       # SegmentJob
        self.k = 5
        self.seg_params = None
        self.param_error = None
        self.preview = None                   # RGBA preview of the last slice segmentation
        self._preview_tex = None
        self._som_tex = None
        self.som_rgba = None
        self._volume_revision = None          # the volume the preview and the map belong to
        self.cancel_requested = False         # Cancel pressed for the current job

    def _params(self):
        if self.seg_params is None:
            try:
                from tagcast.segmentation import SegmentParams

                self.seg_params = SegmentParams()
            except Exception:  # noqa: BLE001 - backend not importable: the tab says so
                self.seg_params = False
        return self.seg_params or None

    def draw(self, imgui, st: ViewerState, frame) -> None:
        params = self._params()
        if params is None:
            imgui.text_wrapped("The segmentation backend is not available in this build.")
            return
        changed, k = imgui.slider_int("k (clusters)", self.k, 2, 16)
        if changed:
            self.k = k
        self._param_widgets(imgui, params)
        busy = self.job is not None and self.job.running
        why = ("a segmentation is running: wait for it, or Cancel it" if busy else
               "no image to segment: open a volume (File tab)" if st.volume is None else None)
        disabled.begin(imgui, why)
        if imgui.button("Preview on this slice"):
            self._preview(st)
        self._rect(imgui, "seg_preview")
        disabled.explain(imgui, self.panel, why, "seg_preview")
        imgui.same_line()
        if imgui.button("Run on the volume"):
            popup.report(st, self._start_job)
        self._rect(imgui, "seg_run")
        disabled.end(imgui, self.panel, why, "seg_run")
        # Cancel sits on the Run row, always drawn (disabled when idle): phase bars appearing
        # under it never move it away from the mouse
        imgui.same_line()
        why = ("nothing to cancel: no segmentation is running" if not busy else
               "cancelling: the running phase stops at its next check" if self.cancel_requested
               else None)
        disabled.begin(imgui, why)
        if imgui.button("Cancel"):
            self._cancel()
        self._rect(imgui, "seg_cancel")
        disabled.end(imgui, self.panel, why, "seg_cancel")
        if self.job is not None:
            if self.cancel_requested:
                imgui.text("cancelled" if not busy else
                           "cancelled (the running phase stops at its next check; nothing is applied)")
            else:
                for name, frac in self.job.snapshot():
                    imgui.progress_bar(frac, imgui.ImVec2(-1, 0), f"{name} {frac * 100:.0f}%")
                if self.job.error:
                    imgui.text_wrapped(self.job.error)
        if self.preview is not None:
            tex = self._texture(frame, "_preview_tex", self.preview)
            imgui.text("slice preview")
            w = min(imgui.get_content_region_avail().x, 240)
            imgui.image(imgui.ImTextureRef(tex.glo),
                        imgui.ImVec2(w, w * self.preview.shape[0] / self.preview.shape[1]))
        if self.som_rgba is not None:
            tex = self._texture(frame, "_som_tex", self.som_rgba)
            imgui.text("trained SOM map")
            imgui.image(imgui.ImTextureRef(tex.glo), imgui.ImVec2(160, 160))
            self._rect(imgui, "som")
        imgui.separator_text("save labels")
        imgui.set_next_item_width(-190)
        _, self.panel.paths["save_labels"] = imgui.input_text("##savelab", self.panel.paths["save_labels"])
        self._rect(imgui, "save_labels_path")
        imgui.same_line()
        why = None if st.labels is not None else "no labels to save yet: Run on the volume first"
        disabled.begin(imgui, why)
        if imgui.button("Save"):
            if self.panel.paths["save_labels"]:
                popup.report(st, files.save_labels_file, self.panel.paths["save_labels"],
                               force=self.panel.force_overwrite)
            else:
                self.panel.save_dialog("save_labels", "Save the labels")
        self._rect(imgui, "save_labels")
        disabled.end(imgui, self.panel, why, "save_labels")
        imgui.same_line()
        self.panel.overwrite_checkbox(imgui, "seg")

    def _param_widgets(self, imgui, params) -> None:
        """Widgets for the SegmentParams fields: choices as combos, bool, int, float; an edit that
        fails the params' own validation is undone and shown under the widgets."""
        try:
            from tagcast.segmentation.params import _CHOICES as choices
        except ImportError:
            choices = {}
        if not imgui.collapsing_header("parameters"):
            return
        for f in dc_fields(params):
            v = getattr(params, f.name)
            if f.name in choices:
                opts = list(choices[f.name])
                changed, i = imgui.combo(f.name, opts.index(v) if v in opts else 0, opts)
                nv = opts[i]
            elif isinstance(v, bool):
                changed, nv = imgui.checkbox(f.name, v)
            elif isinstance(v, int):
                changed, nv = imgui.input_int(f.name, v)
            elif isinstance(v, float):
                changed, nv = imgui.input_float(f.name, v, 0.0, 0.0, "%.4g")
            else:
                imgui.text_disabled(f"{f.name}: {v!r}")
                continue
            if changed:
                setattr(params, f.name, nv)
                try:
                    params.validate()
                    self.param_error = None
                except Exception as err:  # noqa: BLE001 - SegmentationError: keep the old value
                    setattr(params, f.name, v)
                    self.param_error = str(err)
        if getattr(self, "param_error", None):
            imgui.text_wrapped(self.param_error)

    def _preview(self, st: ViewerState) -> None:
        from tagcast.model import slices
        from tagcast.viewer.segment_job import preview_slice

        k_index = int(st.cursor[2])
        img = slices.extract(st.volume.data, "axial", k_index).astype(np.float32)
        try:
            res = preview_slice(img, self.k, self._params(),
                                spacing=slices.pixel_spacing(st.volume.spacing, "axial"))
        except Exception as err:  # noqa: BLE001 - a failed preview is a message, not a crash
            st.error = f"preview failed: {err}"
            return
        lab = np.asarray(res.labels)
        from tagcast.model.lut import default_colour

        uniq = np.unique(lab)
        table = np.zeros((int(uniq.max()) + 1, 4), np.float32)
        for u in uniq:
            if u:
                table[u] = default_colour(int(u))
        grey = slices.window_level(img, st.window, st.level)
        self.preview = slices.overlay(grey, lab.astype(np.int64), table, 0.5)
        cb = getattr(res, "som_codebook", None)
        if cb is not None:
            self._set_som(cb)

    def _set_som(self, cb) -> None:
        from tagcast.viewer.segment_job import som_image

        try:
            self.som_rgba = som_image(cb)
        except Exception:  # noqa: BLE001 - an odd codebook shape: no picture
            self.som_rgba = None

    def _start_job(self, st: ViewerState) -> None:
        import copy

        from tagcast.viewer.fine_levels import check_editable
        from tagcast.viewer.segment_job import SegmentJob

        check_editable(st)      # its result would replace a brick-cache scene's coarse labels
        # the run gets its own copy: the user may keep editing the parameters while it runs
        params = copy.deepcopy(self._params())
        self.cancel_requested = False
        self.job = SegmentJob(st.volume.data, self.k, params, spacing=st.volume.spacing).start()

    def _cancel(self) -> None:
        """Cancel at once as far as the user sees: the run's result will not be applied, the
        panel says so in this frame; the worker thread stops at the pipeline's next check."""
        self.job.cancel()
        self.cancel_requested = True

    def poll(self, st: ViewerState) -> None:
        self._forget_other_volume(st)
        self._poll_job(st)

    def _forget_other_volume(self, st: ViewerState) -> None:
        """A newly opened volume drops the previous one's slice preview and SOM map."""
        if st.volume_revision != self._volume_revision:
            self._volume_revision = st.volume_revision
            self.preview = None
            self.som_rgba = None

    def _poll_job(self, st: ViewerState) -> None:
        job = self.job
        if job is None or not job.done or getattr(job, "_taken", False):
            return
        job._taken = True
        if self.cancel_requested:
            return   # finished after Cancel: the result is dropped
        if job.result is not None:
            from tagcast.model.labels import labels_from_array

            res = job.result
            labels = labels_from_array(np.asarray(res.labels), affine=st.volume.affine,
                                       spacing=st.volume.spacing, metadata={"source": "segmentation"})
            popup.report(st, scene.replace_labels, labels, see_through_lut(labels), "segmentation")
            cb = getattr(res, "som_codebook", None)
            if cb is not None:
                self._set_som(cb)
            st.status = f"segmentation: {count(labels.n_ids - 1, 'object')} (Ctrl+Z undoes)"
        elif job.error:
            st.error = job.error

    def release(self) -> None:
        for attr in ("_preview_tex", "_som_tex"):
            tex = getattr(self, attr)
            if tex is not None:
                tex.release()
                setattr(self, attr, None)


#: opacity of the smallest and of the largest automatic class (see :func:`see_through_lut`)
SMALL_CLASS_ALPHA = 0.6
LARGE_CLASS_ALPHA = 0.04


def see_through_lut(labels):
    """Default look of automatic classes: the default colours, with opacities that let the
    user see in.  At alpha 1.0 the outer shell (skin, fat: the largest classes) hid everything
    inside; here the opacity falls with the class's size, from SMALL_CLASS_ALPHA for the
    smallest class to LARGE_CLASS_ALPHA for the largest (log-scaled in between)."""
    from tagcast.model.lut import LookupTable

    lut = LookupTable.for_values(labels.values)
    counts = np.asarray(labels.counts(), np.float64)[1:]
    if not len(counts):
        return lut
    logs = np.log(np.maximum(counts, 1.0))
    span = logs.max() - logs.min()
    for v, lc in zip(labels.values[1:], logs):
        t = (lc - logs.min()) / span if span > 0 else 0.0
        alpha = SMALL_CLASS_ALPHA * (LARGE_CLASS_ALPHA / SMALL_CLASS_ALPHA) ** t
        e = lut.entry(int(v))
        lut.update(int(v), rgba=tuple(e.rgba[:3]) + (float(alpha),))
    return lut
