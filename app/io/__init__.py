"""Volume and label I/O: every format → one canonical :class:`~tagcast.model.volume.Volume` (RAS+).

Public API::

    load_volume(path, *, series_uid=None) -> Volume
    load_labels(path, *, like=None) -> LabelVolume
    write_labels(labels, path, *, force=False, lut=None) -> Path
    write_volume(volume, path, *, force=False) -> Path
    check_gl_texture_size(shape, limit=2048, *, path=None)

Formats: NIfTI, NRRD, 3D Slicer segmentations (.seg.nrrd, with segment names and colours),
MetaImage (.mha/.mhd), DICOM series folders and (multi-frame) files, folders of per-structure
NIfTI masks (TotalSegmentator), TIFF stacks, NumPy .npy/.npz, PNG/JPEG/BMP and 2D TIFF.
Label files that carry names and colours put them in ``LabelVolume.metadata["lut"]``.  One module per format family; ``load`` dispatches,
``validation`` holds the checks that turn bad input into one-line errors, ``writers`` the
atomic writers, ``geometry`` the RAS canonicalisation.
"""

from tagcast.io.geometry import grids_match, orientation_code, spacing_from_affine, to_canonical
from tagcast.io.gl_limits import DEFAULT_GL_LIMIT, check_gl_texture_size
from tagcast.io.load import SUPPORTED, detect_format, load_labels, load_volume, read_raw
from tagcast.io.writers import smallest_int_dtype, write_labels, write_volume

__all__ = [
    "load_volume", "load_labels", "write_labels", "write_volume", "check_gl_texture_size",
    "DEFAULT_GL_LIMIT", "SUPPORTED", "detect_format", "read_raw", "grids_match",
    "orientation_code", "spacing_from_affine", "to_canonical", "smallest_int_dtype",
]
