"""The sixth held-out group: label atlases drawn on their own template images, several objects
per scan, from Debian's ``mricron-data`` package.

``mricron-data`` (Debian main, the data of Chris Rorden's MRIcron; BSD-3-Clause per the
package's copyright file) ships MRIcron's templates folder: the Colin27 single-subject T1
(``ch2.nii.gz``) with the AAL atlas on its grid (``aal.nii.gz`` + ``aal.nii.txt``, the
Tzourio-Mazoyer et al. 2002 parcellation, drawn by hand on the slices of that very brain), and
the INIA19 rhesus macaque T1 template (``inia19-t1-brain.nii.gz``, Rohlfing et al. 2012) with
the NeuroMaps atlas mapped onto it (``inia19-NeuroMaps.nii.gz``).  The package is fetched with
the ordinary client, ``apt-get download`` of a pinned version into ``~/.cache/tagcast-data``
(``$TAGCAST_DATA`` overrides it, as for :mod:`benchmarks.real_scans`), the four files are
taken out of its ``data.tar.xz`` once, and a case whose package cannot be had is skipped with
the reason (:class:`real_scans.Unavailable`).  Nothing is copied into the repository or the
wheel.

Cases (:data:`LOADERS`; preparation as the earlier groups': crops ± a margin, 2× block averages
with labels by the majority, labels under a size left out but kept off by the background dots):

* ``Colin27 deep grey`` — AAL's caudate, putamen, pallidum and thalamus, left and right (AAL
  indices 71–78, 8 objects) on the Colin27 T1, cropped to them ± 4 mm, 1 mm voxels.
* ``Colin27 cerebellum`` — AAL's 26 cerebellar lobules and vermis parts (indices 91–116) on the
  Colin27 T1, cropped to them ± 4 mm and averaged 2× (2 mm voxels); parts under
  :data:`MIN_VOXELS` voxels there are left out (their voxels stay off the background dots).
* ``INIA19 macaque`` — the deep NeuroMaps labels of the macaque's left hemisphere (label values
  < 1000; the right hemisphere's copies are the values + 1000) on the INIA19 T1 (brain), averaged
  2× (1 mm voxels): the labels of at least :data:`MACAQUE_MIN_VOXELS` voxels there whose voxels
  lie on average :data:`MACAQUE_DEPTH_MM` or more inside the brain's outline (deep nuclei and
  white-matter parcels, not the cortical ribbon), cropped to them ± 4 mm; every other labelled
  voxel stays off the background dots.

    python3 -m benchmarks.atlas_scans            # the three cases: shapes, labels, provenance
"""

from __future__ import annotations

import io
import subprocess
import sys
import tarfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from benchmarks import real_scans  # noqa: E402
from benchmarks.scan_loaders import (RealCase, Unavailable, block_majority,  # noqa: E402
                                     block_mean, crop_mm, left_out_note, left_out_small, named,
                                     nifti_pair)

MRICRON_DATA = "mricron-data=1.2.20211006+dfsg-4"   # Debian's package, name=version
TEMPLATES = "usr/share/mricron/templates"
MARGIN_MM = 4
MIN_VOXELS = 100            # a cerebellar part smaller than this at 2 mm is left out
MACAQUE_MIN_VOXELS = 200    # the macaque's objects: deep labels of at least this at 1 mm …
MACAQUE_DEPTH_MM = 5.0      # … whose voxels lie on average this far inside the brain's outline
DEEP_GREY = tuple(range(71, 79))      # AAL: Caudate, Putamen, Pallidum, Thalamus, L and R
CEREBELLUM = tuple(range(91, 117))    # AAL: Cerebelum_Crus1_L … Vermis_10
RIGHT_HEMISPHERE = 1000               # NeuroMaps in INIA19: right = left + 1000


# ---------------------------------------------------------------------------------------------
# fetching the Debian package and reading its files


