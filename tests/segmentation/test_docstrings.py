"""The runnable examples in the segmentation docstrings stay true."""

import doctest
import importlib

import pytest

MODULES = ["tagcast.segmentation", *(f"tagcast.segmentation.{name}" for name in (
    "preprocess", "som", "kmeans", "busyness", "fisher", "edges", "recombine", "split", "objects",
    "pipeline", "bias", "centres", "grow"))]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    import numpy as np

    result = doctest.testmod(mod, extraglobs={"np": np}, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, f"{result.failed} docstring example(s) failed in {name}"
    assert result.attempted > 0, f"{name} has no runnable example"
