"""The Edit tab's New object field, what its refusals and notes say (WALK, session 3): "-3"
said "example_seg.nii.gz: label -3 does not occur in the labels (present: 0, 1, …)", "0" spoke
of "the anonymous context"; "Liver" beside an object named "liver" said "object 5 is also named
'Liver'" (the typed spelling, not the other object's name)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import pytest
from tagcast.errors import TagcastError
from tagcast.viewer.editor import objects

from tests.viewer.test_new_object_with_a_preset_table import ct, organs  # noqa: F401
from tests.viewer.test_seeds_on_accepted_objects import state  # noqa: F401


@pytest.mark.parametrize("text", ["0", "-3", "0 background"])
def test_a_value_below_1_is_refused_plainly(organs, text):  # noqa: F811
    with pytest.raises(TagcastError) as err:
        objects.create_object_from_text(organs, text)
    assert str(err.value).startswith(f"value {text.split()[0]}: an object's value is a whole number "
                                     "of 1 or more (0 is the background)")
    assert organs.object_values() == [1, 5]


def test_a_name_clash_quotes_the_other_objects_name(organs):  # noqa: F811
    objects.create_object_from_text(organs, "Liver")
    assert "object 5 is also named 'liver'" in organs.status, organs.status
