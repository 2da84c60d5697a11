"""The bad-input corpus (issue 23), made at test time: small files into a folder, nothing committed.

``build(folder)`` writes every bad input and returns the cases: each a :class:`Case` with the
``tagcast`` arguments to run, the outputs that must not exist afterwards and the file whose
name the error line must contain (when one is to blame).  Every case must end with exactly one
stderr line ``tagcast: error: …``, exit status 2 and nothing partial left in its folder.

Families: truncated and lying headers of ``.seg.nrrd``, mask folders, MetaImage, OME-Zarr
(missing level, broken metadata, inconsistent levels, wrong axes, corrupt chunk), DICOM folders
(mixed grids, junk), TIFF stacks, ``.npy``/``.npz``, symlink loops, a FIFO; and ``grow``,
``islands``, ``relabel``, ``convert`` with every argument out of range.

Run it alone to see the files: ``python -m tests.corpus.generate /tmp/corpus``.
"""

from __future__ import annotations

import gzip
import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import nibabel as nib
import numpy as np

HUGE = "9" * 5000      # past Python's 4,300-digit int() limit


@dataclass
class Case:
    family: str
    name: str
    argv: list[str]
    outputs: list[Path] = field(default_factory=list)   # must not exist afterwards
    blame: str | None = None                           # a name the error line must contain


def _nii(path: Path, arr, affine=None) -> Path:
    nib.save(nib.Nifti1Image(np.asarray(arr), np.eye(4) if affine is None else affine), str(path))
    return path


def _image():
    return (np.arange(10 * 9 * 8, dtype=np.int16).reshape(10, 9, 8) % 50) * 10


def _labels():
    lab = np.zeros((10, 9, 8), np.uint8)
    lab[1:4, 1:4, 1:4] = 3
    lab[6:9, 5:8, 4:7] = 3
    lab[5, 1, 1] = 7
    return lab


class _Builder:
    def __init__(self, folder: Path):
        self.d = folder
        self.cases: list[Case] = []
        folder.mkdir(parents=True, exist_ok=True)
        self.img = _nii(folder / "img.nii.gz", _image())
        self.lab = _nii(folder / "lab.nii.gz", _labels())
        self.out = folder / "out"          # each case's outputs live under here
        self.out.mkdir(exist_ok=True)

    def add(self, family, name, argv, outputs=(), blame=None):
        self.cases.append(Case(family, name, [str(a) for a in argv], [Path(o) for o in outputs],
                               blame))

    def info(self, family, name, path, blame=True):
        self.add(family, name, ["info", path], blame=Path(path).name if blame else None)

    def sub(self, name: str) -> Path:
        p = self.d / name
        p.mkdir(parents=True, exist_ok=True)
        return p


# ---- .seg.nrrd --------------------------------------------------------------------------------
def _seg_nrrd_text(sizes=(10, 9, 8), segments=None, extra="", encoding="raw") -> bytes:
    segments = segments if segments is not None else [("0", "liver", "1", "0", "0 9 0 8 0 7")]
    lines = ["NRRD0004", "type: unsigned char", "dimension: 3", "space: left-posterior-superior",
             f"sizes: {' '.join(map(str, sizes))}",
             "space directions: (1,0,0) (0,1,0) (0,0,1)", "kinds: domain domain domain",
             f"encoding: {encoding}", "space origin: (0,0,0)"]
    for idx, name, value, layer, extent in segments:
        lines += [f"Segment{idx}_ID:=Segment_{name}", f"Segment{idx}_Name:={name}",
                  f"Segment{idx}_LabelValue:={value}", f"Segment{idx}_Layer:={layer}",
                  f"Segment{idx}_Extent:={extent}", f"Segment{idx}_Color:=0.5 0.5 0.5"]
    return ("\n".join(lines) + extra + "\n\n").encode()


