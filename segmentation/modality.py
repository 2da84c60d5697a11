"""Which kind of image is segmented, and the defaults that follow from it (ours, not the paper's).

:func:`detect_modality` looks at what the array itself says — values below −500 (CT in
Hounsfield units), colour channels, 2D or 3D, the integer type, the spacing — and
:func:`resolve_params` fills the :class:`~segmentation.params.SegmentParams` fields left at
None (``spatial_prior``, ``centre_init``, ``inner_background``, ``necks``) from
:data:`DEFAULTS`; a value the caller set is never replaced.  ``report.modality`` and
``report.modality_reason`` say what was detected and why.

>>> import numpy as np
>>> detect_modality(np.full((8, 8, 8, 1), -1000.0), spacing=(1, 1, 1))[0]
'ct'
>>> detect_modality(np.zeros((8, 8, 3), np.uint8), spacing=(1, 1))[0]
'photo'
"""

from __future__ import annotations

import numpy as np

#: The defaults of the modality-dependent fields, chosen on the real-scan table of
#: ``benchmarks/segment_quality.py`` (docs/segmentation.md, "Real scans").
DEFAULTS = {
    "ct": {"spatial_prior": "vote", "centre_init": "hu", "inner_background": True,
           "necks": True},
    "mr": {"spatial_prior": "mrf", "centre_init": "som", "inner_background": True,
           "necks": True},
    "microscopy": {"spatial_prior": "vote", "centre_init": "som", "inner_background": False,
                   "necks": False},
    "photo": {"spatial_prior": "vote", "centre_init": "som", "inner_background": False,
              "necks": False},
    "generic": {"spatial_prior": "vote", "centre_init": "som", "inner_background": False,
                "necks": False},
}

#: CT tissues by Hounsfield units, in the order centres are spent on them: k centres take the
#: first k (then sorted by HU).  Typical values (e.g. Hounsfield 1980; Buzug, "Computed
#: Tomography", 2008, table 7.1): air −1000, fat −100, soft tissue and organs 20–60, bone
#: (cancellous) 200–400, lung −900…−500, cortical bone 700–1500, fluid 0–20, enhanced vessels /
#: cartilage 100–150.
CT_TISSUES_HU = (("air", -1000.0), ("soft tissue", 40.0), ("fat", -100.0), ("bone", 250.0),
                 ("lung", -800.0), ("cortical bone", 700.0), ("fluid", 5.0),
                 ("enhanced", 120.0))

_HU_AIR = -500.0  # any value below this: CT in Hounsfield units (air −1000, lung ≈ −800)
_MICROSCOPY_SPACING_MM = 0.05  # a voxel finer than 50 µm is not a clinical scanner's


def detect_modality(arr, *, spacing) -> tuple[str, str]:
    """``(modality, reason)`` for a validated ``spatial + (channels,)`` array.

    Rules, first match wins: a grey image with values below −500 → "ct"; 2D with 3–4
    channels → "photo"; 2 or more than 4 channels → "microscopy" (fluorescence channels);
    a 2D grey 8-bit image → "photo"; any other 2D grey → "microscopy"; 3D grey with a voxel
    finer than 0.05 mm → "microscopy"; other 3D grey → "mr".
    """
    arr = np.asarray(arr)
    n_ch = arr.shape[-1]
    ndim = arr.ndim - 1
    if n_ch == 1:
        lo = float(np.min(arr))
        if lo < _HU_AIR:
            return "ct", f"grey values down to {lo:g} (< -500: Hounsfield units)"
    if ndim == 2 and n_ch in (3, 4):
        return "photo", f"2D with {n_ch} colour channels"
    if n_ch > 1:
        return "microscopy", f"{n_ch} channels (not RGB)"
    if ndim == 2:
        if arr.dtype == np.uint8:
            return "photo", "2D grey 8-bit"
        return "microscopy", f"2D grey {arr.dtype}"
    finest = float(min(spacing))
    if finest < _MICROSCOPY_SPACING_MM:
        return "microscopy", f"3D grey, voxel {finest:g} mm (< 0.05 mm)"
    return "mr", "3D grey without Hounsfield units"


def resolve_params(params, modality: str):
    """``params`` with each modality-dependent field that is None set from :data:`DEFAULTS`."""
    table = DEFAULTS[modality]
    return params.replace(**{name: value for name, value in table.items()
                             if getattr(params, name) is None})


def hu_centres(k: int, lo: float, hi: float) -> np.ndarray:
    """``(k, 1)`` feature-space centres from :data:`CT_TISSUES_HU` for an image scaled so that
    ``lo`` → −1 and ``hi`` → 1 (clipped into [−1, 1]), brightness order; None when k exceeds
    the table."""
    if k > len(CT_TISSUES_HU):
        return None
    hu = np.sort(np.array([v for _, v in CT_TISSUES_HU[:k]]))
    feats = -1.0 + 2.0 * (hu - lo) / max(hi - lo, 1e-12)
    return np.clip(feats, -1.0, 1.0)[:, None]
