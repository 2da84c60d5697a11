"""tagcast: see the objects inside a CT, MRI or microscopy volume one by one.

The Python API (documented in docs/api.md): :func:`load_volume`, :func:`load_labels`,
:func:`load_lut`, :func:`segment`, :func:`render` (a headless frame as an RGBA array),
:func:`view` (the interactive window), and the label-editing tools :func:`grow`,
:func:`fill_between_slices`, :func:`threshold`, :func:`scissors`, :func:`smooth`,
:func:`margin`, :func:`hollow`, :func:`logical`, :func:`object_stats`.  The package's
layers: :mod:`tagcast.io`,
:mod:`tagcast.model`, :mod:`tagcast.renderer`, :mod:`tagcast.viewer`, :mod:`tagcast.cli`, and
the segmentation backend :mod:`tagcast.segmentation`.
"""

__version__ = "0.2.0"

from tagcast import _numba_cache  # noqa: E402

_numba_cache.configure(__version__)  # before any kernel compiles: a read-only install must import

from tagcast.api import load_labels, load_lut, load_volume, render, segment, view  # noqa: E402
from tagcast.api_edit import (  # noqa: E402
    fill_between_slices,
    grow,
    hollow,
    logical,
    margin,
    object_stats,
    scissors,
    smooth,
    threshold,
)
from tagcast.errors import TagcastError  # noqa: E402

__all__ = ["__version__", "load_volume", "load_labels", "load_lut", "segment", "render", "view",
           "grow", "fill_between_slices", "threshold", "scissors", "smooth", "margin", "hollow",
           "logical", "object_stats", "TagcastError"]