def seg_nrrd(b: _Builder) -> None:
    d = b.sub("seg")
    voxels = _labels().tobytes(order="F")
    cases = {
        "truncated voxel data": _seg_nrrd_text() + voxels[:100],
        "header only": _seg_nrrd_text(),
        "sizes lie (claims 1000^3)": _seg_nrrd_text(sizes=(1000, 1000, 1000)) + voxels,
        "LabelValue 0 (background)": _seg_nrrd_text(segments=[("0", "seg0", "0", "0", "0 9 0 8 0 7")]) + voxels,
        "LabelValue 10^30": _seg_nrrd_text(segments=[("0", "big", "1" + "0" * 30, "0", "0 9 0 8 0 7")]) + voxels,
        "LabelValue 5000 digits": _seg_nrrd_text(segments=[("0", "big", HUGE, "0", "0 9 0 8 0 7")]) + voxels,
        "segment index 5000 digits": _seg_nrrd_text(segments=[(HUGE, "x", "1", "0", "0 9 0 8 0 7")]) + voxels,
        "LabelValue not a number": _seg_nrrd_text(segments=[("0", "x", "one", "0", "0 9 0 8 0 7")]) + voxels,
        "Layer 7 of a 1-layer file": _seg_nrrd_text(segments=[("0", "x", "1", "7", "0 9 0 8 0 7")]) + voxels,
        "gzip encoding, raw bytes": _seg_nrrd_text(encoding="gzip") + voxels,
        "gzip cut short": _seg_nrrd_text(encoding="gzip") + gzip.compress(voxels)[:30],
        "dimension 3 but 2 sizes": _seg_nrrd_text(sizes=(10, 9)) + voxels,
    }
    for i, (name, blob) in enumerate(cases.items()):
        p = d / f"s{i}.seg.nrrd"
        p.write_bytes(blob)
        b.info("seg.nrrd", name, p)
    # a good .seg.nrrd relabelled onto a bad output: refused before the work
    b.add("seg.nrrd", "relabel to an existing output without --force",
          ["relabel", b.lab, "-o", b.img, "--map", "3:4"], blame=b.img.name)


