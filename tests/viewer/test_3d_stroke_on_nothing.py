"""A stroke in the 3D view with nothing under the mouse says so (WALK, session 4): on the shared
CT with no labels (the CT shown as context in 3D), New object, the Seeds tool and a drag in the
3D view painted no seed and said nothing — a 3D stroke lands on the first visible object's
voxel, and there is none yet."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.io import load_volume


def test_a_3d_seed_stroke_on_a_scan_without_objects_says_where_to_paint(make_ui, totalseg_dir):
    vol = load_volume(str(totalseg_dir / "example_ct_sm.nii.gz"))
    ui = make_ui((1280, 800), scene=(vol, None, None), tab="Edit")
    st = ui.state
    ui.click_widget("edit:new")
    ui.click_widget("edit:tool:seeds")
    v = ui.frame_ui.view3d_rect
    cx, cy = v.x + v.w / 2, v.y + v.h / 2
    ui.drag(cx - 30, cy, cx + 30, cy, steps=5)
    assert st.editor.seeds is None or not st.editor.seeds.any()
    assert "paint in a slice view" in st.status and st.error is None
