"""Logical operators without a modifier said to choose it in "the Edit tab's object menu" —
that menu picks the object, the modifier has its own menu in the Logical section."""

import pytest
from tagcast.errors import TagcastError
from tagcast.viewer.editor import logical

from tests.viewer.test_editor import state  # noqa: F401


def test_the_missing_modifier_is_asked_for_in_its_own_menu(state):  # noqa: F811
    with pytest.raises(TagcastError) as err:
        logical.apply_logical(state, 3, op="add")
    assert "modifier menu" in str(err.value) and "object menu" not in str(err.value)