def debian_package(spec: str) -> Path:
    """The cached ``.deb`` of ``spec`` (``name=version``), ``apt-get download``-ed on first use.

    Raises :class:`Unavailable` when apt cannot get it (no apt-get, no network, the version not
    in the package lists)."""
    name, version = spec.split("=")
    cache = real_scans.CACHE
    found = sorted(cache.glob(f"{name}_{version.replace(':', '%3a')}_*.deb"))
    if found:
        return found[0]
    cache.mkdir(parents=True, exist_ok=True)
    cmd = ["apt-get", "download", "-q", spec]
    try:
        proc = subprocess.run(cmd, cwd=cache, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise Unavailable(f"apt-get download {spec} failed ({exc})") from None
    found = sorted(cache.glob(f"{name}_{version.replace(':', '%3a')}_*.deb"))
    if proc.returncode != 0 or not found:
        errors = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("E:")]
        last = (errors or proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise Unavailable(f"apt-get download {spec} into {cache} failed: {last} "
                          "(apt-get update first refreshes the package lists)")
    return found[0]


def deb_data_tar(deb: Path) -> bytes:
    """The compressed bytes of a ``.deb``'s ``data.tar.*`` member (the ``ar`` archive read
    here, so no dpkg is needed)."""
    raw = deb.read_bytes()
    if raw[:8] != b"!<arch>\n":
        raise Unavailable(f"{deb.name} is not a Debian package (no ar header)")
    pos = 8
    while pos + 60 <= len(raw):
        header = raw[pos:pos + 60]
        name = header[:16].decode("ascii", "replace").strip().rstrip("/")
        size = int(header[48:58].decode("ascii").strip())
        if name.startswith("data.tar"):
            return raw[pos + 60:pos + 60 + size]
        pos += 60 + size + (size % 2)          # members are padded to even offsets
    raise Unavailable(f"{deb.name} holds no data.tar member")


def template_file(filename: str) -> Path:
    """``filename`` of mricron-data's templates folder, taken out of the package once."""
    deb = debian_package(MRICRON_DATA)
    out = real_scans.CACHE / deb.stem / filename
    if not out.exists():
        member = f"./{TEMPLATES}/{filename}"
        with tarfile.open(fileobj=io.BytesIO(deb_data_tar(deb))) as tf:
            try:
                data = tf.extractfile(member).read()
            except KeyError:
                raise Unavailable(f"{deb.name} holds no {member}") from None
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.name + ".part")
        tmp.write_bytes(data)
        tmp.replace(out)
    return out


def _pair(image_file: str, label_file: str):
    """Image (float32) and labels (int32) of two templates on one grid, as RAS (x, y, z)."""
    import nibabel as nib

    img, lab = nib.load(template_file(image_file)), nib.load(template_file(label_file))
    image, labels, spacing, _ = nifti_pair(img, lab, f"{MRICRON_DATA}: {image_file} and "
                                           f"{label_file}")
    return image, labels, spacing


def aal_names() -> dict:
    """AAL's index → name, from ``aal.nii.txt`` (lines 'index name code')."""
    names = {}
    for line in template_file("aal.nii.txt").read_text().splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].isdigit():
            names[int(parts[0])] = parts[1]
    return names


# ---------------------------------------------------------------------------------------------
# the cases

COLIN = ("ch2.nii.gz (the Colin27 single-subject T1: 27 scans of one brain averaged, Holmes et "
         "al. 1998; the whole head, 181×217×181 at 1 mm) + aal.nii.gz / aal.nii.txt (the AAL "
         "atlas, Tzourio-Mazoyer et al. 2002: 116 regions drawn by hand on this brain's slices)")