# ---- mask folders -----------------------------------------------------------------------------
def mask_folders(b: _Builder) -> None:
    lab = _labels()
    d = b.sub("masks_truncated")
    _nii(d / "liver.nii.gz", (lab == 3).astype(np.uint8))
    blob = (d / "liver.nii.gz").read_bytes()
    (d / "spleen.nii.gz").write_bytes(blob[: len(blob) // 2])
    b.info("mask folder", "one mask truncated", d, blame=False)
    d = b.sub("masks_grid")
    _nii(d / "liver.nii.gz", (lab == 3).astype(np.uint8))
    _nii(d / "spleen.nii.gz", np.zeros((5, 5, 5), np.uint8))
    b.info("mask folder", "masks on different grids", d, blame=False)
    d = b.sub("masks_nonbinary")
    _nii(d / "liver.nii.gz", lab)
    b.info("mask folder", "a mask holds values 0,3,7", d, blame=False)
    d = b.sub("masks_overlap")
    _nii(d / "a.nii.gz", (lab > 0).astype(np.uint8))
    _nii(d / "b.nii.gz", (lab == 3).astype(np.uint8))
    b.info("mask folder", "overlapping masks", d, blame=False)
    d = b.sub("masks_header_lies")
    good = nib.Nifti1Image((lab > 0).astype(np.uint8), np.eye(4)).to_bytes()
    hdr = bytearray(good)
    hdr[42:44] = (4000).to_bytes(2, "little")        # dim[1] lies: 4000 voxels along x
    (d / "liver.nii").write_bytes(bytes(hdr))
    b.info("mask folder", "a mask's header lies about its size", d, blame=False)
    d = b.sub("masks_random")
    (d / "liver.nii.gz").write_bytes(os.urandom(300))
    b.info("mask folder", "a mask of random bytes", d, blame=False)
    d = b.sub("masks_loop")
    _nii(d / "liver.nii.gz", (lab == 3).astype(np.uint8))
    os.symlink(d / "kidney.nii.gz", d / "spleen.nii.gz")
    os.symlink(d / "spleen.nii.gz", d / "kidney.nii.gz")
    b.info("mask folder", "masks that are a symlink loop", d, blame=False)


# ---- MetaImage --------------------------------------------------------------------------------
def _mha(dims="10 9 8", etype="MET_UCHAR", extra="", data=b"x" * 720, datafile="LOCAL") -> bytes:
    text = (f"ObjectType = Image\nNDims = 3\n{extra}DimSize = {dims}\nElementType = {etype}\n"
            f"ElementSpacing = 1 1 1\nElementDataFile = {datafile}\n")
    return text.encode() + (data if datafile == "LOCAL" else b"")


def metaimage(b: _Builder) -> None:
    d = b.sub("mha")
    cases = {
        "DimSize inf 2 2": _mha("inf 2 2"),
        "DimSize 1e300 2 2": _mha("1e300 2 2"),
        "DimSize 4294967296 4294967296 4": _mha("4294967296 4294967296 4"),
        "DimSize -3 9 8": _mha("-3 9 8"),
        "DimSize of 2 numbers for NDims 3": _mha("10 9"),
        "DimSize 5000 digits": _mha(f"{HUGE} 2 2"),
        "ElementNumberOfChannels = x": _mha(extra="ElementNumberOfChannels = x\n"),
        "ElementNumberOfChannels = 0": _mha(extra="ElementNumberOfChannels = 0\n"),
        "ElementType MET_WEIRD": _mha(etype="MET_WEIRD"),
        "voxel data truncated": _mha(data=b"x" * 100),
        "ElementSpacing 0 1 1": _mha(extra="").replace(b"ElementSpacing = 1 1 1", b"ElementSpacing = 0 1 1"),
        "NDims = 9": _mha().replace(b"NDims = 3", b"NDims = 9"),
        "CompressedData with raw bytes": _mha(extra="CompressedData = True\nCompressedDataSize = 720\n"),
        "TransformMatrix of 4 numbers": _mha(extra="TransformMatrix = 1 0 0 1\n"),
    }
    for i, (name, blob) in enumerate(cases.items()):
        p = d / f"m{i}.mha"
        p.write_bytes(blob)
        b.info("MetaImage", name, p)
    p = d / "missing.mhd"
    p.write_bytes(_mha(datafile="gone.raw"))
    b.info("MetaImage", "ElementDataFile missing", p)
    p = d / "devzero.mhd"
    p.write_bytes(_mha(datafile="/dev/zero"))
    b.info("MetaImage", "ElementDataFile is /dev/zero", p)
    p = d / "dir.mhd"
    (d / "adir").mkdir()
    p.write_bytes(_mha(datafile="adir"))
    b.info("MetaImage", "ElementDataFile is a folder", p)


# ---- OME-Zarr ---------------------------------------------------------------------------------
def _good_zarr(b: _Builder) -> Path:
    from tagcast.cli.main import main

    z = b.d / "good.ome.zarr"
    if not z.exists():
        assert main(["convert", str(b.img), "--labels", str(b.lab), "-o", str(z), "--chunks", "8",
                     "--levels", "2"]) == 0
    return z


def _zarr_copy(b: _Builder, name: str) -> tuple[Path, dict]:
    z = b.d / "zarr" / f"{name}.ome.zarr"
    z.parent.mkdir(exist_ok=True)
    shutil.copytree(_good_zarr(b), z)
    return z, json.loads((z / "zarr.json").read_text())


def _put(z: Path, doc: dict, rel="zarr.json") -> None:
    (z / rel).write_text(json.dumps(doc))


def ome_zarr(b: _Builder) -> None:
    def case(name, edit):
        z, doc = _zarr_copy(b, f"z{len(b.cases)}")
        edit(z, doc)
        b.info("OME-Zarr", name, z)

    def ms(doc):
        return doc["attributes"]["ome"]["multiscales"][0]

    def lv(doc, i):   # the level's folder as the writer named it ('s0' now, '0' in ome-zarr 0.12)
        return ms(doc)["datasets"][i]["path"]

    case("level-0 folder deleted", lambda z, doc: shutil.rmtree(z / lv(doc, 0)))
    case("zarr.json truncated", lambda z, doc: (z / "zarr.json").write_text(json.dumps(doc)[:120]))
    case("zarr.json not JSON", lambda z, doc: (z / "zarr.json").write_bytes(os.urandom(64)))

    def edit_ms(fn):
        def run(z, doc):
            fn(doc)
            _put(z, doc)
        return run

    case("dataset path missing", edit_ms(lambda doc: ms(doc)["datasets"][0].pop("path")))
    case("dataset path absent on disk", edit_ms(lambda doc: ms(doc)["datasets"][0].update(path="nope")))
    case("dataset path with ..", edit_ms(lambda doc: ms(doc)["datasets"][0].update(path="../../etc")))
    case("dataset path a number", edit_ms(lambda doc: ms(doc)["datasets"][0].update(path=5)))
    case("multiscales a dict", edit_ms(lambda doc: doc["attributes"]["ome"].update(multiscales={"a": 1})))
    case("multiscales empty", edit_ms(lambda doc: doc["attributes"]["ome"].update(multiscales=[])))
    case("datasets empty", edit_ms(lambda doc: ms(doc).update(datasets=[])))
    case("string scales", edit_ms(lambda doc: ms(doc)["datasets"][0]["coordinateTransformations"][0]
                                  .update(scale=["a", "b", "c"])))
    case("zero scale", edit_ms(lambda doc: ms(doc)["datasets"][0]["coordinateTransformations"][0]
                               .update(scale=[0, 1, 1])))
    case("scale of 2 numbers", edit_ms(lambda doc: ms(doc)["datasets"][0]["coordinateTransformations"][0]
                                       .update(scale=[1, 1])))
    case("tagcast attribute a string", edit_ms(lambda doc: doc["attributes"].update(tagcast="x")))
    case("tagcast affine a string", edit_ms(lambda doc: doc["attributes"]["tagcast"].update(affine="eye")))
    case("tagcast affine 3x3", edit_ms(lambda doc: doc["attributes"]["tagcast"].update(
        affine=[[1, 0, 0], [0, 1, 0], [0, 0, 1]])))
    case("axes c,t,x", edit_ms(lambda doc: ms(doc).update(axes=[{"name": "c", "type": "channel"},
                                                                {"name": "t", "type": "time"},
                                                                {"name": "x", "type": "space"}])))
    case("axes of 2 for 3D data", edit_ms(lambda doc: ms(doc).update(axes=ms(doc)["axes"][:2])))
    case("axes names repeated", edit_ms(lambda doc: ms(doc).update(
        axes=[{"name": "x", "type": "space"}] * 3)))

    def inconsistent(z, doc):   # level 1 claims to be bigger than level 0
        arr = json.loads((z / lv(doc, 1) / "zarr.json").read_text())
        arr["shape"] = [40, 40, 40]
        _put(z, arr, f"{lv(doc, 1)}/zarr.json")
    case("levels of inconsistent shape", inconsistent)

    def complex_dtype(z, doc):
        arr = json.loads((z / lv(doc, 0) / "zarr.json").read_text())
        arr["data_type"] = "complex64"
        arr["fill_value"] = [0.0, 0.0]
        _put(z, arr, f"{lv(doc, 0)}/zarr.json")
    case("complex dtype", complex_dtype)

    def array_json_broken(z, doc):
        (z / lv(doc, 0) / "zarr.json").write_text("{\"shape\": [")
    case("level array metadata truncated", array_json_broken)

    def corrupt_chunk(z, doc):
        chunks = sorted(p for p in (z / lv(doc, 0)).rglob("*") if p.is_file() and p.name != "zarr.json")
        for c in chunks:
            c.write_bytes(os.urandom(max(c.stat().st_size, 16)))
    case("every chunk corrupt", corrupt_chunk)

    def labels_props(z, doc):
        ldoc = json.loads((z / "labels" / "labels" / "zarr.json").read_text())
        ldoc["attributes"]["ome"]["image-label"]["properties"] = [{"label-value": "x", "name": 5}]
        ldoc["attributes"]["ome"]["image-label"]["colors"] = "red"
        _put(z, ldoc, "labels/labels/zarr.json")
    z, doc = _zarr_copy(b, "badlabels")
    labels_props(z, doc)
    b.add("OME-Zarr", "bad image-label properties (info --labels)",
          ["info", z / "labels" / "labels", "--labels"], blame="labels")
    b.add("OME-Zarr", "bad image-label properties (convert)",
          ["convert", z, "-o", b.out / "from_badlabels.ome.zarr"],
          outputs=[b.out / "from_badlabels.ome.zarr"], blame="labels")


# ---- DICOM ------------------------------------------------------------------------------------
def dicom(b: _Builder) -> None:
    from tests.io.test_io_samples import coronal_geometry, write_dicom_series

    d = b.sub("dicom_junk")
    for i in range(3):
        (d / f"IM{i}").write_bytes(os.urandom(400))
    b.info("DICOM", "a folder of junk files", d, blame=False)
    d = b.sub("dicom_empty")
    b.info("DICOM", "an empty folder", d, blame=False)
    import pydicom

    for name, slope, intercept in (("overflow", "1e38", "0"), ("intercept", "1", "1e38")):
        d = b.sub(f"dicom_rescale_{name}")
        for f in write_dicom_series(d, coronal_geometry(cols=4, rows=3, n_slices=3)):
            ds = pydicom.dcmread(str(f))
            ds.RescaleSlope, ds.RescaleIntercept = slope, intercept
            ds.save_as(str(f))
        b.info("DICOM", f"RescaleSlope {slope} / Intercept {intercept}", d, blame=False)
    d = b.sub("dicom_truncated")
    files = write_dicom_series(d, coronal_geometry(cols=4, rows=3, n_slices=3))
    for f in files:
        f.write_bytes(f.read_bytes()[:200])
    b.info("DICOM", "every slice truncated", d, blame=False)
    b.add("DICOM", "--series-uid that is not there",
          ["info", b.d / "dicom_rescale_overflow", "--series-uid", "1.2.3.4.5"], blame=None)


# ---- TIFF, NumPy, links, special files -------------------------------------------------------
def tiff_numpy_links(b: _Builder) -> None:
    import tifffile

    d = b.sub("tiff")
    stack = np.zeros((4, 6, 5), np.uint16)
    tifffile.imwrite(str(d / "ok.tif"), stack)
    blob = (d / "ok.tif").read_bytes()
    (d / "truncated.tif").write_bytes(blob[: len(blob) // 3])
    b.info("TIFF", "truncated stack", d / "truncated.tif")
    (d / "header.tif").write_bytes(b"II*\0" + os.urandom(60))
    b.info("TIFF", "a TIFF header and noise", d / "header.tif")
    tifffile.imwrite(str(d / "c128.tif"), np.zeros((4, 6, 5), np.complex64))
    b.info("TIFF", "complex voxels", d / "c128.tif")

    d = b.sub("numpy")
    np.save(d / "object.npy", np.array([{"a": 1}, None], dtype=object))
    b.info("NumPy", ".npy of object dtype", d / "object.npy")
    np.save(d / "ok.npy", np.zeros((4, 5, 6), np.float32))
    (d / "truncated.npy").write_bytes((d / "ok.npy").read_bytes()[:200])
    b.info("NumPy", "truncated .npy", d / "truncated.npy")
    np.savez(d / "empty.npz")
    b.info("NumPy", "empty .npz", d / "empty.npz")
    np.save(d / "str.npy", np.array([["a", "b"], ["c", "d"]]))
    b.info("NumPy", ".npy of strings", d / "str.npy")
    np.save(d / "one_d.npy", np.zeros(30, np.float32))
    b.info("NumPy", "1-D .npy", d / "one_d.npy")
    np.save(d / "complex.npy", np.zeros((4, 5, 6), np.complex64))
    b.info("NumPy", "complex .npy", d / "complex.npy")
    np.savez(d / "two.npz", a=np.zeros((3, 3, 3)), b=np.ones((2, 2, 2)))
    b.info("NumPy", ".npz of two arrays", d / "two.npz")

    d = b.sub("links")
    os.symlink(d / "b.nii.gz", d / "a.nii.gz")
    os.symlink(d / "a.nii.gz", d / "b.nii.gz")
    b.info("links", "symlink loop a -> b -> a", d / "a.nii.gz")
    os.symlink(d / "nowhere.nii.gz", d / "dangling.nii.gz")
    b.info("links", "dangling symlink", d / "dangling.nii.gz")
    loop_dir = b.sub("links/loopdir")
    os.symlink(loop_dir, loop_dir / "self")
    b.info("links", "a folder holding only a link to itself", loop_dir, blame=False)
    fifo = d / "x.nii.gz"
    os.mkfifo(fifo)
    b.info("special", "a FIFO named x.nii.gz (would block)", fifo)
    b.info("special", "a character device (/dev/null)", "/dev/null", blame=False)
    if os.geteuid() != 0:      # root reads anything: no unreadable file for root
        p = d / "secret.nii.gz"
        shutil.copy(b.img, p)
        p.chmod(0)
        b.info("special", "an unreadable file", p)


# ---- commands with every argument out of range -----------------------------------------------
def commands(b: _Builder) -> None:
    o = b.out
    seeds = _nii(b.d / "seeds.nii.gz", (_labels() == 7).astype(np.uint8) * 2)
    other_grid = _nii(b.d / "other_grid.nii.gz", np.ones((4, 4, 4), np.uint8))
    floats = _nii(b.d / "frac.nii.gz", np.full((10, 9, 8), 0.5, np.float32))
    grow = ["grow", b.img, "--seeds", seeds, "-o"]
    for name, extra in {
        "--background 5000 digits": ["--background", HUGE],
        "--background -1e9": ["--background", "-1000000000"],
        "--background not a number": ["--background", "x"],
        "--method unknown": ["--method", "magic"],
        "--seeds on another grid": [],
        "--seeds missing": [],
        "--labels on another grid": ["--labels", other_grid],
        "--mask all zero": ["--mask", _nii(b.d / "zero.nii.gz", np.zeros((10, 9, 8), np.uint8))],
        "--seeds with fractional values": [],
        "--lut missing file": ["--lut", b.d / "nope.json"],
    }.items():
        out = o / f"grow_{len(b.cases)}.nii.gz"
        argv = grow + [out] + extra
        if name == "--seeds on another grid":
            argv[3] = other_grid
        elif name == "--seeds missing":
            argv[3] = b.d / "gone.nii.gz"
        elif name == "--seeds with fractional values":
            argv[3] = floats
        b.add("grow", name, argv, outputs=[out])
    b.add("grow", "-o with an unknown suffix", grow + [o / "g.xyz"], outputs=[o / "g.xyz"])
    b.add("grow", "-o into a missing folder", grow + [o / "no" / "g.nii.gz"])
    b.add("grow", "-o is the image", grow + [b.img, "--force"], blame=None)
    long_name = o / ("n" * 250 + ".nii.gz")
    b.add("grow", "-o name over 255 bytes", grow + [long_name])
    b.add("grow", "-o a folder holding other files", grow + [str(b.sub("out/notes")) + "/"],
          blame="notes")
    (o / "notes" / "todo.txt").write_text("keep me")

    isl = ["islands", b.lab, "-o"]
    for name, extra in {
        "--min-voxels -1": ["--min-voxels", "-1"],
        "--min-voxels 5000 digits": ["--min-voxels", HUGE],
        "--min-voxels 2.5": ["--min-voxels", "2.5"],
        "--connectivity 5": ["--connectivity", "5"],
        "--connectivity 18": ["--connectivity", "18"],
        "--value 0": ["--value", "0"],
        "--value absent": ["--value", "99"],
        "--value 5000 digits": ["--value", HUGE],
        "--value -5": ["--value", "-5"],
        "--lut unknown preset": ["--lut", "nosuchpreset"],
    }.items():
        out = o / f"isl_{len(b.cases)}.nii.gz"
        b.add("islands", name, isl + [out] + extra, outputs=[out])
    b.add("islands", "LABELS is an intensity float file", ["islands", floats, "-o", o / "if.nii.gz"],
          outputs=[o / "if.nii.gz"], blame=floats.name)
    b.add("islands", "3D labels to .png", isl + [o / "isl.png"], outputs=[o / "isl.png"])

    rel = ["relabel", b.lab, "-o"]
    for name, m in {
        "--map empty": "", "--map 3": "3", "--map a:b": "a:b", "--map 3:4:5": "3:4:5",
"--map 0:3": "0:3", "--map 99:1 (absent)": "99:1",
        "--map 3:1,3:2 (twice)": "3:1,3:2", "--map 3:2^63": f"3:{2 ** 63}",
        "--map 3:5000 digits": f"3:{HUGE}", "--map 5000 digits:1": f"{HUGE}:1",
        "--map 3:1.5": "3:1.5", "--map ,,,": ",,,",
    }.items():
        out = o / f"rel_{len(b.cases)}.nii.gz"
        b.add("relabel", name, rel + [out, "--map", m], outputs=[out])

    conv = ["convert", b.img, "-o"]
    for name, extra in {
        "--chunks 0": ["--chunks", "0"], "--chunks 5000": ["--chunks", "5000"],
        "--chunks 5000 digits": ["--chunks", HUGE], "--levels 0": ["--levels", "0"],
        "--levels 13": ["--levels", "13"], "--levels -1": ["--levels", "-1"],
        "--labels on another grid": ["--labels", other_grid],
        "--labels of fractional values": ["--labels", floats],
    }.items():
        out = o / f"conv_{len(b.cases)}.ome.zarr"
        b.add("convert", name, conv + [out] + extra, outputs=[out])
    b.add("convert", "-o not .zarr", conv + [o / "c.nii.gz"], outputs=[o / "c.nii.gz"])
    b.add("convert", "-o an existing file", conv + [b.lab, "--force"], blame=b.lab.name)
    other = b.sub("out/photos.zarr")
    (other / "holiday.jpg").write_bytes(b"\xff\xd8\xff keep")
    b.add("convert", "--force onto a folder that is not a zarr store", conv + [other, "--force"],
          blame="photos.zarr")
    b.add("convert", "a 2D image", ["convert", _png(b.d / "flat.png"), "-o", o / "flat.ome.zarr"],
          outputs=[o / "flat.ome.zarr"])
    b.add("render", "--focus 5000 digits", ["render", b.img, "--labels", b.lab, "--focus", HUGE,
                                            "-o", o / "r.png"], outputs=[o / "r.png"])


def other_commands(b: _Builder) -> None:
    """render / segment / view / info options out of range (refused before any GL or work)."""
    o = b.out
    render = ["render", b.img, "--labels", b.lab, "-o"]
    for name, extra in {
        "--size 0x0": ["--size", "0x0"], "--size abc": ["--size", "abc"],
        "--size 100000x100000": ["--size", "100000x100000"], "--azimuth nan": ["--azimuth", "nan"],
        "--elevation inf": ["--elevation", "inf"], "--zoom -1": ["--zoom", "-1"],
        "--zoom 0": ["--zoom", "0"], "--step 0": ["--step", "0"], "--step -2": ["--step", "-2"],
        "--gpu-budget -5": ["--gpu-budget", "-5"], "--gpu-budget nan": ["--gpu-budget", "nan"],
        "--mode magic": ["--mode", "magic"], "--view sideways": ["--view", "sideways"],
        "--object-mode 3=glow": ["--object-mode", "3=glow"], "--focus ,": ["--focus", ","],
        "--focus absent value": ["--focus", "99"], "--tf missing file": ["--tf", b.d / "no_tf.json"],
        "--demo-size 5 with --demo": ["--demo-size", "5"],
    }.items():
        out = o / f"render_{len(b.cases)}.png"
        argv = render + [out] + extra
        if name.startswith("--demo-size"):
            argv = ["render", "--demo", "-o", out] + extra
        b.add("render", name, argv, outputs=[out])
    seg = ["segment", b.img, "-o"]
    for name, extra in {
        "--k -3": ["--k", "-3"], "--k 100000": ["--k", "100000"],
        "--params missing": ["--params", b.d / "nope.json"],
        "--params not JSON": ["--params", b.lab],
        "--mask on another grid": ["--mask", b.d / "other_grid.nii.gz"],
        "--report into a missing folder": ["--report", o / "no" / "r.json"],
    }.items():
        out = o / f"seg_{len(b.cases)}.nii.gz"
        b.add("segment", name, seg + [out] + extra, outputs=[out])
    for name, argv in {
        "view --frames 0": ["view", "--demo", "--frames", "0"],
        "view --demo-size 4": ["view", "--demo", "--demo-size", "4", "--frames", "1"],
        "view --screenshot without --frames": ["view", "--demo", "--screenshot", o / "v.png"],
        "view --size 10x10": ["view", "--demo", "--frames", "1", "--size", "10x10"],
        "view FILE and --demo": ["view", b.img, "--demo", "--frames", "1"],
        "info --series-uid on a NIfTI": ["info", b.img, "--series-uid", "1.2.3"],
        "info --like on another grid": ["info", b.lab, "--labels", "--like", b.d / "other_grid.nii.gz"],
        "info --lut on an intensity volume": ["info", b.img, "--volume", "--lut", "totalseg"],
        "an unknown command": ["fly", b.img],
        "an unknown option": ["info", b.img, "--colour", "red"],
    }.items():
        b.add("commands", name, argv, outputs=[o / "v.png"])


def _png(path: Path) -> Path:
    from PIL import Image

    Image.fromarray(np.zeros((8, 8), np.uint8)).save(path)
    return path


# ---- NIfTI and NRRD headers that lie ---------------------------------------------------------
def nifti_nrrd(b: _Builder) -> None:
    d = b.sub("headers")
    good = bytearray(nib.Nifti1Image(_image(), np.eye(4)).to_bytes())

    def nii(name, edit):
        blob = bytearray(good)
        edit(blob)
        p = d / f"h{len(b.cases)}.nii"
        p.write_bytes(bytes(blob))
        b.info("NIfTI/NRRD", name, p)

    def put(off, fmt, *vals):
        import struct

        return lambda blob: blob.__setitem__(slice(off, off + struct.calcsize(fmt)),
                                             struct.pack(fmt, *vals))
    nii("dim[1] claims 30000 voxels", put(42, "<h", 30000))
    nii("dim[0] = 9", put(40, "<h", 9))
    nii("dim[0] = 0", put(40, "<h", 0))
    nii("datatype 9999 (unknown)", put(70, "<h", 9999))
    nii("vox_offset beyond the file", put(108, "<f", 1e9))
    nii("sform of NaN", lambda blob: (put(254, "<h", 1)(blob), put(280, "<ffff", *[float("nan")] * 4)(blob)))
    nii("qform of NaN quaternion", lambda blob: (put(252, "<h", 1)(blob), put(254, "<h", 0)(blob),
                                                 put(256, "<fff", *[float("nan")] * 3)(blob)))
    nii("truncated to the header", lambda blob: blob.__delitem__(slice(400, None)))
    p = d / "cut.nii.gz"
    p.write_bytes(gzip.compress(bytes(good))[:300])
    b.info("NIfTI/NRRD", ".nii.gz cut short", p)
    text = ("NRRD0004\ntype: short\ndimension: 3\nsizes: 10 9 8\nencoding: raw\n"
            "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n")
    raw = _image().tobytes(order="F")
    for name, blob in {
        "sizes lie": text.replace("10 9 8", "100 90 80") + "\n" + raw.decode("latin-1"),
        "type unknown": text.replace("short", "quaternion") + "\n" + raw.decode("latin-1"),
        "encoding unknown": text.replace("raw", "zstd-magic") + "\n" + raw.decode("latin-1"),
        "space unknown": text.replace("left-posterior-superior", "inside-out") + "\n",
        "space directions degenerate": text.replace("(0,1,0)", "(1,0,0)") + "\n" + raw.decode("latin-1"),
        "detached data file missing": text + "data file: gone.raw\n\n",
        "4D with a time axis": text.replace("dimension: 3", "dimension: 4").replace(
            "sizes: 10 9 8", "sizes: 10 9 8 2").replace("(0,0,1)", "(0,0,1) none") + "\n" + raw.decode("latin-1") * 2,
    }.items():
        p = d / f"n{len(b.cases)}.nrrd"
        p.write_bytes(blob.encode("latin-1") if "\n\n" in blob[:400] else (blob + "\n").encode("latin-1"))
        b.info("NIfTI/NRRD", name, p)


FAMILIES = (nifti_nrrd, seg_nrrd, mask_folders, metaimage, ome_zarr, dicom, tiff_numpy_links, commands,
            other_commands)


def build(folder: Path) -> list[Case]:
    """Write the corpus into ``folder``; return its cases."""
    b = _Builder(Path(folder))
    for family in FAMILIES:
        family(b)
    return b.cases


if __name__ == "__main__":
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "corpus")
    for c in build(target):
        print(f"{c.family:12s} {c.name}: tagcast {' '.join(a[:60] for a in c.argv)}")
