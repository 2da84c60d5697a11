"""The viewer's Grow on a scan of one value: it split the scan at random between the seeds (one
object nearly everything), where ``tagcast grow`` refuses it.  Now the Grow button is grey and
says why (the tooltip and the row under it: the CLI's message), and a Grow asked for anyway
(a key, a script) is refused with the same line."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.model.volume import Volume
from tagcast.viewer.actions import scene
from tagcast.viewer.editor import grow_preview, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_disabled_buttons_say_why import _hover
from tests.viewer.test_edit_label_tools import tall_ui  # noqa: F401 (fixture)

MESSAGE = ("every voxel is 40: a grow follows the image's edges and this one has none; give the "
           "scan the seeds were painted on")


def _seeded(st):
    ed = es.editor(st)
    ed.seeds = np.zeros(st.volume.data.shape, np.int32)
    ed.seeds[10, 10, 10], ed.seeds[30, 30, 10] = 3, es.BACKGROUND_SEED


def test_grow_is_grey_on_a_constant_scan_and_says_why(tall_ui):
    ui = tall_ui
    st, panel = ui.state, ui.frame_ui.panel
    tools.set_tool(st, "seeds")
    ui.frame()
    assert panel.disabled["edit:grow"] is None                 # the synthetic CT: it can grow
    vol = st.volume
    scene.load_scene(st, Volume(np.full(vol.data.shape, 40, np.int16), vol.spacing, vol.affine),
                     st.labels, st.lut)
    tools.set_tool(st, "seeds")
    _seeded(st)
    ui.frame()
    assert panel.disabled["edit:grow"] == MESSAGE
    assert MESSAGE.startswith(panel.disabled_lines["edit:grow"].rstrip(".…")[:30])
    assert _hover(ui, "edit:grow") == MESSAGE
    ui.click_widget("edit:grow")
    assert es.editor(st).job is None and es.editor(st).preview is None   # nothing grew
    with pytest.raises(TagcastError) as err:
        grow_preview.start(st)
    assert str(err.value) == MESSAGE
