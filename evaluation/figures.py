"""Shared helpers of the evaluation scripts (``evaluation/eval_*.py``): arguments, data, saving.

matplotlib is a bench-only extra (it is not a runtime dependency of tagcast); every plotting
function imports it lazily and selects the non-interactive ``Agg`` backend.

PNG files written here are kept small (the docs carry them in git): :func:`save_png` re-encodes a
file that exceeds ``max_kb`` as a 256-colour palette PNG, and then downsamples it if still too big.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

FIGURES = REPO / "docs" / "figures"
TOTALSEG = REPO.parent / "shared" / "data" / "totalseg"
CT_FILE = TOTALSEG / "example_ct_sm.nii.gz"
SEG_FILE = TOTALSEG / "example_seg.nii.gz"
ATTRIBUTION = "example scans from TotalSegmentator's test files"
MAX_KB = 300


# ---------------------------------------------------------------------------- arguments
def parser(prog: str, doc: str) -> argparse.ArgumentParser:
    """The common options: ``--quick`` (tiny inputs, for the test), ``--out DIR``, ``--json FILE``."""
    ap = argparse.ArgumentParser(prog=f"python3 -m evaluation.{prog}",
                                 description=(doc or "").split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="tiny inputs (32³ demo, 64×64 images): seconds, for the test")
    ap.add_argument("--out", default=str(FIGURES), metavar="DIR",
                    help=f"folder for the PNG figures (default {FIGURES.relative_to(REPO)})")
    ap.add_argument("--json", metavar="FILE", help="also write every printed number to this JSON file")
    return ap


def timed_main(args, work, *, key: str = "seconds") -> int:
    """The end every figure script's ``main`` shares: ``work()`` returns the results dict, its
    wall time goes in as ``res[key]`` (and is printed), the whole is written to ``--json``."""
    import time

    t0 = time.perf_counter()
    res = work()
    res[key] = round(time.perf_counter() - t0, 1)
    print(f"\n(total {res[key]} s)")
    write_json(args.json, res)
    return 0


def write_json(path: str | None, data: dict) -> None:
    """Write ``data`` as JSON (NaN → null) when ``path`` is given."""
    if not path:
        return
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(_finite(data), indent=1))


def _finite(obj):
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# ---------------------------------------------------------------------------- data
def real_ct_available() -> bool:
    """True when the shared TotalSegmentator example CT and its labels are on disk."""
    return CT_FILE.exists() and SEG_FILE.exists()


def load_real_ct():
    """(Volume, LabelVolume, LookupTable) of example_ct_sm + example_seg with TotalSegmentator names."""
    from tagcast.io import load_labels, load_volume
    from tagcast.model.lut_presets import totalseg_lut

    vol = load_volume(str(CT_FILE))
    lab = load_labels(str(SEG_FILE), like=vol)
    return vol, lab, totalseg_lut(lab.values)


def ct_transfer_function(lo: float = -1024.0, hi: float = 1500.0):
    """A conventional CT transfer function in HU (points ``(HU, r, g, b, a)``, a per voxel step).

    Air and lung transparent, fat faint yellow, soft tissue faint red, contrast/bone ivory and
    nearly opaque — the standard "one global 1D TF" the paper compares against.
    """
    pts = [(-1024, 0.0, 0.0, 0.0, 0.0), (-300, 0.0, 0.0, 0.0, 0.0), (-100, 0.9, 0.8, 0.5, 0.01),
           (20, 0.8, 0.35, 0.3, 0.03), (80, 0.85, 0.45, 0.4, 0.06), (180, 0.95, 0.85, 0.7, 0.25),
           (400, 1.0, 0.97, 0.9, 0.7), (1500, 1.0, 1.0, 1.0, 0.9)]
    pts = [p for p in pts if p[0] <= hi] or pts[:1]
    if pts[0][0] > lo:
        pts.insert(0, (lo, 0.0, 0.0, 0.0, 0.0))
    if pts[-1][0] < hi:
        pts.append((hi,) + pts[-1][1:])
    return [tuple(float(v) for v in p) for p in pts]


def contact_voxel(labels, a_values, b_values) -> np.ndarray | None:
    """Voxel index (float, x y z) of the centre of voxels where an object in ``a_values``
    touches one in ``b_values`` (6-neighbourhood); None when they never touch.

    Used to aim a magnified, cut-away camera at a boundary between objects.
    """
    from scipy import ndimage as ndi

    vals = labels.values[labels.ids]
    a = np.isin(vals, list(a_values))
    b = np.isin(vals, list(b_values))
    touch = a & ndi.binary_dilation(b, iterations=1)
    if not touch.any():
        return None
    pts = np.argwhere(touch)
    # the touching voxel nearest to the centre of all touching voxels (the mean may lie outside)
    centre = pts.mean(0)
    return pts[np.argmin(((pts - centre) ** 2).sum(1))].astype(float)


def voxel_to_ras(labels_or_volume, ijk) -> np.ndarray:
    """RAS mm of a voxel index through the object's affine."""
    return (np.asarray(labels_or_volume.affine, float) @ np.r_[np.asarray(ijk, float), 1.0])[:3]


