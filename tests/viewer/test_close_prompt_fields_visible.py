"""The close prompt's overwrite box and file field can be seen: under Xvfb (1280×800) the box
was 26 grey on the modal's 23 (contrast 1.03:1, nothing to see until ticked) and the field the
same.  Both now stand out at least 3:1 (WCAG's contrast for a control) against the modal."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.editor import objects

from tests.viewer.test_nothing_lost import _paint, ui  # noqa: F401 (fixture)


def _luminance(rgb):
    c = np.asarray(rgb, float) / 255
    c = np.where(c <= 0.03928, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(c @ [0.2126, 0.7152, 0.0722])


def _contrast(a, b):
    hi, lo = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


def _prompt(ui):
    st = ui.state
    objects.create_object(st, "new")
    _paint(st, value=8)
    st.quit_requested = True
    assert ui.step()                                  # the prompt, not a close
    for _ in range(3):
        picture = ui.frame()[..., :3].astype(int)
    return picture, ui.frame_ui.panel.rects


def test_the_overwrite_box_and_the_file_field_stand_out_from_the_modal(ui):  # noqa: F811
    picture, rects = _prompt(ui)
    x0, y0, x1, y1 = (int(round(v)) for v in rects["unsaved:overwrite"])
    h = y1 - y0
    box = np.median(picture[y0 + 3:y1 - 3, x0 + 3:x0 + h - 3].reshape(-1, 3), axis=0)
    modal = np.median(picture[y0:y1, x0 - 6:x0 - 1].reshape(-1, 3), axis=0)   # its padding
    assert _contrast(box, modal) >= 3.0, (box, modal)
    fx0, fy0, fx1, fy1 = (int(round(v)) for v in rects["unsaved:path"])
    field = picture[fy0 + 3:fy1 - 3, fx0 + 3:fx1 - 3].reshape(-1, 3)
    assert _contrast(np.median(field, axis=0), modal) >= 3.0
    ui.nothing_lost.force = True                      # ticked: the mark shows on the box
    ticked = ui.frame()[..., :3].astype(int)
    changed = np.abs(ticked[y0:y1, x0:x0 + h] - picture[y0:y1, x0:x0 + h]).sum(axis=2) > 60
    assert changed.sum() > 0.1 * h * h
