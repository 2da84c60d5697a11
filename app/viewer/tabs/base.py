"""What every panel tab shares: its panel (shared UI state and dialogs) and the widget helpers."""

from __future__ import annotations

import numpy as np
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import lut


def rgba_u32(rgba) -> int:
    """An RGBA tuple (0–1) as ImGui's packed ABGR colour."""
    r, g, b, a = (int(max(0, min(1, c)) * 255 + 0.5) for c in rgba)
    return (a << 24) | (b << 16) | (g << 8) | r


class Tab:
    """One tab of the panel.  Subclasses set ``name`` and implement :meth:`draw`; :meth:`poll`
    runs every frame, panel shown or not; :meth:`release` frees GL objects the tab owns."""

    name = ""

    def __init__(self, panel):
        self.panel = panel

    def draw(self, imgui, st: ViewerState, frame) -> None:
        raise NotImplementedError

    def poll(self, st: ViewerState) -> None:
        """Apply work that finished in the background (nothing by default)."""

    def release(self) -> None:
        """Free the tab's GL objects (none by default)."""

    # ---- widget helpers ---------------------------------------------------------------------
    def _rect(self, imgui, name: str) -> None:
        """Record the last widget's screen rectangle as ``panel.rects[name]`` (tests click it)."""
        self.panel.rect(imgui, name)

    def _seal_if_released(self, imgui, st: ViewerState) -> None:
        """End an undo step when the user lets go of a drag (one step per drag, not per frame)."""
        if imgui.is_item_deactivated():
            lut.seal(st)

    def _texture(self, frame, attr: str, rgba: np.ndarray):
        """(Re)upload an RGBA picture into a texture owned by this tab, kept in ``self.<attr>``."""
        from tagcast.renderer.textures import write_rgba_picture

        tex = write_rgba_picture(frame.ctx, getattr(self, attr), rgba)
        setattr(self, attr, tex)
        return tex
