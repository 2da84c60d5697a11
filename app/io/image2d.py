"""2D images (PNG, JPEG, BMP; 2D TIFF pages) for the segmentation backend's 2D mode.

Data keeps image convention: (rows, cols) grey or (rows, cols, 3) RGB, ``uint8`` for 8-bit
images and ``float32`` otherwise (16-bit, 32-bit, float).  Alpha is dropped, palettes expanded.
Spacing comes from the file's DPI when stored, else 1 mm per pixel.
"""

from __future__ import annotations

import warnings as _pywarnings
from pathlib import Path

import numpy as np

from tagcast.errors import TagcastError
from tagcast.io.validation import RawImage, wrap_read_errors


def read(path: Path) -> RawImage:
    """Read a PNG/JPEG/BMP file with Pillow."""
    from PIL import Image

    with wrap_read_errors(path, "image"):
        with _pywarnings.catch_warnings():
            _pywarnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(str(path)) as im:
                im.load()
                dpi = im.info.get("dpi")
                if im.mode in ("P", "PA", "RGBA", "LA", "CMYK", "YCbCr", "LAB", "HSV", "1"):
                    im = im.convert("L" if im.mode in ("LA", "1") else "RGB")
                arr = np.array(im)
    raw = to_2d_image(path, arr)
    if dpi and len(dpi) == 2 and all(float(d) > 1.0 for d in dpi):  # 1 dpi = "not stored"
        col_mm, row_mm = 25.4 / float(dpi[0]), 25.4 / float(dpi[1])
        raw.spacing_2d = (row_mm, col_mm)
        raw.affine = np.diag([col_mm, row_mm, 1.0, 1.0])
    return raw


def to_2d_image(path: Path, arr: np.ndarray) -> RawImage:
    """Normalise a 2D array (grey or colour) to the Volume 2D convention."""
    arr = np.asarray(arr)
    if arr.ndim == 3 and arr.shape[-1] in (2, 4):
        arr = arr[..., :1] if arr.shape[-1] == 2 else arr[..., :3]  # drop alpha
        if arr.shape[-1] == 1:
            arr = arr[..., 0]
    if not (arr.ndim == 2 or (arr.ndim == 3 and arr.shape[-1] == 3)):
        raise TagcastError(f"image of shape {arr.shape} is neither grey nor RGB", path=path)
    source_dtype = str(arr.dtype)
    if arr.dtype == bool:
        arr = arr.astype(np.uint8)
    if arr.dtype != np.uint8:
        arr = arr.astype(np.float32)
    meta = {"format": Path(path).suffix.lstrip(".").upper() or "image", "source_dtype": source_dtype}
    return RawImage(data=np.ascontiguousarray(arr), affine=np.eye(4), source_orientation="",
                    is_2d=True, spacing_2d=(1.0, 1.0), metadata=meta)


def write_png(data: np.ndarray, tmp_path: Path) -> None:
    """Write a 2D uint8/uint16 grey array (or uint8 RGB) as PNG."""
    from PIL import Image

    arr = np.asarray(data)
    if arr.dtype == np.uint16 and arr.ndim == 2:
        img = Image.fromarray(arr.astype(np.uint16))  # mode I;16
    elif arr.dtype == np.uint8 and arr.ndim in (2, 3):
        img = Image.fromarray(arr)
    else:
        raise TagcastError(f"PNG holds uint8/uint16 grey or uint8 RGB, not {arr.dtype} "
                           f"of shape {arr.shape}")
    img.save(str(tmp_path), format="PNG")
