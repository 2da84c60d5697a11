"""RenderSettings validation (pure, no GL) and the transfer-function table."""

import numpy as np
import pytest

from tagcast.errors import TagcastError
from tagcast.renderer.renderer import transfer_table
from tagcast.model.render_settings import RenderSettings, transfer_function_for_range


def test_defaults_are_the_documented_ones():
    s = RenderSettings()
    assert (s.mode, s.step, s.shading, s.skip, s.context, s.normals_from) == (
        "snap", 1.0, True, True, False, "membership")
    assert s.background == (0.0, 0.0, 0.0, 1.0) and s.transfer_function is None


@pytest.mark.parametrize("field,value", [
    ("mode", "linear"), ("step", 0.0), ("step", -1), ("step", float("nan")), ("ambient", 1.5),
    ("ert_threshold", 0.0), ("light_dir", (0, 0, 0)), ("light_dir", (1, 2)), ("background", (1, 2, 3)),
    ("clip_min", (0, 0, 1.2)), ("resolution_scale", 0.0), ("normals_from", "ids"),
    ("transfer_function", [(1, 0, 0, 0, 0), (0, 1, 1, 1, 1)]), ("transfer_function", [(0, 2, 0, 0, 0)]),
    ("shininess", "shiny"),
])
def test_bad_values_raise_one_line_errors_on_build_and_on_assignment(field, value):
    with pytest.raises(TagcastError) as err:
        RenderSettings(**{field: value})
    assert "\n" not in str(err.value) and field.split("_")[0] in str(err.value)
    s = RenderSettings()
    with pytest.raises(TagcastError):
        setattr(s, field, value)


def test_crop_box_must_be_ordered_and_replace_validates():
    with pytest.raises(TagcastError, match="clip_min"):
        RenderSettings(clip_min=(0.5, 0, 0), clip_max=(0.4, 1, 1))
    s = RenderSettings().replace(clip_min=(0.2, 0.2, 0.2), clip_max=(0.8, 0.9, 1.0))
    assert s.clip_min == (0.2, 0.2, 0.2)
    s.background = (0.5, 0.5, 0.5)  # RGB gets alpha 1
    assert s.background == (0.5, 0.5, 0.5, 1.0)


def test_transfer_table_interpolates_in_data_units():
    tf = transfer_function_for_range(-1000.0, 1000.0)
    assert tf[0][0] == -1000.0 and tf[-1][0] == 1000.0
    table = transfer_table([(0.0, 0, 0, 0, 0), (100.0, 1, 1, 1, 1)], 0.0, 200.0, n=5)
    assert np.allclose(table[:, 3], [0, 0.5, 1, 1, 1])


def test_replace_with_an_unknown_setting_is_a_tagcast_error():
    with pytest.raises(TagcastError, match="unknown render setting colour"):
        RenderSettings().replace(colour=1)
