"""The names of the grow methods and their one-line descriptions — no imports at all.

Kept apart from :mod:`.grow` (numpy, scipy.ndimage, the numba kernels) so that whoever only
needs the list — the CLI's ``--method`` choices, built for every ``tagcast`` command — does not
pay for the grow code: ``tagcast render`` must not import it (about 0.2 s idle, 0.6-2 s on a
loaded machine).  :mod:`.grow` re-exports these names.
"""

METHODS = ("adaptive", "geodesic", "growcut", "blobs", "sobel-watershed", "auto", "vote")
DEFAULT_METHOD = "adaptive"
DELEGATED = ("sobel-watershed", "auto", "vote")   # grown by their own modules (grow_watershed,
#                                                   grow_auto, grow_vote)
METHOD_HELP = {
    "adaptive": "flood on the gradient, ties broken by the intensity path and per-object "
                "models refitted from every seed and correction (default)",
    "geodesic": "watershed flood on the gradient, each object kept to the texture band of "
                "its seeds",
    "growcut": "Slicer-style GrowCut: cheapest path over intensity differences only",
    "blobs": "geodesic, with the dim valleys between bright touching blobs as walls (nuclei, "
             "cells)",
    "sobel-watershed": "scikit-image's marker watershed on the Sobel gradient (small single "
                       "lesions, touching nuclei after corrections)",
    "auto": "per grow, the better of adaptive and sobel-watershed by seed cross-validation: "
            "each value's strokes left out in turn, scored on how many of their voxels each "
            "method gives back",
    "vote": "per voxel, the majority of adaptive, sobel-watershed and growcut (adaptive where "
            "all three differ)",
}
