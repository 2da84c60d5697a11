"""Label-editing operations: the tools a Segment Editor user finishes an object with.

Pure functions in the style of ``skimage.segmentation``: plain arrays in, new arrays out (the
input is never changed), label *values* in and out, options keyword-only after ``*``, one-line
:class:`EditingError` messages that name the shapes.  Distances are in mm (``spacing=`` per
axis, 1 mm by default).  Each operation changes only the object it is given; other objects
keep their voxels unless ``overwrite=True`` says otherwise.

- :func:`fill_between_slices` — objects drawn on a few slices become 3D (morphological contour
  interpolation, Albu et al. 2008).
- :func:`threshold` — an intensity range as a mask (an editable area) or as an object.
- :func:`scissors` — cut inside / outside a freehand outline, in a slice or through a camera.
- :func:`smooth` — median, opening, closing, Gaussian, joint (all objects at once).
- :func:`margin` — grow or shrink by mm (Euclidean distance transform).
- :func:`hollow` — a shell of N mm inside the surface.
- :func:`logical` — copy, add, subtract, intersect, invert.
- :func:`object_stats` / :func:`stats_csv` — voxels, mL, intensity statistics, surface area.

>>> import numpy as np
>>> lab = np.zeros((9, 9, 9), np.uint8); lab[4, 4, 4] = 1
>>> grown = margin(lab, 1, 2.0)
>>> int((grown == 1).sum()), int((hollow(grown, 1, 1.0) == 1).sum())
(33, 26)
"""

from ._hollow import hollow
from ._interpolate import fill_between_slices
from ._logical import OPERATIONS as LOGICAL_OPERATIONS
from ._logical import logical
from ._margin import margin
from ._scissors import scissors
from ._smooth import METHODS as SMOOTH_METHODS
from ._smooth import smooth
from ._stats import COLUMNS as STATS_COLUMNS
from ._stats import ObjectStats, object_stats
from ._stats_csv import stats_csv
from ._threshold import threshold
from ._validate import EditingError

__all__ = ["fill_between_slices", "threshold", "scissors", "smooth", "margin", "hollow",
           "logical", "object_stats", "stats_csv", "ObjectStats", "EditingError",
           "SMOOTH_METHODS", "LOGICAL_OPERATIONS", "STATS_COLUMNS"]
