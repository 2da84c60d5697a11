"""Which TotalSegmentator name table fits a label volume: the CT task ("total") or the MR task
("total_mr").

The two tasks number their classes differently (CT 5 is the liver in both, but CT 21 is the
urinary bladder and MR 21 the spinal cord; CT 46 is the vertebra C5 and MR 46 the left autochthon
muscle), and nothing in a bare label array says which one produced it.  ``--lut totalseg`` asks
:func:`choose_task`, which decides from, in order:

1. the names the file carries (TotalSegmentator writes its label table into the NIfTI header; a
   ``.seg.nrrd`` or a mask folder names its segments): the table that agrees with more of them;
2. the label values: a value the MR table does not have (above 50) rules it out;
3. anatomy: with each table's names, the labels' layout must keep left structures on the
   patient's left of their right partners, keep clearly higher structures (lungs, liver) above
   clearly lower ones (kidneys, bladder, femurs), and never let structures that lie far apart
   touch; the table with fewer contradictions wins, CT on a tie (TotalSegmentator's default
   task).  Checked on the shared CT and MR label maps: each table fits its own map with no
   contradiction, and 20 / 29 with the other's names.

When the chosen table still contradicts the labels, :func:`choose_task` returns warnings that say
so, so a wrong table is never applied silently.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

#: compare two structures' heights only when their typical levels are at least this many
#: vertebral levels apart (closer neighbours overlap in height and a crop shifts centroids)
LEVEL_MARGIN = 2.0
#: structures this many levels apart cannot touch (the longest organs are left unplaced)
CONTACT_LEVELS = 7.0
#: voxels sampled for the centroids (every k-th voxel along each axis)
SAMPLE_VOXELS = 2_000_000

# Typical craniocaudal level of a structure's centre, in vertebral levels counted down from C1 = 1
# (T1 = 8, L1 = 20, S1 = 25).  Structures that span many levels (aorta, esophagus, trachea, colon,
# spinal cord, muscles along the spine, ribs) have no level: their centroid says little.
_LEVELS: tuple[tuple[str, float], ...] = (
    ("brain", -3), ("skull", -3), ("common_carotid", 5), ("thyroid", 6), ("subclavian", 7),
    ("clavicula", 8), ("brachiocephalic", 8), ("superior_vena_cava", 10),
    ("scapula", 11), ("humerus", 12), ("sternum", 12),
    ("lung_upper_lobe", 10), ("lung_middle_lobe", 14), ("lung_lower_lobe", 15), ("lung_", 13),
    ("atrial_appendage", 14), ("pulmonary_vein", 14), ("heart", 15),
    ("liver", 18), ("spleen", 19), ("stomach", 19), ("adrenal", 19),
    ("gallbladder", 20), ("pancreas", 20), ("kidney", 21), ("duodenum", 21),
    ("small_bowel", 23), ("iliac_", 24), ("hip_", 26), ("gluteus", 27),
    ("urinary_bladder", 28), ("prostate", 29), ("femur", 30),
)
_SPINE = {"C": 0, "T": 7, "L": 19, "S": 24}


def structure_level(name: str) -> float | None:
    """The typical vertebral level of a class's centre (C1 = 1 … S1 = 25), or None when the
    class spans too many levels to be placed (aorta, colon, spinal cord, ribs, back muscles)."""
    m = re.fullmatch(r"vertebrae_([CTLS])(\d+)", name)
    if m:
        return float(_SPINE[m.group(1)] + int(m.group(2)))
    if name == "sacrum":
        return 26.0
    return next((float(level) for pattern, level in _LEVELS if pattern in name), None)


@dataclass
class LabelLayout:
    """Where each label lies, from every k-th voxel (k = ``step``): centroid in RAS mm, whether
    it reaches the top / bottom slice of the volume (then its centroid is biased by the crop),
    and which labels touch (file value pairs, face neighbours on the sampled grid)."""

    centroids: dict[int, np.ndarray]
    at_top: set[int]
    at_bottom: set[int]
    contacts: set[tuple[int, int]]


def label_layout(labels) -> LabelLayout:
    """The :class:`LabelLayout` of a 3D LabelVolume (empty for 2D labels)."""
    ids = np.asarray(labels.ids)
    if ids.ndim != 3:
        return LabelLayout({}, set(), set(), set())
    step = max(1, int(round((ids.size / SAMPLE_VOXELS) ** (1 / 3))))
    sub = np.ascontiguousarray(ids[::step, ::step, ::step]).astype(np.int64)
    values = np.asarray(labels.values, np.int64)
    n = int(labels.n_ids)
    flat = sub.ravel()
    counts = np.bincount(flat, minlength=n)[:n]
    centre = np.zeros((n, 3))
    for axis in range(3):
        shape = [1, 1, 1]
        shape[axis] = sub.shape[axis]
        coord = (np.arange(sub.shape[axis]) * step).reshape(shape)
        sums = np.bincount(flat, weights=np.broadcast_to(coord, sub.shape).ravel(), minlength=n)[:n]
        centre[:, axis] = sums / np.maximum(counts, 1)
    affine = np.asarray(labels.affine, float)
    world = centre @ affine[:3, :3].T + affine[:3, 3]
    first, last = np.unique(sub[:, :, 0]), np.unique(sub[:, :, -1])
    top, bottom = (last, first) if affine[2, 2] >= 0 else (first, last)
    contacts = set()
    for axis in range(3):
        a = np.moveaxis(sub, axis, 0)
        p, q = a[:-1].ravel(), a[1:].ravel()
        touch = (p != q) & (p > 0) & (q > 0)
        lo, hi = np.minimum(p[touch], q[touch]), np.maximum(p[touch], q[touch])
        for code in np.unique(lo * n + hi).tolist():
            contacts.add((int(values[code // n]), int(values[code % n])))
    return LabelLayout(
        centroids={int(values[c]): world[c] for c in range(1, n) if counts[c] > 0},
        at_top={int(values[c]) for c in top.tolist() if c > 0},
        at_bottom={int(values[c]) for c in bottom.tolist() if c > 0},
        contacts=contacts)


def contradictions(layout: LabelLayout, names: dict[int, str]) -> list[str]:
    """What the labels' layout contradicts when their values carry ``names``:

    - a "_left" class to the patient's right of its "_right" partner;
    - a structure that lies clearly above another (by :func:`structure_level`, at least
      ``LEVEL_MARGIN`` levels) found below it — unless the crop cuts the upper one at the top or
      the lower one at the bottom, which moves its centroid the wrong way;
    - two structures that touch although they lie ``CONTACT_LEVELS`` or more levels apart.
    Values without a name are skipped."""
    named = {names[v]: c for v, c in layout.centroids.items() if v in names}
    found = []
    for name, c in named.items():
        if "left" in name.split("_"):
            partner = "_".join("right" if p == "left" else p for p in name.split("_"))
            # RAS: x grows toward the patient's right
            if partner in named and named[partner][0] < c[0]:
                found.append(f"{name} lies right of {partner}")
    value_of = {names[v]: v for v in layout.centroids if v in names}
    placed = [(n, lv, named[n][2]) for n in named if (lv := structure_level(n)) is not None]
    for upper, up_level, up_z in placed:
        if value_of[upper] in layout.at_top:
            continue
        for lower, low_level, low_z in placed:
            if value_of[lower] in layout.at_bottom:
                continue
            if low_level - up_level >= LEVEL_MARGIN and up_z < low_z:
                found.append(f"{upper} lies below {lower}")
    for a, b in sorted(layout.contacts):
        if a in names and b in names:
            la, lb = structure_level(names[a]), structure_level(names[b])
            if la is not None and lb is not None and abs(la - lb) >= CONTACT_LEVELS:
                found.append(f"{names[a]} touches {names[b]}")
    return found


def carried_names(labels) -> dict[int, str]:
    """The names the label file itself gave its values: a NIfTI label table
    (``metadata["label_names"]``) or the segment names of a .seg.nrrd / mask folder
    (``metadata["lut"]``)."""
    carried = labels.metadata.get("label_names") or {}   # read by tagcast.io.load_labels
    names = {int(v): str(n) for v, n in carried.items()}
    own = labels.metadata.get("lut")
    for v, entry in (getattr(own, "entries", None) or {}).items():
        if entry.name and not entry.name.startswith("label "):
            names.setdefault(int(v), entry.name)
    return names


def choose_task(labels, tables: dict[str, dict[int, str]]) -> tuple[str, list[str]]:
    """The TotalSegmentator task whose names fit ``labels`` (a LabelVolume), from ``tables``
    (task → value → name, CT task first), and warnings when the chosen names still do not fit.
    See the module docstring for the order of evidence."""
    present = [int(v) for v in np.asarray(labels.values)[1:]]
    tasks = list(tables)
    own = {v: n for v, n in carried_names(labels).items() if v in present}
    if own:
        agree = {t: sum(tables[t].get(v) == n for v, n in own.items()) for t in tasks}
        best = max(tasks, key=lambda t: agree[t])          # first (CT) on a tie
        if agree[best]:
            wrong = [f"label {v} is {n!r} in the file but {tables[best].get(v, 'no class')!r} "
                     f"in the table" for v, n in own.items() if tables[best].get(v) != n]
            return best, _warn(best, wrong)
    layout = label_layout(labels)
    problems = {}
    for t in tasks:
        outside = [f"label {v} is not one of its classes" for v in present if v not in tables[t]]
        problems[t] = outside + contradictions(layout, tables[t])
    best = min(tasks, key=lambda t: len(problems[t]))     # first (CT) on a tie
    return best, _warn(best, problems[best])


def _warn(task: str, problems: list[str]) -> list[str]:
    if not problems:
        return []
    more = f"; and {len(problems) - 3} more" if len(problems) > 3 else ""
    shown = "; ".join(problems[:3]) + more
    return [f"the labels do not fit TotalSegmentator's {task!r} names ({shown}); check that they "
            "come from TotalSegmentator, or give a LUT file with --lut"]
