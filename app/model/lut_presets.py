"""The built-in LUT presets (``--lut demo|figure17|totalseg`` and the panel's preset buttons).

``demo`` names the embedded phantom's organs, ``figure17`` is the paper's Figure 17 table, and
``totalseg`` gives TotalSegmentator class names anatomical colours by rule: the CT task
"total" (``tagcast/assets/totalseg_names.json``) or the MR task "total_mr"
(``totalseg_mr_names.json``; its numbering differs), chosen per label volume by
:func:`tagcast.model.totalseg_fit.choose_task`.  The JSON tables are package data in
:mod:`tagcast.assets`; this module only reads them, so the model never imports the demo code.
"""

from __future__ import annotations

import json
from importlib import resources

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.lut import LookupTable, LutEntry, default_colour


def _asset_json(filename: str) -> dict:
    """A JSON file shipped in tagcast.assets (package data, so it works from the wheel too)."""
    return json.loads(resources.files("tagcast.assets").joinpath(filename).read_text(encoding="utf-8"))


def _preset(filename: str) -> LookupTable:
    return LookupTable.from_dict(_asset_json(filename))


def demo_lut() -> LookupTable:
    """The demo phantom's LUT: named organs; skin and fat faint, bone opaque, organs in between."""
    return _preset("demo_lut.json")


def figure17_lut() -> LookupTable:
    """The paper's Figure 17 texture-assignment table: IDs 1–5, RGB/255, alphas 0.2–0.7."""
    return _preset("figure17_lut.json")


#: TotalSegmentator task → its class-name table (package data), CT task first
TOTALSEG_TASKS = {"total": "totalseg_names.json", "total_mr": "totalseg_mr_names.json"}
_TASK_TITLES = {"total": "TotalSegmentator total", "total_mr": "TotalSegmentator total_mr (MR)"}


def totalseg_names(task: str = "total") -> dict[int, str]:
    """TotalSegmentator v2 class names, label value → name: the CT task ``"total"`` (1..117) or
    the MR task ``"total_mr"`` (1..50)."""
    if task not in TOTALSEG_TASKS:
        raise TagcastError(f"unknown TotalSegmentator task {task!r}; use one of "
                           f"{', '.join(TOTALSEG_TASKS)}")
    return {int(k): str(v) for k, v in _asset_json(TOTALSEG_TASKS[task])["names"].items()}


def totalseg_task_of(lut: LookupTable) -> str | None:
    """The TotalSegmentator task ("total", "total_mr") whose preset ``lut`` is, by its name;
    None for any other table."""
    return next((task for task, title in _TASK_TITLES.items() if lut.name == title), None)


def totalseg_lut_for(labels) -> LookupTable:
    """The ``totalseg`` preset for a LabelVolume: the CT or MR name table, whichever fits its
    values (see :func:`tagcast.model.totalseg_fit.choose_task`); ``lut.warnings`` says when
    neither fits."""
    from tagcast.model.totalseg_fit import choose_task

    task, warnings = choose_task(labels, {t: totalseg_names(t) for t in TOTALSEG_TASKS})
    lut = totalseg_lut(labels.values, task=task)
    lut.warnings = warnings
    return lut


