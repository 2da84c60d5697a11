"""tagcast: see the objects inside a CT, MRI or microscopy volume one by one.

The Python API (documented in docs/api.md): :func:`load_volume`, :func:`load_labels`,
:func:`load_lut`, :func:`segment`, :func:`render` (a headless frame as an RGBA array) and
:func:`view` (the interactive window).  The package's layers: :mod:`tagcast.io`,
:mod:`tagcast.model`, :mod:`tagcast.renderer`, :mod:`tagcast.viewer`, :mod:`tagcast.cli`, and
the segmentation backend :mod:`tagcast.segmentation`.
"""

__version__ = "0.2.0"

from tagcast import _numba_cache  # noqa: E402

_numba_cache.configure(__version__)  # before any kernel compiles: a read-only install must import

from tagcast.api import load_labels, load_lut, load_volume, render, segment, view  # noqa: E402
from tagcast.errors import TagcastError  # noqa: E402

__all__ = ["__version__", "load_volume", "load_labels", "load_lut", "segment", "render", "view",
           "TagcastError"]
