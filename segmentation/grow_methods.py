"""The names of the grow methods and their one-line descriptions — no imports at all.

Kept apart from :mod:`.grow` (numpy, scipy.ndimage, the numba kernels) so that whoever only
needs the list — the CLI's ``--method`` choices, built for every ``tagcast`` command — does not
pay for the grow code: ``tagcast render`` must not import it (about 0.2 s idle, 0.6-2 s on a
loaded machine).  :mod:`.grow` re-exports these names.
"""

METHODS = ("adaptive", "geodesic", "growcut", "blobs", "sobel-watershed", "auto", "vote",
           "adaptive-lone", "adaptive-selftrain", "adaptive-walk", "adaptive-bgedge",
           "adaptive-agree", "adaptive-fill", "adaptive-basin")
DEFAULT_METHOD = "adaptive-walk"
#: the methods grown by a body of their own: method → the module (in this package) whose
#: ``body_for(grower, image, …)`` makes it (grow_auto's serves the watershed too)
DELEGATED = {"sobel-watershed": "grow_auto", "auto": "grow_auto", "vote": "grow_vote",
             "adaptive-lone": "grow_lone", "adaptive-selftrain": "grow_selftrain",
             "adaptive-walk": "grow_walk", "adaptive-bgedge": "grow_bgedge",
             "adaptive-agree": "grow_agree", "adaptive-fill": "grow_fill",
             "adaptive-basin": "grow_basin"}
METHOD_HELP = {
    "adaptive": "flood on the gradient, ties broken by the intensity path and per-object "
                "models refitted from every seed and correction",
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
    "adaptive-lone": "adaptive, with a 6-connected front where one object is seeded alone (no "
                     "model weighs anything there; fewer correction rounds lower the Dice)",
    "adaptive-selftrain": "adaptive, grown twice: each pair of objects trusted no more than "
                          "their models tell the first grow's regions apart",
    "adaptive-walk": "adaptive, then a random walk re-deciding the voxels on its label "
                     "boundaries where three or more objects are seeded (small touching "
                     "objects with no intensity border; default)",
    "adaptive-agree": "adaptive-walk; where one object is seeded alone, it is kept to the "
                      "voxels the Sobel watershed gives it too, if the two agree (Dice >= 0.5)",
    "adaptive-fill": "adaptive-walk; an object's rim voxels left to the background go to it "
                     "where growcut gives them to it and they look like its seeds far more "
                     "than the background's",
    "adaptive-bgedge": "adaptive-walk, with background strokes of two or more voxels starting "
                       "at the relief they are painted on (a background correction on an "
                       "object's edge does not flood the object beyond it)",
    "adaptive-basin": "adaptive-agree; a background stroke takes a lone object's voxels only "
                      "where the Sobel watershed's background takes them too",
}

#: the SeedGrower options each method reads; an option given to a method that does not read it
#: is refused (it was silently ignored: relief_floor / seed_relief on growcut, geodesic, …).
#: ``"auto"`` and ``"vote"`` hand them to their ``"adaptive"`` member (the watershed and growcut
#: read none).  Several ``relief_sigma`` scales: only :data:`MULTI_SCALE` flood their sum.
_ADAPTIVE = ("relief_sigma", "connectivity", "relief_floor", "seed_relief")
_BANDS = ("texture_band", "intensity_band", "relief_sigma")
OPTIONS = {"adaptive": _ADAPTIVE, "geodesic": _BANDS, "blobs": _BANDS, "growcut": (),
           "sobel-watershed": (), "auto": _ADAPTIVE, "vote": _ADAPTIVE,
           "adaptive-lone": ("relief_sigma", "relief_floor", "seed_relief"),
           "adaptive-selftrain": _ADAPTIVE, "adaptive-walk": _ADAPTIVE,
           "adaptive-bgedge": ("relief_sigma", "connectivity", "relief_floor"),
           "adaptive-agree": _ADAPTIVE, "adaptive-fill": _ADAPTIVE, "adaptive-basin": _ADAPTIVE}
MULTI_SCALE = ("geodesic", "blobs")


def option_refused(method: str, option: str) -> str:
    """The one-line reason ``option`` is refused for ``method`` (which does not read it)."""
    takes = OPTIONS.get(method, ())
    readers = [m for m in METHODS if option in OPTIONS.get(m, ())]
    has = f"it takes {', '.join(takes)}" if takes else "it takes none of these options"
    return (f"{option} is not an option of the {method!r} grow method ({has}); {option} is read by "
            f"{', '.join(readers)}: leave it out, or grow with one of those")
