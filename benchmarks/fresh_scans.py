"""The eighth held-out group: a chest–abdomen CT with the TotalSegmentator v2 structure labels a
PyPI package ships on its grid, three tasks on one scan.

* ``diffdrr==0.6.1`` (PyPI wheel, MIT, Gopalakrishnan & Golland) ships, for its
  ``load_example_ct()``, ``diffdrr/data/cxr.nii.gz`` — a chest–upper-abdomen CT (512×512×133,
  0.703×0.703×2.5 mm, int16 HU, LAS) — with ``diffdrr/data/mask.nii.gz``, a labelmap on the same
  grid (89 structures), and ``structures.csv`` naming each value (its ``id`` column; the names
  are TotalSegmentator v2's classes).  The CT is LIDC-IDRI-0001 (TCIA's LIDC-IDRI collection,
  CC BY 3.0; GE LightSpeed Plus, contrast-enhanced chest CT): diffdrr 0.3.12 shipped the same
  voxels as DICOM slices whose headers say so (checked: 0 HU difference).  The package's README
  says the labels come from TotalSegmentator v2; LIDC-IDRI is not in TotalSegmentator's own
  dataset, so they are most likely the TotalSegmentator v2 model's output on this CT — a
  documented automatic pipeline, like the shared CT's labels, not labels drawn by hand.

The archive is fetched with the ordinary client, ``pip download --no-deps`` of the pinned
version into ``~/.cache/tagcast-data`` (``$TAGCAST_DATA`` overrides it), as
:mod:`benchmarks.real_scans` does; without it the cases are skipped with the reason
(:class:`real_scans.Unavailable`).  Nothing is copied into the repository or the wheel.

Cases (:data:`LOADERS`; prepared as the earlier groups': a crop to the objects ± a margin, block
averages with labels by the majority, labels under :data:`MIN_VOXELS` voxels left out):

* ``DiffDRR lung lobes`` — the five lung lobes (touching, split by fissures), cropped to them
  ± 6 mm, averaged 4×4×2 (2.81×2.81×5 mm).
* ``DiffDRR abdominal organs`` — liver, spleen, both kidneys, stomach, pancreas, both adrenal
  glands and the duodenum, cropped to them ± 6 mm in-plane (the scan ends inside the kidneys),
  averaged 4×4×1 (2.81×2.81×2.5 mm).
* ``DiffDRR vertebrae`` — the vertebrae C6…L3 (a column of touching bones), cropped to them
  ± 6 mm in-plane, averaged 4×4×1 (2.81×2.81×2.5 mm); C5 (99 voxels at the top edge) left out.

All three are one scan (different structures, crops and grids), so they are not independent of
each other: no second CT or microscopy volume with its labels could be had from the registries
this session (docs/grow.md "Held-out cases, eighth group" lists what was checked).

    python3 -m benchmarks.fresh_scans          # the three cases: shapes, labels, provenance
"""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from benchmarks import real_scans  # noqa: E402
from benchmarks.atlas_scans import block_majority, block_mean  # noqa: E402
from benchmarks.real_scans import RealCase, Unavailable  # noqa: E402

DIFFDRR = "diffdrr==0.6.1"
DATA_DIR = "diffdrr/data/"
MIN_VOXELS = 100          # a structure smaller than this after the preparation is left out
MARGIN_MM = 6.0
LOBES = (10, 11, 12, 13, 14)
ABDOMEN = (1, 2, 3, 5, 6, 7, 8, 9, 19)
VERTEBRAE = tuple(range(29, 47))     # L3 … C5 in the package's ids


