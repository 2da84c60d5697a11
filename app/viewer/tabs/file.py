"""The File tab."""

from __future__ import annotations

import os
from tagcast.viewer import actions
from tagcast.viewer.tabs.base import Tab
from tagcast.model.state import ViewerState


class FileTab(Tab):
    """The File tab: open a volume or labels by path or file dialog, what is open, recent files."""

    name = "File"
    recent_shown: list = []   # (path, name shown) of the last drawn recent-files list

    def draw(self, imgui, st: ViewerState, frame) -> None:
        for kind, label in (("volume", "Open volume"), ("labels", "Open labels")):
            imgui.set_next_item_width(-130)
            _, self.panel.paths[kind] = imgui.input_text(f"##{kind}path", self.panel.paths[kind])
            self._rect(imgui, f"{kind}_path")
            imgui.same_line()
            if imgui.button(label, imgui.ImVec2(-1, 0)):
                if self.panel.paths[kind]:
                    fn = actions.open_volume if kind == "volume" else actions.open_labels
                    actions.report(st, fn, self.panel.paths[kind])
                else:
                    self.panel.open_dialog(kind, label, ["Volumes", "*.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd "
                                                    "*.npy *.npz *.tif *.tiff *.dcm", "All files", "*"])
            self._rect(imgui, f"open_{kind}")
        imgui.text_disabled("empty path: a file dialog; or drop files on the window")
        if st.volume is not None:
            v = st.volume
            imgui.text_wrapped(f"{os.path.basename(v.path) if v.path else 'demo'}: {v.data.shape} "
                               f"{v.data.dtype}, spacing {tuple(round(s, 3) for s in v.spacing)} mm, "
                               f"stored {v.source_orientation}")
        imgui.separator_text("recent files")
        if not st.recent:
            from tagcast.model.state import RecentFiles

            st.recent = RecentFiles().load() or [""]
        self.recent_shown = recent_entries(st.recent)
        for i, (p, shown) in enumerate(self.recent_shown):
            if imgui.selectable(f"{shown}##recent{i}", False)[0]:
                actions.report(st, actions.open_path, p)
            self._rect(imgui, f"recent:{i}")
            if imgui.is_item_hovered():
                imgui.set_tooltip(p)


def recent_entries(paths) -> list[tuple[str, str]]:
    """(path, name shown) for the recent-files list: each file once (the same file reached by
    another spelling or a symlink counts once) and names that tell files apart — two
    ``ct.nii.gz`` in different folders show as ``s01/ct.nii.gz`` and ``s02/ct.nii.gz``."""
    seen, kept = set(), []
    for p in paths:
        if not p:
            continue
        key = os.path.realpath(p)
        if key not in seen:
            seen.add(key)
            kept.append(p)
    names = [os.path.basename(p) for p in kept]
    shown = list(names)
    for i, p in enumerate(kept):
        if names.count(names[i]) > 1:
            parent = os.path.basename(os.path.dirname(p))
            shown[i] = f"{parent}/{os.path.basename(p)}" if parent else p
    return list(zip(kept, shown))