# (name substring, RGBA): the first rule whose pattern occurs in the class name wins.  Bones
# ivory to grey and nearly opaque, arteries red, veins blue, lungs faint blue, muscles faint red,
# solid organs in their textbook colours at mid opacity.  Organs that touch (measured on the
# shared CT/MR label maps, plus the gut, vessel and bone neighbours of anatomy: the pairs in
# tests/model/test_lut_presets_pairs.py) differ by at least 40/255 in one channel, so the
# stomach, duodenum, small bowel, colon and pancreas no longer share one beige.
_TOTALSEG_RULES: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
    ("kidney_cyst", (0.95, 0.92, 0.55, 0.6)),
    ("kidney", (0.84, 0.50, 0.24, 0.55)),
    ("spleen", (0.60, 0.24, 0.55, 0.5)),
    ("gallbladder", (0.35, 0.66, 0.26, 0.55)),
    ("liver", (0.64, 0.30, 0.19, 0.45)),
    ("stomach", (0.93, 0.55, 0.65, 0.4)),        # rose
    ("pancreas", (0.95, 0.80, 0.42, 0.5)),       # yellow
    ("adrenal", (0.98, 0.86, 0.30, 0.6)),
    ("lung_upper_lobe", (0.86, 0.76, 1.00, 0.12)),
    ("lung_middle_lobe", (0.45, 0.92, 0.82, 0.12)),
    ("lung_lower_lobe", (0.30, 0.45, 0.95, 0.12)),
    ("lung_", (0.55, 0.74, 0.95, 0.12)),
    ("esophagus", (0.75, 0.45, 0.40, 0.5)),
    ("trachea", (0.40, 0.86, 0.90, 0.5)),
    ("thyroid", (0.76, 0.44, 0.62, 0.55)),
    ("small_bowel", (0.98, 0.78, 0.72, 0.35)),   # pale salmon
    ("duodenum", (0.98, 0.66, 0.18, 0.4)),       # orange
    ("colon", (0.58, 0.62, 0.30, 0.35)),         # olive
    ("urinary_bladder", (0.95, 0.90, 0.40, 0.45)),
    ("prostate", (0.80, 0.50, 0.66, 0.5)),
    ("costal_cartilage", (0.45, 0.75, 0.90, 0.6)),
    ("intervertebral_disc", (0.45, 0.75, 0.90, 0.6)),
    ("spinal_cord", (0.96, 0.86, 0.45, 0.7)),
    ("atrial_appendage", (0.95, 0.48, 0.58, 0.5)),
    ("heart", (0.66, 0.22, 0.36, 0.5)),
    ("pulmonary_vein", (0.62, 0.30, 0.75, 0.6)),
    ("portal_vein", (0.50, 0.38, 0.88, 0.6)),
    ("brachiocephalic_vein", (0.42, 0.62, 0.98, 0.6)),   # branches lighter than the venae cavae
    ("iliac_vena", (0.42, 0.62, 0.98, 0.6)),
    ("vena", (0.20, 0.32, 0.82, 0.6)),
    ("vein", (0.20, 0.32, 0.82, 0.6)),
    ("aorta", (0.86, 0.08, 0.10, 0.65)),
    ("artery", (1.00, 0.45, 0.40, 0.65)),        # branches brighter than the aorta
    ("brachiocephalic_trunk", (1.00, 0.45, 0.40, 0.65)),
    ("gluteus_maximus", (0.62, 0.22, 0.20, 0.2)),
    ("gluteus_medius", (0.84, 0.38, 0.30, 0.2)),
    ("gluteus_minimus", (0.92, 0.40, 0.56, 0.2)),
    ("autochthon", (0.72, 0.28, 0.24, 0.2)),
    ("iliopsoas", (0.70, 0.22, 0.40, 0.2)),
    ("brain", (0.95, 0.62, 0.66, 0.4)),
    ("skull", (0.80, 0.84, 0.88, 0.9)),
    ("vertebrae", (0.97, 0.92, 0.76, 0.9)),
    ("sacrum", (0.66, 0.66, 0.70, 0.9)),
    ("rib_", (0.96, 0.95, 0.93, 0.9)),
    ("sternum", (0.80, 0.70, 0.52, 0.9)),
    ("clavicula", (0.98, 0.90, 0.66, 0.9)),
    ("scapula", (0.70, 0.70, 0.66, 0.9)),
    ("humerus", (0.90, 0.88, 0.80, 0.9)),
    ("hip_", (0.80, 0.70, 0.52, 0.9)),
    ("femur", (0.92, 0.90, 0.80, 0.9)),
    ("", (0.94, 0.90, 0.78, 0.9)),  # any other class: bone
)
#: every other vertebra (down the chain C1 … S1) and every other rib take the second tone, so
#: neighbours in a column differ by at least 40/255; a right rib takes the tone its left partner
#: does not (instead of the paired structures' lighter shade, which would bring it near the
#: vertebrae's ivory)
_VERTEBRA_ALT = (0.80, 0.70, 0.50)
_RIB_ALT = (0.60, 0.60, 0.66)
_SPINE_ORDER = [f"vertebrae_{c}{i}" for c, n in (("C", 7), ("T", 12), ("L", 5))
                for i in range(1, n + 1)]
