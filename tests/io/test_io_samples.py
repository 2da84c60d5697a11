"""Small sample files of every supported format, written with the format libraries themselves.

Other I/O tests import the writers from here (the bad-input corpus and the hypothesis test
corrupt these files); the tests in this module check that each sample loads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tagcast.io import load_volume

CT_IMAGE_STORAGE = "1.2.840.10008.5.1.4.1.1.2"
ENHANCED_CT_STORAGE = "1.2.840.10008.5.1.4.1.1.2.1"
LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])


def coronal_geometry(cols=7, rows=5, n_slices=6):
    """An LPS geometry with flipped axes and anisotropic spacing (no obliquity).

    Columns run to the patient's Right (row cosine −x in LPS), rows run Inferior (column cosine
    −z), slices step Anterior (normal −y).  Returns a dict with everything the writers need and
    ``stored`` (cols, rows, slices) int16 values; rescale gives ``hu = stored − 1024``.
    """
    row_cos = np.array([-1.0, 0.0, 0.0])
    col_cos = np.array([0.0, 0.0, -1.0])
    normal = np.cross(row_cos, col_cos)
    pixel_spacing = (2.5, 0.75)  # (between rows, between columns)
    step = 1.6
    origin = np.array([30.0, -12.0, 80.0])
    c, r, s = np.meshgrid(np.arange(cols), np.arange(rows), np.arange(n_slices), indexing="ij")
    pos = (origin[:, None, None, None] + row_cos[:, None, None, None] * c * pixel_spacing[1]
           + col_cos[:, None, None, None] * r * pixel_spacing[0]
           + normal[:, None, None, None] * s * step)
    hu = value_at_lps(pos)
    lps = np.eye(4)
    lps[:3, 0] = row_cos * pixel_spacing[1]
    lps[:3, 1] = col_cos * pixel_spacing[0]
    lps[:3, 2] = normal * step
    lps[:3, 3] = origin
    return dict(row_cos=row_cos, col_cos=col_cos, normal=normal, pixel_spacing=pixel_spacing,
                step=step, origin=origin, hu=hu.astype(np.int16),
                stored=(hu + 1024).astype(np.int16), lps_affine=lps)


def value_at_lps(pos):
    """The test scan's HU at LPS position(s) ``pos`` (first axis x, y, z): a plane, so any
    wrong flip or permutation shows."""
    return np.rint(4.0 * pos[0] - 3.0 * pos[1] + 2.0 * pos[2]).astype(np.int64)


def _file_meta(sop_class, sop_uid):
    from pydicom.dataset import FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian

    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = sop_class
    meta.MediaStorageSOPInstanceUID = sop_uid
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    return meta


def _image_dataset(sop_class, rows, cols, *, series_uid, modality="CT"):
    from pydicom.dataset import Dataset
    from pydicom.uid import generate_uid

    ds = Dataset()
    sop_uid = generate_uid()
    ds.file_meta = _file_meta(sop_class, sop_uid)
    ds.SOPClassUID, ds.SOPInstanceUID = sop_class, sop_uid
    ds.StudyInstanceUID = "1.2.826.0.1.3680043.8.498.1"
    ds.SeriesInstanceUID = series_uid
    ds.Modality = modality
    ds.PatientID = "TEST"
    ds.Rows, ds.Columns = rows, cols
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
    return ds


def save_dicom(ds, path) -> None:
    """Write a conformant DICOM file with pydicom 3 (enforce_file_format) or 2.4 (the declared
    lower bound, where the same is write_like_original=False)."""
    try:
        ds.save_as(str(path), enforce_file_format=True)
    except TypeError:
        ds.save_as(str(path), write_like_original=False)


def write_dicom_series(folder: Path, geo: dict, *, series_uid="1.2.826.0.1.3680043.8.498.2",
                       slices=None, order=None, description="", modality="CT") -> list[Path]:
    """Write ``geo['stored']`` as one single-frame file per slice (file order ≠ slice order)."""
    folder.mkdir(parents=True, exist_ok=True)
    stored = geo["stored"]
    n = stored.shape[2]
    slices = range(n) if slices is None else slices
    order = list(slices)[::-1] if order is None else order  # reverse: readers must sort
    paths = []
    for file_no, s in enumerate(order):
        ds = _image_dataset(CT_IMAGE_STORAGE, stored.shape[1], stored.shape[0],
                            series_uid=series_uid, modality=modality)
        ds.InstanceNumber = file_no + 1
        ds.ImagePositionPatient = [f"{v:.6f}" for v in geo["origin"] + geo["normal"] * s * geo["step"]]
        ds.ImageOrientationPatient = [f"{v:g}" for v in np.concatenate([geo["row_cos"], geo["col_cos"]])]
        ds.PixelSpacing = [f"{v:g}" for v in geo["pixel_spacing"]]
        ds.SliceThickness = f"{geo['step']:g}"
        ds.RescaleSlope, ds.RescaleIntercept = "1", "-1024"
        if description:
            ds.SeriesDescription = description
        ds.PixelData = np.ascontiguousarray(stored[:, :, s].T).astype("<i2").tobytes()
        p = folder / f"IM{file_no:04d}.dcm"
        save_dicom(ds, p)
        paths.append(p)
    return paths


def write_multiframe(path: Path, geo: dict) -> Path:
    """Write ``geo['stored']`` as one Enhanced CT file, frames in reverse slice order."""
    from pydicom.dataset import Dataset
    from pydicom.sequence import Sequence

    stored = geo["stored"]
    n = stored.shape[2]
    ds = _image_dataset(ENHANCED_CT_STORAGE, stored.shape[1], stored.shape[0],
                        series_uid="1.2.826.0.1.3680043.8.498.3")
    ds.NumberOfFrames = n
    shared = Dataset()
    orient = Dataset()
    orient.ImageOrientationPatient = [f"{v:g}" for v in np.concatenate([geo["row_cos"], geo["col_cos"]])]
    measures = Dataset()
    measures.PixelSpacing = [f"{v:g}" for v in geo["pixel_spacing"]]
    measures.SliceThickness = f"{geo['step']:g}"
    rescale = Dataset()
    rescale.RescaleSlope, rescale.RescaleIntercept, rescale.RescaleType = "1", "-1024", "HU"
    shared.PlaneOrientationSequence = Sequence([orient])
    shared.PixelMeasuresSequence = Sequence([measures])
    shared.PixelValueTransformationSequence = Sequence([rescale])
    ds.SharedFunctionalGroupsSequence = Sequence([shared])
    frames, per_frame = [], []
    for s in reversed(range(n)):
        group, plane = Dataset(), Dataset()
        plane.ImagePositionPatient = [f"{v:.6f}" for v in geo["origin"] + geo["normal"] * s * geo["step"]]
        group.PlanePositionSequence = Sequence([plane])
        per_frame.append(group)
        frames.append(np.ascontiguousarray(stored[:, :, s].T))
    ds.PerFrameFunctionalGroupsSequence = Sequence(per_frame)
    ds.PixelData = np.stack(frames).astype("<i2").tobytes()
    save_dicom(ds, path)
    return path


def write_samples(folder: Path) -> dict[str, Path]:
    """One small valid file per format (name → path); all hold the same 3D ramp where 3D."""
    import nibabel as nib
    import nrrd
    import tifffile
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    vol = (np.arange(4 * 5 * 6, dtype=np.int16).reshape(4, 5, 6) * 7 - 50)
    aff = np.diag([1.5, 2.0, 2.5, 1.0])
    out = {}
    for name in ("vol.nii", "vol.nii.gz"):
        nib.save(nib.Nifti1Image(vol, aff), str(folder / name))
        out[name] = folder / name
    nrrd.write(str(folder / "vol.nrrd"), vol, {"space": "left-posterior-superior",
                                              "space directions": np.diag([1.5, 2.0, 2.5]),
                                              "encoding": "gzip"})
    out["vol.nrrd"] = folder / "vol.nrrd"
    nrrd.write(str(folder / "raw.nrrd"), vol, {"space": "right-anterior-superior",
                                              "space directions": np.diag([1.5, 2.0, 2.5]),
                                              "encoding": "raw"})
    out["raw.nrrd"] = folder / "raw.nrrd"
    geo = coronal_geometry(cols=4, rows=3, n_slices=3)
    write_dicom_series(folder / "series", geo)
    out["series"] = folder / "series"
    out["slice.dcm"] = sorted((folder / "series").iterdir())[0]
    out["multiframe.dcm"] = write_multiframe(folder / "multiframe.dcm", geo)
    tifffile.imwrite(str(folder / "stack.tif"), np.transpose(vol, (2, 1, 0)).astype(np.uint16),
                     imagej=True, resolution=(1 / 0.5, 1 / 0.5), metadata={"spacing": 2.0, "unit": "um", "axes": "ZYX"})
    out["stack.tif"] = folder / "stack.tif"
    tifffile.imwrite(str(folder / "stack.ome.tif"), np.transpose(vol, (2, 1, 0)).astype(np.int16),
                     photometric="minisblack",
                     metadata={"axes": "ZYX", "PhysicalSizeX": 1.5, "PhysicalSizeY": 2.0,
                               "PhysicalSizeZ": 2.5, "PhysicalSizeXUnit": "mm",
                               "PhysicalSizeYUnit": "mm", "PhysicalSizeZUnit": "mm"})
    out["stack.ome.tif"] = folder / "stack.ome.tif"
    np.save(folder / "vol.npy", vol)
    out["vol.npy"] = folder / "vol.npy"
    np.savez_compressed(folder / "vol.npz", data=vol, spacing=np.array([1.5, 2.0, 2.5]))
    out["vol.npz"] = folder / "vol.npz"
    grey = (np.arange(12 * 10).reshape(12, 10) * 2).astype(np.uint8)
    Image.fromarray(grey).save(folder / "grey.png")
    out["grey.png"] = folder / "grey.png"
    rgb = np.stack([grey, 255 - grey, grey // 2], axis=-1)
    Image.fromarray(rgb).save(folder / "rgb.jpg", quality=95)
    out["rgb.jpg"] = folder / "rgb.jpg"
    return out


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    return write_samples(tmp_path_factory.mktemp("samples"))


@pytest.mark.parametrize("name", ["vol.nii", "vol.nii.gz", "vol.nrrd", "raw.nrrd", "vol.npz",
                                  "stack.ome.tif"])
def test_ramp_samples_load_to_the_same_volume(samples, name):
    vol = load_volume(samples[name])
    ref = np.arange(4 * 5 * 6, dtype=np.int16).reshape(4, 5, 6) * 7 - 50
    expected = ref
    if name == "vol.nrrd":  # stored LPS: x and y flip on the way to RAS
        expected = ref[::-1, ::-1, :]
    assert vol.data.shape == (4, 5, 6)
    np.testing.assert_array_equal(vol.data, expected)
    assert vol.spacing == pytest.approx((1.5, 2.0, 2.5))


@pytest.mark.parametrize("name,shape", [("series", (4, 3, 3)), ("slice.dcm", (4, 1, 3)),
                                        ("multiframe.dcm", (4, 3, 3)), ("stack.tif", (4, 5, 6)),
                                        ("vol.npy", (4, 5, 6)), ("grey.png", (12, 10)),
                                        ("rgb.jpg", (12, 10, 3))])
def test_other_samples_load(samples, name, shape):
    vol = load_volume(samples[name])
    assert vol.data.shape == shape
    if name == "stack.tif":  # the ramp, stored as (z, y, x) pages
        ref = np.arange(4 * 5 * 6).reshape(4, 5, 6) * 7 - 50
        np.testing.assert_array_equal(vol.data, ref.astype(np.uint16))
    if name in ("series", "multiframe.dcm"):
        assert vol.metadata["units"] == "HU"
