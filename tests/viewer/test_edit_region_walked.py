"""What the session-8 walk (WALK5) met in the edit region, in the real window.

* 'Edit region around object' on an object too big named "a region edge of at most 248
  voxels"; typed into the edge field, 'Edit region here' was refused again ("at most 237"):
  the edge was fitted to the object's box (218 voxels in y), not to a box of that edge.
* The Edit tab's line "Editing region 192×192×192 … (x 805–996, …)" showed 'x 805?996': the
  panel's font (ProggyClean, Latin-1) has no en dash, and the line did not go through
  :func:`tagcast.viewer.glyphs.on_screen` as the status line does."""

from __future__ import annotations

import os
import re

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest  # noqa: E402

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.viewer.editor import region  # noqa: E402
from tests.viewer.test_edit_region import HANG_S, _open, _write  # noqa: E402


@pytest.fixture
def zarr_image(tmp_path):
    return _write(tmp_path / "ct.ome.zarr")


def test_the_edge_a_refusal_names_is_one_edit_region_here_can_take(zarr_image, monkeypatch):
    st = _open(zarr_image)
    monkeypatch.setattr(region, "memory_budget", lambda: 30 ** 3 * region.EDIT_BYTES_PER_VOXEL)
    flat = (slice(10, 70), slice(30, 50), slice(2, 62))        # 60×20×60: an object's flat box
    with pytest.raises(TagcastError) as err:
        region.enter_region(st, box=flat)
    edge = int(re.search(r"at most (\d+) voxels", str(err.value)).group(1))
    region.enter_region(st, edge=edge)                            # what the line told the user
    assert st.volume.data.shape == (edge,) * 3


def test_the_region_line_draws_only_glyphs_the_font_has(gl_ctx, zarr_image, tmp_path, monkeypatch):
    from tagcast.viewer.headless_ui import HeadlessUI

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    st = _open(zarr_image)
    ui = HeadlessUI(st, (1100, 720), ctx=gl_ctx)
    try:
        ui.frame_ui.panel.tab = "Edit"
        ui.frame()
        row = ui.frame_ui.panel.tabs["Edit"].region_row
        row.edge = 40
        ui.click_widget("edit:region:here")
        assert row.pending is not None and row.pending.wait(HANG_S)
        for _ in range(3):
            ui.frame()
        assert region.active(st) is not None
        line = row.line_shown
        assert "–" in region.active(st).describe()            # the message keeps its typography
        assert line.startswith("Editing region 40×40×40") and "(x 30-69, y 22-61, z 14-53)" in line, line
        font = ui.imgui.get_font()
        assert [c for c in line if c.strip() and not font.is_glyph_in_font(ord(c))] == []
    finally:
        ui.release()
