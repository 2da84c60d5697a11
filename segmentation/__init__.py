"""tagcast's segmentation backend: the paper's K-means-based hybrid segmentation (§3.1, Fig. 5).

Plain arrays in, plain arrays and small dataclasses out; no dependency on the viewer.

>>> import numpy as np
>>> from segmentation import segment
>>> img = np.zeros((32, 32)); img[8:24, 8:24] = 1.0
>>> res = segment(img, k=2)
>>> len(res.objects), int(res.labels[16, 16]), int(res.labels[0, 0])
(1, 1, 0)

Phases (each a pure function, usable on its own): :mod:`.preprocess` (1.1), :mod:`.som` and
:mod:`.centres` (1.2), :mod:`.bias` (1.2b, bias-field correction: ours, not the paper's),
:mod:`.kmeans` and :mod:`.busyness` (1.3), :mod:`.fisher` (1.4), :mod:`.edges` (1.5),
:mod:`.recombine` and :mod:`.split` (1.6; ours: :mod:`.mrf`, a Potts field instead of the vote,
and :mod:`.necks`, the neck split and the inner background), :mod:`.objects` (2.1);
:mod:`.modality` picks the defaults per kind of image; :mod:`.pipeline` chains them.
"""

from importlib import import_module

from .errors import Cancelled, SegmentationError
from .grow_methods import DEFAULT_METHOD as GROW_DEFAULT_METHOD
from .grow_methods import METHODS as GROW_METHODS

__all__ = ["segment", "SegmentParams", "SegmentResult", "SegmentReport", "ObjectInfo",
           "SegmentationError", "Cancelled", "PHASES", "object_table",
           "grow_from_seeds", "SeedGrower", "GROW_METHODS", "GROW_DEFAULT_METHOD"]

# The heavy names (scipy, numba kernels) are imported on first use (PEP 562), so importing a
# light submodule — the CLI reads .grow_methods for every command — does not load the backend.
_LAZY = {"SeedGrower": ".grow", "grow_from_seeds": ".grow", "ObjectInfo": ".objects",
         "object_table": ".objects", "SegmentParams": ".params", "PHASES": ".pipeline",
         "SegmentReport": ".pipeline", "SegmentResult": ".pipeline", "segment": ".pipeline"}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    try:   # a submodule, as the eager imports used to leave them bound (``seg.pipeline``)
        return import_module(f".{name}", __name__)
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
