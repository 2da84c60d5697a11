"""The runnable examples in the editing operations' docstrings stay true."""

import doctest
import importlib

import pytest

MODULES = ["", "._interpolate", "._threshold", "._scissors", "._smooth", "._margin", "._hollow",
           "._logical", "._stats", "._stats_csv"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module("tagcast.segmentation.editing" + name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, f"{result.failed} docstring example(s) failed in {mod.__name__}"
    assert result.attempted > 0, f"{mod.__name__} has no runnable example"