_SPINE_ORDER.append("vertebrae_S1")


def totalseg_colour(name: str, value: int = 0) -> tuple[float, float, float, float]:
    """Anatomical RGBA for a TotalSegmentator class name.

    Paired structures stay in their family's colour but are told apart at a glance: the left
    one's hue turns one way and gets darker, the right one's the other way and lighter
    (:func:`_side_colour`); neighbouring vertebrae and ribs alternate between two tones so
    that adjacent bones stay distinguishable (and a rib's left and right take opposite tones).
    ``value`` is unused (kept for callers).
    """
    for pattern, rgba in _TOTALSEG_RULES:
        if pattern in name:
            break
    r, g, b, a = rgba
    if name in _SPINE_ORDER and _SPINE_ORDER.index(name) % 2:
        r, g, b = _VERTEBRA_ALT
    side = _side(name)
    if name.startswith("rib_") and name.split("_")[-1].isdigit():
        if (int(name.split("_")[-1]) + (side == "right")) % 2 == 0:
            r, g, b = _RIB_ALT
        side = ""
    if side:
        r, g, b = _side_colour((r, g, b), side)
    return (min(r, 1.0), min(g, 1.0), min(b, 1.0), a)


def _side(name: str) -> str:
    """'left' / 'right' for a paired structure's class name (``kidney_left``, ``rib_left_3``,
    ``humerus_right``), else ''."""
    parts = name.split("_")
    return next((p for p in parts if p in ("left", "right")), "")


#: how far paired structures move apart: hue ± PAIR_HUE (fraction of the colour wheel, 0.03 is
#: 11°) and HLS lightness ± PAIR_LIGHTNESS
PAIR_HUE = 0.03
PAIR_LIGHTNESS = 0.09


def _side_colour(rgb, side: str) -> tuple[float, float, float]:
    import colorsys

    h, light, sat = colorsys.rgb_to_hls(*rgb)
    sign = 1.0 if side == "right" else -1.0
    h = (h + sign * PAIR_HUE) % 1.0
    light = min(max(light + sign * PAIR_LIGHTNESS, 0.08), 0.92)
    return colorsys.hls_to_rgb(h, light, sat)


def totalseg_lut(values=None, *, task: str = "total") -> LookupTable:
    """A LUT for TotalSegmentator labels with their names and anatomical colours.

    ``values``: the label values to include (e.g. ``LabelVolume.values``; 0 is skipped);
    ``None`` gives all classes of ``task`` ("total": 117 CT classes, "total_mr": 50 MR ones).
    Values outside the class map get "label N" and a default colour.

    >>> lut = totalseg_lut([0, 1, 5])
    >>> sorted(lut.entries), lut.entry(5).name
    ([1, 5], 'liver')
    """
    names = totalseg_names(task)
    if values is None:
        values = sorted(names)
    lut = LookupTable(name=_TASK_TITLES[task])
    for v in np.asarray(values).ravel().tolist():
        v = int(v)
        if v == 0:
            continue
        if v in names:
            lut.entries[v] = LutEntry(v, names[v], totalseg_colour(names[v], v))
        else:
            lut.entries[v] = LutEntry(v, f"label {v}", default_colour(v))
    return lut
