"""Colour-band study (the paper's Figs. 1–2): how many pixels show a colour that belongs to no object.

Every object is drawn opaque (alpha 1) with shading off, so a correct tagged renderer can only
produce the LUT colour of the first object a ray hits, or the background.  Each pixel is compared
with all LUT colours and the background (all four channels within one 8-bit step,
:func:`tagcast.renderer.sampling_reference.match_lut_colour`; a second column uses 10 steps, i.e. clearly
visible bands); a pixel that matches none is a colour band — a
blend of neighbouring objects' colours, as interpolating RGBA (``rgba`` mode, what standard ray
casting of a label volume does) produces at every boundary.

Per dataset (real CT example_ct_sm + example_seg — example scans from TotalSegmentator's test
files — and the demo phantom) and mode, it prints the share of object pixels (pixels that are
not background) with no object's colour (rays run until opaque: early termination at alpha 1), averaged over four cameras (anterior, left, superior and a
magnified view; the demo with its body wall — skin, fat, muscle — hidden), and writes ``colour_bands.png`` (bars) and ``colour_bands_images.png`` (frames
with the offending pixels painted magenta).

    python3 -m evaluation.eval_colour_bands             # 256×256, demo 128³
    python3 -m evaluation.eval_colour_bands --quick     # 64×64, demo 32³
"""

from __future__ import annotations

import sys

import numpy as np

from evaluation import figures as F

MODES = ("rgba", "nearest", "snap", "membership")
VIEWS = (("anterior", 0.0, 0.0, 1.0), ("left", 90.0, 0.0, 1.0), ("superior", 180.0, 90.0, 1.0),
         ("magnified", 30.0, 20.0, 3.0))


def opaque_lut(lut, hide=()):
    """The same objects and colours, every object alpha 1 and visible except ``hide``."""
    out = lut.copy()
    for v, e in out.entries.items():
        out.update(v, rgba=e.rgba[:3] + (1.0,), visible=v not in hide)
    return out


def colour_table(lut, values) -> np.ndarray:
    """(N, 4) candidates: row 0 the black opaque background, row c compact ID c's opaque colour."""
    tab = lut.rgba_array(values).astype(np.float64)
    tab[:, 3] = 1.0
    tab[0] = (0.0, 0.0, 0.0, 1.0)
    tab[~lut.focus_array(values)] = tab[0]   # hidden objects are anonymous: background only
    return tab


def band_mask(img: np.ndarray, table: np.ndarray, atol: float = 1.0 / 255) -> tuple[np.ndarray, np.ndarray]:
    """(no-object-colour mask, object-pixel mask) of an (H, W, 4) uint8 frame.

    ``atol``: per-channel tolerance of the colour comparison (default one 8-bit step).
    """
    from tagcast.renderer.sampling_reference import match_lut_colour

    h, w = img.shape[:2]
    px = img.reshape(-1, 4).astype(np.float64) / 255.0
    px[:, 3] = 1.0  # the framebuffer alpha is not a colour the user sees
    got = match_lut_colour(px, table, atol=atol).reshape(h, w)
    return got < 0, got != 0


def datasets(quick: bool):
    from tagcast.assets.demo import load_demo

    out = []
    if F.real_ct_available():
        out.append(("real CT", *F.load_real_ct(), ()))
    else:
        print(f"(real CT skipped: {F.CT_FILE} not found)")
    vol, lab, lut = load_demo(32 if quick else 128)
    # the demo's body wall (skin, fat, muscle) is hidden so the rays reach the organs
    out.append((f"demo {vol.data.shape[0]}³", vol, lab, lut, (1, 2, 3)))
    return out