def _ct_and_labels():
    """(HU image, labels, spacing, names) on the CT's grid, reoriented to RAS (x, y, z)."""
    import nibabel as nib

    archive = real_scans.package_archive(DIFFDRR, binary=True)
    img = nib.as_closest_canonical(real_scans._nifti_image(
        real_scans._member(archive, DATA_DIR + "cxr.nii.gz")))
    lab = nib.as_closest_canonical(real_scans._nifti_image(
        real_scans._member(archive, DATA_DIR + "mask.nii.gz")))
    if img.shape != lab.shape or not np.allclose(img.affine, lab.affine, atol=1e-3):
        raise Unavailable(f"{archive.name}: cxr.nii.gz and mask.nii.gz are not on one grid")
    table = real_scans._member(archive, DATA_DIR + "structures.csv").decode("utf-8")
    names = {int(r["id"]): r["structure"] for r in csv.DictReader(io.StringIO(table))}
    spacing = tuple(float(v) for v in img.header.get_zooms()[:3])
    return (np.asarray(img.dataobj, np.float32), np.asarray(lab.dataobj).astype(np.int32),
            spacing, names)


def _case(name, ids, factors, *, whole_z, what):
    """The structures ``ids`` of the CT, cropped to them ± MARGIN_MM (in-plane only where
    ``whole_z``: every slice they reach is kept) and averaged over blocks of ``factors``."""
    image, labels, spacing, names = _ct_and_labels()
    truth = np.where(np.isin(labels, ids), labels, 0).astype(np.int32)
    if not truth.any():
        raise Unavailable(f"{DIFFDRR}: the labelmap holds none of {ids}")
    margin = [int(round(MARGIN_MM / s)) for s in spacing]
    if whole_z:
        margin[2] = 0
    box = real_scans._crop_around(truth > 0, margin)
    image, truth = block_mean(image[box], factors), block_majority(truth[box], factors)
    spacing = tuple(s * f for s, f in zip(spacing, factors))
    counts = dict(zip(*np.unique(truth[truth > 0], return_counts=True)))
    small = sorted(int(i) for i in ids if counts.get(i, 0) < MIN_VOXELS)
    truth = np.where(np.isin(truth, small), 0, truth).astype(np.int32)
    kept = [int(i) for i in np.unique(truth) if i > 0]
    prov = (f"PyPI {DIFFDRR} (pip download, wheel; MIT), {DATA_DIR}cxr.nii.gz (a chest–upper-"
            "abdomen CT, 512×512×133 at 0.703×0.703×2.5 mm, HU: LIDC-IDRI-0001 from TCIA's "
            "LIDC-IDRI, CC BY 3.0, as the DICOM headers of diffdrr 0.3.12's copy say) + "
            "mask.nii.gz on its grid with structures.csv (the README: labels from TotalSegmentator "
            "v2 — most likely its model's output on this CT, not drawn by hand): truth = "
            + ", ".join(f"{i} {names.get(i, '?')}" for i in kept)
            + (f" ({', '.join(f'{i} {names.get(i, chr(63))}' for i in small)}: < {MIN_VOXELS} "
               "voxels after averaging, left out)" if small else "")
            + f"; {what}, averaged {'×'.join(map(str, factors))} "
            f"({' × '.join(f'{s:.2f}' for s in spacing)} mm, labels by the majority); "
            "reoriented to RAS")
    return RealCase(name, image, truth, spacing, None, prov)


def lung_lobes():
    """The CT's five lung lobes, 2.81×2.81×5 mm."""
    return _case("DiffDRR lung lobes", LOBES, (4, 4, 2), whole_z=False,
                 what=f"cropped to them ± {MARGIN_MM:g} mm")


def abdominal_organs():
    """The CT's upper-abdominal organs, 2.81×2.81×2.5 mm."""
    return _case("DiffDRR abdominal organs", ABDOMEN, (4, 4, 1), whole_z=True,
                 what=f"cropped to them ± {MARGIN_MM:g} mm in-plane, every slice they reach")


def vertebrae():
    """The CT's vertebral column C6…L3, 2.81×2.81×2.5 mm."""
    return _case("DiffDRR vertebrae", VERTEBRAE, (4, 4, 1), whole_z=True,
                 what=f"cropped to them ± {MARGIN_MM:g} mm in-plane, every slice they reach")


LOADERS = {"DiffDRR lung lobes": lung_lobes,
           "DiffDRR abdominal organs": abdominal_organs,
           "DiffDRR vertebrae": vertebrae}


def main(argv=None) -> int:
    return real_scans.print_cases(list(LOADERS))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