# ---------------------------------------------------------------------------- saving
def save_png(fig_or_array, path, *, dpi: int = 110, max_kb: int = MAX_KB) -> Path:
    """Save a matplotlib figure or an (H, W, 3|4) uint8 array as a PNG of at most ``max_kb``.

    Returns the path.  Too large → palette PNG (256 colours) → shrunk by 3/4 steps until it fits.
    """
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(fig_or_array, np.ndarray):
        img = Image.fromarray(np.ascontiguousarray(fig_or_array))
    else:
        import matplotlib.pyplot as plt

        buf = io.BytesIO()
        fig_or_array.savefig(buf, format="png", dpi=dpi)
        plt.close(fig_or_array)
        buf.seek(0)
        img = Image.open(buf)
        img.load()
    img = img.convert("RGBA") if img.mode not in ("RGB", "RGBA") else img
    if img.mode == "RGBA" and np.all(np.asarray(img)[..., 3] == 255):
        img = img.convert("RGB")
    data = _encode(img)
    if len(data) > max_kb * 1024:
        img = img.convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT)
        data = _encode(img)
    while len(data) > max_kb * 1024 and min(img.size) > 64:
        img = img.resize((img.size[0] * 3 // 4, img.size[1] * 3 // 4))
        data = _encode(img)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)  # never a half-written figure
    return path


def _encode(img) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def pyplot():
    """matplotlib.pyplot on the Agg backend (a readable error when matplotlib is missing)."""
    try:
        import matplotlib
    except ImportError:
        raise SystemExit("the evaluation figures need matplotlib (a bench-only extra): "
                         "pip install matplotlib") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 8, "axes.titlesize": 8, "figure.titlesize": 9})
    return plt


def image_grid(panels, *, ncols: int, title: str = "", footnote: str = "", panel_inches: float = 2.2):
    """A figure of images: ``panels`` is a list of ``(image, caption)`` (None image = blank).

    Images are shown at their pixel aspect with no axes; returns the matplotlib figure.
    """
    plt = pyplot()
    nrows = max(1, math.ceil(len(panels) / ncols))
    first = next((p[0] for p in panels if p[0] is not None), np.zeros((1, 1)))
    aspect = first.shape[0] / first.shape[1]
    lines = max((str(p[1]).count("\n") + 1 for p in panels), default=1)
    fig, axes = plt.subplots(nrows, ncols, figsize=(ncols * panel_inches,
                                                    nrows * (panel_inches * aspect + 0.15 * lines)
                                                    + 0.4 + 0.2 * bool(footnote)),
                             squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (img, caption) in zip(axes.ravel(), panels):
        if img is not None:
            ax.imshow(img, cmap="gray" if np.ndim(img) == 2 else None, interpolation="nearest")
        ax.set_title(caption, fontsize=7)
    if title:
        fig.suptitle(title)
    if footnote:
        fig.text(0.01, 0.005, footnote, fontsize=6, ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.03 if footnote else 0, 1, 1))
    return fig


def markdown_table(header, rows) -> str:
    """A Markdown table (numbers formatted by the caller)."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


# ---------------------------------------------------------------------------- rendering
# One renderer + framebuffer for many frames of one scene (the app's own headless path).
from tagcast.renderer.renderer import OffscreenRenderer  # noqa: E402,F401 - re-exported for the eval scripts