def run(quick: bool, out_dir: str) -> dict:
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.render_settings import RenderSettings

    size = (64, 64) if quick else (256, 256)
    res = {"size": list(size), "views": [v[0] for v in VIEWS], "datasets": {}}
    shown = []
    for name, vol, lab, lut, hide in datasets(quick):
        olut = opaque_lut(lut, hide)
        table = colour_table(olut, lab.values)
        r = F.OffscreenRenderer(vol, lab, size)
        per_mode = {}
        try:
            for mode in MODES:
                s = RenderSettings(mode=mode, shading=False, background=(0, 0, 0, 1), ert_threshold=1.0)
                bad_px = obj_px = visible_px = 0
                per_view = {}
                for view, az, el, zoom in VIEWS:
                    cam = OrbitCamera.framing(vol.affine, vol.data.shape, azimuth=az, elevation=el, zoom=zoom)
                    img = r.frame(cam, olut, s)
                    bad, obj = band_mask(img, table)
                    per_view[view] = 100.0 * bad.sum() / max(obj.sum(), 1)
                    bad_px += int(bad.sum())
                    visible_px += int(band_mask(img, table, atol=10.0 / 255)[0].sum())
                    obj_px += int(obj.sum())
                    if view == "magnified":
                        marked = img[..., :3].copy()
                        marked[bad] = (255, 0, 255)
                        shown.append((img[..., :3], f"{name} · {mode}"))
                        shown.append((marked, f"{mode}: {bad.sum()} no-object px (magenta)"))
                per_mode[mode] = {"pct_object_pixels_no_object_colour": 100.0 * bad_px / max(obj_px, 1),
                                  "pct_object_pixels_off_by_more_than_10_steps": 100.0 * visible_px / max(obj_px, 1),
                                  "object_pixels": obj_px, "no_object_pixels": bad_px, "per_view_pct": per_view}
        finally:
            r.release()
        res["datasets"][name] = per_mode
        print(f"\n### {name}: pixels whose colour belongs to no object ({size[0]}×{size[1]}, "
              f"shading off, all alpha 1, {len(VIEWS)} views)\n")
        print(F.markdown_table(["mode", "object pixels", "no-object colour", "share %", "off by >10/255 %"]
                               + [f"{v[0]} %" for v in VIEWS],
                               [[m, d["object_pixels"], d["no_object_pixels"],
                                 f"{d['pct_object_pixels_no_object_colour']:.3f}",
                                 f"{d['pct_object_pixels_off_by_more_than_10_steps']:.3f}"]
                                + [f"{d['per_view_pct'][v[0]]:.3f}" for v in VIEWS] for m, d in per_mode.items()]))
    plt = F.pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 2.8))
    names = list(res["datasets"])
    width = 0.8 / max(len(names), 1)
    for i, n in enumerate(names):
        ys = [res["datasets"][n][m]["pct_object_pixels_no_object_colour"] for m in MODES]
        bars = ax.bar(np.arange(len(MODES)) + i * width, ys, width, label=n)
        ax.bar_label(bars, fmt="%.2f", fontsize=6)
    ax.set_xticks(np.arange(len(MODES)) + width * (len(names) - 1) / 2, MODES)
    ax.set_ylabel("object pixels with no object's colour (%)")
    ax.set_title("Colour bands: opaque objects, shading off (mean of 4 views)")
    ax.legend()
    fig.tight_layout()
    res["figure"] = str(F.save_png(fig, f"{out_dir}/colour_bands.png", dpi=120))
    keep = [p for p in shown if p[1].split(" · ")[-1] in ("rgba", "snap") or p[1].startswith(("rgba:", "snap:"))]
    fig = F.image_grid(keep, ncols=4, title="Magnified view: rgba (interpolated colours) vs snap (interpolated IDs)",
                       footnote=f"real CT: {F.ATTRIBUTION}", panel_inches=2.2)
    res["figure_images"] = str(F.save_png(fig, f"{out_dir}/colour_bands_images.png", dpi=110))
    print(f"\nfigures: {res['figure']}, {res['figure_images']}")
    return res


def main(argv=None) -> int:
    args = F.parser("eval_colour_bands", __doc__).parse_args(argv)
    return F.timed_main(args, lambda: run(args.quick, args.out))


if __name__ == "__main__":
    sys.exit(main())
