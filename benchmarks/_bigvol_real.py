"""Big test volumes made from a real CT, stored in any orientation, axis order and format.

Source: ``example_ct.nii.gz`` of TotalSegmentator's test files (a real abdomen CT, 122×101×112,
3 mm; /work/shared/data/totalseg, README there: TotalSegmentator 2.18.0's source archive on
PyPI).  It is upsampled trilinearly to the asked grid (e.g. the issue's 1024×734×672 for 1 GB of
int16), so the anatomy, the HU values and the object shapes are real, only finer-sampled.
Labels are made from that upsampled CT, voxel by voxel:

* 4 labels — 1 soft tissue (HU > −500), 2 bone (HU > 200), 3 air inside the body (lungs,
  bowel gas: the body's hull from the source, filled slice by slice), 0 outside;
* 300 labels — the body split into 299 parcels (Voronoi cells of 299 fixed seeds inside the
  body at the source resolution, nearest-upsampled) and bone as label 300 (uint16 IDs).

How a file is *stored* (the point of these cases): ``LPS`` / ``LAS`` flip the stored axes as
scanners do, ``RASobl`` keeps RAS but with an oblique affine (12° about z, 5° about x); order
``F`` is the usual x-fastest layout, ``C`` stores the axes reversed on disk (the slowest axis is
x, the canonical view is C-ordered).  NIfTI and NRRD (raw, attached) files are written slab by
slab through a memory map; every case's canonical RAS voxels are the same.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

REAL_CT = Path(os.environ.get("TAGCAST_REAL_CT", "/work/shared/data/totalseg/example_ct.nii.gz"))
PROVENANCE = ("example_ct.nii.gz from TotalSegmentator 2.18.0's test files (real abdomen CT, "
              "122×101×112 at 3 mm), upsampled trilinearly; labels by HU thresholds / parcels")
NIFTI_OFFSET = 352


def source():
    """(ct float32, inside bool, parcels uint16) at the source resolution, canonical RAS."""
    import nibabel as nib
    from scipy import ndimage as ndi

    if not REAL_CT.exists():
        raise FileNotFoundError(f"{REAL_CT} is missing (set TAGCAST_REAL_CT to a CT NIfTI)")
    img = nib.as_closest_canonical(nib.load(str(REAL_CT)))
    ct = np.clip(np.asarray(img.dataobj, np.float32), -1024, 3071)
    body = ndi.binary_opening(ct > -500, iterations=2)
    inside = np.zeros_like(body)
    for k in range(body.shape[2]):
        inside[:, :, k] = ndi.binary_fill_holes(body[:, :, k])
    rng = np.random.default_rng(19)
    pts = np.argwhere(inside)
    seeds = pts[rng.choice(len(pts), 299, replace=False)]
    from scipy.spatial import cKDTree

    _, nearest = cKDTree(seeds).query(np.argwhere(np.ones(inside.shape, bool)))
    parcels = (nearest.reshape(inside.shape) + 1).astype(np.uint16)
    return ct, inside, parcels


def _lerp_axis(arr, axis, n_dst, lo, hi):
    n_src = arr.shape[axis]
    pos = np.clip((np.arange(lo, hi) + 0.5) * n_src / n_dst - 0.5, 0, n_src - 1)
    i0 = np.floor(pos).astype(np.int64)
    i1 = np.minimum(i0 + 1, n_src - 1)
    w = (pos - i0).astype(np.float32)
    shape = [1] * arr.ndim
    shape[axis] = len(w)
    a, b = np.take(arr, i0, axis=axis), np.take(arr, i1, axis=axis)
    return a + (b - a) * w.reshape(shape)


def _nearest_index(n_src, n_dst, lo, hi):
    return np.minimum(((np.arange(lo, hi) + 0.5) * n_src / n_dst).astype(np.int64), n_src - 1)


def canonical_block(src, shape, box, n_labels: int):
    """(ct int16, labels) of the canonical voxels ``box`` (3 slices) of a ``shape`` grid."""
    ct, inside, parcels = src
    rng = [(s.start, s.stop) for s in box]
    order = sorted(range(3), key=lambda a: rng[a][1] - rng[a][0])   # the thin axis first
    v = ct
    for a in order:
        v = _lerp_axis(v, a, shape[a], *rng[a])
    hu = np.rint(v).astype(np.int16)
    ix = np.ix_(*[_nearest_index(ct.shape[a], shape[a], *rng[a]) for a in range(3)])
    ins = inside[ix]
    if n_labels == 4:
        lab = np.where(v > 200, 2, np.where(v > -500, 1, np.where(ins, 3, 0))).astype(np.uint8)
    else:
        lab = np.where(v > 200, 300, np.where((v > -500) | ins, parcels[ix], 0)).astype(np.uint16)
    return hu, lab


def spacing_for(shape, src_shape=(122, 101, 112), src_spacing=3.0):
    return tuple(src_spacing * s / n for s, n in zip(src_shape, shape))


def stored_affine(code: str, shape, spacing) -> np.ndarray:
    """The affine of the *canonical* voxels in world RAS mm (oblique for RASobl)."""
    aff = np.diag(list(spacing) + [1.0])
    aff[:3, 3] = [-s * n / 2 for s, n in zip(spacing, shape)]
    if code == "RASobl":
        cz, sz = np.cos(np.radians(12)), np.sin(np.radians(12))
        cx, sx = np.cos(np.radians(5)), np.sin(np.radians(5))
        rot = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        aff[:3, :3] = rot @ aff[:3, :3]
    return aff


def disk_layout(code: str, order: str, shape, canon_aff):
    """(disk shape, disk affine, canonical view of a disk array): how the case stores voxels."""
    flips = [code[a] in "LP" for a in range(3)] if code != "RASobl" else [False] * 3
    aff = canon_aff.copy()
    for a in range(3):
        if flips[a]:   # disk index i holds canonical n - 1 - i
            aff[:3, 3] += aff[:3, a] * (shape[a] - 1)
            aff[:3, a] = -aff[:3, a]
    perm = (2, 1, 0) if order == "C" else (0, 1, 2)
    disk_shape = tuple(shape[a] for a in perm)
    disk_aff = aff[:, list(perm) + [3]]

    def canonical_view(disk):
        v = disk.transpose(perm)   # perm is its own inverse
        return v[tuple(slice(None, None, -1) if f else slice(None) for f in flips)]
    return disk_shape, disk_aff, canonical_view


def _nifti_header(disk_shape, dtype, disk_aff):
    import nibabel as nib

    hdr = nib.Nifti1Header()
    hdr.set_data_shape(disk_shape)
    hdr.set_data_dtype(dtype)
    hdr.set_sform(disk_aff, code=1)
    hdr.set_qform(disk_aff, code=1)
    hdr.set_xyzt_units("mm")
    hdr["vox_offset"] = NIFTI_OFFSET
    block = hdr.binaryblock
    return block + b"\0" * (NIFTI_OFFSET - len(block))


def _nrrd_header(disk_shape, dtype, disk_aff):
    t = {np.dtype(np.int16): "short", np.dtype(np.uint8): "uchar", np.dtype(np.uint16): "ushort"}[np.dtype(dtype)]
    lps = np.diag([-1.0, -1.0, 1.0]) @ disk_aff[:3, :3]
    org = np.diag([-1.0, -1.0, 1.0]) @ disk_aff[:3, 3]
    vec = " ".join("(" + ",".join(f"{v:.10g}" for v in lps[:, a]) + ")" for a in range(3))
    text = (f"NRRD0004\ntype: {t}\ndimension: 3\nspace: left-posterior-superior\n"
            f"sizes: {' '.join(str(n) for n in disk_shape)}\nspace directions: {vec}\n"
            f"kinds: domain domain domain\nendian: little\nencoding: raw\n"
            f"space origin: ({','.join(f'{v:.10g}' for v in org)})\n\n")
    return text.encode()


def write_case(folder: Path, shape, code: str, order: str, n_labels: int, fmt: str, src=None):
    """(ct path, labels path) of one stored case; re-used when present."""
    folder.mkdir(parents=True, exist_ok=True)
    ext = {"nifti": ".nii", "nrrd": ".nrrd"}[fmt]
    tag = f"real_{'x'.join(map(str, shape))}_{code}_{order}"
    ct_path = folder / f"{tag}{ext}"
    lab_path = folder / f"{tag}_labels{n_labels}{ext}"
    spacing = spacing_for(shape)
    canon_aff = stored_affine(code, shape, spacing)
    disk_shape, disk_aff, view_of = disk_layout(code, order, shape, canon_aff)
    header = _nifti_header if fmt == "nifti" else _nrrd_header
    todo = [(p, dt) for p, dt in ((ct_path, np.int16), (lab_path, np.uint8 if n_labels <= 255 else np.uint16))
            if not p.exists()]
    if not todo:
        return ct_path, lab_path
    src = source() if src is None else src
    maps = {}
    for p, dt in todo:
        head = header(disk_shape, dt, disk_aff)
        tmp = p.with_name(p.name + ".part")
        with open(tmp, "wb") as fh:
            fh.write(head)
            fh.truncate(len(head) + int(np.prod(disk_shape)) * np.dtype(dt).itemsize)
        maps[p] = (tmp, np.memmap(tmp, dtype=dt, mode="r+", offset=len(head), shape=disk_shape, order="F"))
    slow = 0 if order == "C" else 2                     # canonical axis slowest on disk
    step = max(1, (1 << 23) // (int(np.prod(shape)) // shape[slow]))
    for a0 in range(0, shape[slow], step):
        box = [slice(0, n) for n in shape]
        box[slow] = slice(a0, min(a0 + step, shape[slow]))
        hu, lab = canonical_block(src, shape, box, n_labels)
        for p, (tmp, mm) in maps.items():
            view_of(mm)[tuple(box)] = hu if p == ct_path else lab
    for p, (tmp, mm) in maps.items():
        mm.flush()
        del mm
        os.replace(tmp, p)
    return ct_path, lab_path