def _colin_aal(ids, name, factor):
    img, lab, spacing = _pair("ch2.nii.gz", "aal.nii.gz")
    names = aal_names()
    truth = np.where(np.isin(lab, ids), lab, 0).astype(np.int32)
    box = crop_mm(truth > 0, spacing, MARGIN_MM)
    img, truth = img[box], truth[box]
    if factor > 1:
        img, truth = block_mean(img, (factor,) * 3), block_majority(truth, (factor,) * 3)
        spacing = tuple(factor * s for s in spacing)
    labelled = truth > 0
    truth, small = left_out_small(truth, MIN_VOXELS)
    occupied = labelled if small else None
    listed = named([i for i in ids if i not in small], names)
    prov = (f"Debian's {MRICRON_DATA} (apt-get download; MRIcron's data, BSD-3-Clause), "
            f"{TEMPLATES}/{COLIN}: truth = AAL {listed}"
            + left_out_note(small, MIN_VOXELS, names, after=" after the averaging", kept_off=True)
            + f"; cropped to them ± {MARGIN_MM} mm"
            + (f", averaged {factor}× ({factor} mm)" if factor > 1 else ", 1 mm"))
    return RealCase(name, img, truth, spacing, occupied, prov)


def colin_deep_grey():
    """AAL's caudate, putamen, pallidum and thalamus (left, right) on the Colin27 T1, 1 mm."""
    return _colin_aal(DEEP_GREY, "Colin27 deep grey", 1)


def colin_cerebellum():
    """AAL's cerebellar lobules and vermis on the Colin27 T1, averaged 2× (2 mm)."""
    return _colin_aal(CEREBELLUM, "Colin27 cerebellum", 2)


def inia19_macaque():
    """The INIA19 macaque T1 with the deep NeuroMaps labels of its left hemisphere, 1 mm."""
    from scipy import ndimage as ndi

    img, lab, spacing = _pair("inia19-t1-brain.nii.gz", "inia19-NeuroMaps.nii.gz")
    img, lab = block_mean(img, (2, 2, 2)), block_majority(lab, (2, 2, 2))
    spacing = tuple(2 * s for s in spacing)
    ids, counts = np.unique(lab, return_counts=True)
    left = ids[(ids > 0) & (ids < RIGHT_HEMISPHERE) & (counts >= MACAQUE_MIN_VOXELS)]
    depth = ndi.distance_transform_edt(ndi.binary_fill_holes(lab > 0), sampling=spacing)
    keep = left[np.asarray(ndi.mean(depth, lab, left)) >= MACAQUE_DEPTH_MM]
    truth = np.where(np.isin(lab, keep), lab, 0).astype(np.int32)
    box = crop_mm(truth > 0, spacing, MARGIN_MM)
    img, truth, occupied = img[box], truth[box], lab[box] > 0
    prov = (f"Debian's {MRICRON_DATA} (apt-get download; MRIcron's data, BSD-3-Clause), "
            f"{TEMPLATES}/inia19-t1-brain.nii.gz (the INIA19 rhesus macaque T1 template, brain "
            "only, averaged from 19 animals, Rohlfing et al. 2012; 168×206×128 at 0.5 mm) + "
            "inia19-NeuroMaps.nii.gz (the NeuroMaps macaque atlas mapped onto that template, "
            "725 values: left-hemisphere structures < 1000, their right copies + 1000; no "
            "names shipped): averaged 2× (1 mm); truth = the "
            f"{keep.size} left-hemisphere labels of >= {MACAQUE_MIN_VOXELS} voxels there whose "
            f"voxels lie on average >= {MACAQUE_DEPTH_MM:g} mm inside the brain's outline "
            f"({', '.join(map(str, keep))}); cropped to them ± {MARGIN_MM} mm; every other "
            "labelled voxel is kept off the background dots")
    return RealCase("INIA19 macaque", img, truth, spacing, occupied, prov)


LOADERS = {"Colin27 deep grey": colin_deep_grey, "Colin27 cerebellum": colin_cerebellum,
           "INIA19 macaque": inia19_macaque}


def main(argv=None) -> int:
    return real_scans.print_cases(list(LOADERS))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
