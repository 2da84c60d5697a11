"""A deterministic procedural CT-like torso phantom in Hounsfield units, with ground-truth labels.

The phantom is built from implicit shapes evaluated on millimetre coordinate grids (RAS+, the
centre of the field of view at the origin): an elliptic torso with rounded shoulders and a neck,
a skin rim, a subcutaneous fat layer and a muscle wall laid out by an approximate distance to the
body surface; a rib cage of curved tubes that follow that wall, a sternum, a spine of vertebral
bodies, discs, arches and a canal; two lungs under the rib cage resting on diaphragm domes, with
branching vessels; trachea and main bronchi, esophagus; heart (myocardium shell + blood pool +
septum), aorta and inferior vena cava; liver with gallbladder, spleen, stomach, pancreas and two
kidneys below the diaphragm.

Each tissue is painted into an internal *class* array inside its own bounding box (so a small organ
costs little); later paints override earlier ones.  The class array gives the labels (the ground
truth, before any blur or noise) and a piecewise-constant HU image, which then gets partial-volume
blur (Gaussian, sigma 0.7 voxel) and Gaussian noise.  The field of view is fixed in millimetres,
so ``size`` only changes the voxel spacing; the voxel count is ``size**3``.

Orientation (see :mod:`tagcast.model.volume`): array axes are x, y, z; increasing x is the patient's Right,
y Anterior, z Superior.  So the heart apex, the aorta's descending part, the stomach and the spleen
lie at negative x (patient's left), the liver at positive x, the spine at negative y.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

#: Bump whenever the generator's output changes (cached phantoms are keyed by it and by a digest
#: of this file, see assets.demo.cache_key).
GENERATOR_VERSION = "torso-3"

#: Field of view in mm along x, y, z (the spacing is FOV / size).
FOV_MM = (350.0, 350.0, 420.0)

#: Ground-truth label values and their names (0 is unlabelled: air and visceral/mediastinal fat).
LABEL_NAMES: dict[int, str] = {
    1: "skin",
    2: "subcutaneous fat",
    3: "muscle",
    4: "ribs",
    5: "sternum",
    6: "spine",
    7: "spinal canal",
    8: "left lung",
    9: "right lung",
    10: "airway",
    11: "myocardium",
    12: "heart blood pool",
    13: "aorta",
    14: "liver",
    15: "spleen",
    16: "stomach",
    17: "left kidney",
    18: "right kidney",
    19: "costal cartilage",
    20: "inferior vena cava",
    21: "esophagus",
    22: "gallbladder",
    23: "pancreas",
}

# Internal tissue classes: name -> (HU, label value).  Several classes may share a label (a bone's
# cortex and marrow, a lung's parenchyma and vessels) so the HU image has texture the labels lack.
_CLASSES = [
    ("air", -1000.0, 0),
    ("visceral_fat", -90.0, 0),
    ("skin", 30.0, 1),
    ("fat", -105.0, 2),
    ("muscle", 50.0, 3),
    ("rib_cortex", 900.0, 4),
    ("rib_marrow", 300.0, 4),
    ("cartilage", 120.0, 19),
    ("sternum_cortex", 850.0, 5),
    ("sternum_marrow", 300.0, 5),
    ("spine_cortex", 950.0, 6),
    ("spine_marrow", 320.0, 6),
    ("disc", 90.0, 0),
    ("canal", 20.0, 7),
    ("lung_left", -850.0, 8),
    ("lung_right", -850.0, 9),
    ("vessel_left", 40.0, 8),
    ("vessel_right", 40.0, 9),
    ("airway_lumen", -1000.0, 10),
    ("airway_wall", 60.0, 10),
    ("myocardium", 65.0, 11),
    ("blood", 40.0, 12),
    ("aorta", 42.0, 13),
    ("liver", 60.0, 14),
    ("spleen", 48.0, 15),
    ("stomach_wall", 45.0, 16),
    ("stomach_fluid", 12.0, 16),
    ("stomach_air", -1000.0, 16),
    ("kidney_left", 33.0, 17),
    ("kidney_right", 33.0, 18),
    ("ivc", 38.0, 20),
    ("esophagus", 45.0, 21),
    ("gallbladder", 8.0, 22),
    ("pancreas", 42.0, 23),
]
C = {name: i for i, (name, _, _) in enumerate(_CLASSES)}
_CLASS_HU = np.array([hu for _, hu, _ in _CLASSES], np.float32)
_CLASS_LABEL = np.array([lab for _, _, lab in _CLASSES], np.uint8)

_SKIN_MM = 2.5
_FAT_MM = 12.0
_WALL_MM = 22.0          # skin + fat + outer muscle: where the body cavity starts
_RIB_PITCH_MM = 20.0
_RIB_TOP_MM = 132.0      # posterior end of the first rib
_N_RIBS = 12
_RIB_REACH = (2.72, 2.35, 1.75)  # angle from posterior where true (1-7), false (8-10), floating ribs end


def make_torso_phantom(size: int = 192, *, seed: int = 0):
    """Generate the torso phantom.

    Parameters
    ----------
    size : int
        Voxels along each axis (the field of view is fixed, so this sets the spacing).
    seed : int
        Seeds the noise and the lung-vessel trees; the same seed gives identical arrays.

    Returns
    -------
    hu : ndarray of float32, shape (size, size, size)
        CT-like intensities in Hounsfield units, RAS+ x, y, z axis order.
    labels : ndarray of uint8, same shape
        Ground-truth label values (before blur and noise); see ``label_names``.
    spacing : tuple of float
        mm per voxel along x, y, z.
    label_names : dict of int to str
        Name of every label value that occurs (0, unlabelled, excluded).

    Examples
    --------
    >>> hu, labels, spacing, names = make_torso_phantom(48)
    >>> hu.shape, labels.dtype.name, names[14]
    ((48, 48, 48), 'uint8', 'liver')
    """
    size = int(size)
    if size < 16:
        raise ValueError(f"phantom size must be at least 16 voxels, got {size}")
    rng = np.random.default_rng(seed)
    cv = _Canvas(size)
    _paint_body(cv)
    _paint_thorax(cv, rng)
    _paint_abdomen(cv)
    _paint_skeleton(cv)
    labels = _CLASS_LABEL[cv.cls]
    hu = _CLASS_HU[cv.cls]
    hu = ndi.gaussian_filter(hu, 0.7, truncate=3.0)
    noise = rng.standard_normal(hu.shape, dtype=np.float32)
    noise *= np.float32(20.0)
    hu += noise
    present = set(np.unique(labels).tolist()) - {0}
    names = {v: n for v, n in LABEL_NAMES.items() if v in present}
    return hu, labels, cv.spacing, names


# ---------------------------------------------------------------------------------------------
# canvas: coordinates and bounded painting
# ---------------------------------------------------------------------------------------------
class _Canvas:
    """The class array plus mm coordinates of every voxel centre (origin at the FOV centre)."""

    def __init__(self, size: int):
        self.size = size
        self.spacing = tuple(float(f / size) for f in FOV_MM)
        self.axes = [((np.arange(size) - (size - 1) / 2.0) * s).astype(np.float32) for s in self.spacing]
        self.cls = np.zeros((size,) * 3, np.uint8)
        self.depth = None  # approximate depth below the body surface in mm (set by _paint_body)

    def box(self, lo, hi):
        """Slices covering the mm box [lo, hi] and the open coordinate grids (x, y, z) inside it."""
        sl, grids = [], []
        for a, (l, h) in enumerate(zip(lo, hi)):
            ax = self.axes[a]
            i0 = int(np.searchsorted(ax, l, "left"))
            i1 = int(np.searchsorted(ax, h, "right"))
            sl.append(slice(i0, max(i0, i1)))
            shape = [1, 1, 1]
            shape[a] = -1
            grids.append(ax[i0:max(i0, i1)].reshape(shape))
        return tuple(sl), grids

    def paint(self, cls: int, mask, sl, *, only=None, keep=None):
        """Set ``cls`` where ``mask`` holds inside the box ``sl``.

        ``only``: classes that may be overwritten (others stay); ``keep``: classes never overwritten.
        """
        view = self.cls[sl]
        mask = np.broadcast_to(mask, view.shape)
        if only is not None:
            mask = mask & np.isin(view, only)
        if keep is not None:
            mask = mask & ~np.isin(view, keep)
        view[mask] = cls


def _rotation(axis_from: np.ndarray) -> np.ndarray:
    """Orthonormal matrix whose first column is ``axis_from`` (normalised)."""
    a = np.asarray(axis_from, float)
    a = a / np.linalg.norm(a)
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    b = np.cross(a, helper)
    b /= np.linalg.norm(b)
    c = np.cross(a, b)
    return np.stack([a, b, c], axis=1)


def _ellipsoid(cv: _Canvas, centre, semi, rot=None, margin=0.0):
    """(slices, normalised radius² array) for an ellipsoid; inside where the value ≤ 1."""
    centre = np.asarray(centre, float)
    semi = np.asarray(semi, float)
    r = semi.max() if rot is not None else semi
    lo, hi = centre - r - margin, centre + r + margin
    sl, (x, y, z) = cv.box(lo, hi)
    return sl, (x, y, z), _ellipsoid_q((x, y, z), centre, semi, rot)


def _ellipsoid_q(grids, centre, semi, rot=None):
    """Normalised radius² of an ellipsoid evaluated on given coordinate grids."""
    x, y, z = grids
    semi = np.asarray(semi, float)
    dx, dy, dz = x - centre[0], y - centre[1], z - centre[2]
    if rot is None:
        q = (dx / semi[0]) ** 2 + (dy / semi[1]) ** 2 + (dz / semi[2]) ** 2
    else:
        q = 0.0
        for k in range(3):  # local coordinate k = column k of rot · (p - c)
            u = dx * rot[0, k] + dy * rot[1, k] + dz * rot[2, k]
            q = q + (u / semi[k]) ** 2
    return q


def _capsule(cv: _Canvas, p0, p1, r0, r1=None):
    """(slices, grids, signed distance ≤ 0 inside) of a tapered capsule from p0 to p1."""
    r1 = r0 if r1 is None else r1
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    rmax = max(r0, r1)
    sl, (x, y, z) = cv.box(np.minimum(p0, p1) - rmax - 1, np.maximum(p0, p1) + rmax + 1)
    d = p1 - p0
    L2 = float(d @ d) or 1e-9
    t = ((x - p0[0]) * d[0] + (y - p0[1]) * d[1] + (z - p0[2]) * d[2]) / L2
    t = np.clip(t, 0.0, 1.0)
    dist = np.sqrt((x - p0[0] - t * d[0]) ** 2 + (y - p0[1] - t * d[1]) ** 2 + (z - p0[2] - t * d[2]) ** 2)
    return sl, (x, y, z), dist - (r0 + (r1 - r0) * t)


def _tube(cv: _Canvas, points, radii, cls, *, only=None, keep=None, wall=None, wall_cls=None):
    """Paint a polyline of tapered capsules; optional wall of thickness ``wall`` in ``wall_cls``."""
    for (p0, p1), (r0, r1) in zip(zip(points[:-1], points[1:]), zip(radii[:-1], radii[1:])):
        if wall:
            sl, _, sd = _capsule(cv, p0, p1, r0 + wall, r1 + wall)
            cv.paint(wall_cls, sd <= 0, sl, only=only, keep=keep)
        sl, _, sd = _capsule(cv, p0, p1, r0, r1)
        cv.paint(cls, sd <= 0, sl, only=only, keep=keep)


# ---------------------------------------------------------------------------------------------
# body outline, skin, fat, muscle wall
# ---------------------------------------------------------------------------------------------
_TORSO_AX, _TORSO_AY, _TORSO_CY = 160.0, 112.0, 0.0
_SHOULDER_Z, _SHOULDER_C = 112.0, 60.0   # the torso's top is an elliptic cap above this height
_NECK_R, _NECK_CY = 55.0, -12.0


def _body_depth(x, y, z):
    """Approximate distance (mm) below the body surface; negative outside.

    Uses the first-order distance ``(1 - s) / |grad s|`` of the normalised elliptic radius ``s``
    (exact for a circle, close for an ellipse near its boundary), united with a neck cylinder.
    """
    zc = np.maximum(z - _SHOULDER_Z, 0.0)
    gx = x / _TORSO_AX ** 2
    gy = (y - _TORSO_CY) / _TORSO_AY ** 2
    gz = zc / _SHOULDER_C ** 2
    s2 = x * gx + (y - _TORSO_CY) * gy + zc * gz
    s = np.sqrt(s2)
    grad = np.sqrt(gx * gx + gy * gy + gz * gz) / np.maximum(s, 1e-6)
    torso = (1.0 - s) / np.maximum(grad, 1e-6)
    neck = _NECK_R - np.sqrt(x * x + (y - _NECK_CY) ** 2)
    neck = np.where(z > 60.0, neck, -1e3)
    return np.maximum(torso, neck).astype(np.float32)


def _paint_body(cv: _Canvas):
    lo = (-_TORSO_AX - 2, -_TORSO_AY - 2 + _TORSO_CY, -1e3)
    hi = (_TORSO_AX + 2, _TORSO_AY + 2 + _TORSO_CY, 1e3)
    sl, (x, y, z) = cv.box(lo, hi)
    d = _body_depth(x, y, z)
    cv.depth = np.full(cv.cls.shape, -1e3, np.float32)
    cv.depth[sl] = d
    # fat is thicker over the abdomen and the flanks than over the chest
    fat = _FAT_MM + 6.0 * np.clip(-z / 150.0, 0.0, 1.0) * (0.6 + 0.4 * np.abs(x) / _TORSO_AX)
    view = cv.cls[sl]
    view[d > 0] = C["skin"]
    view[d > _SKIN_MM] = C["fat"]
    view[d > _SKIN_MM + fat] = C["muscle"]
    view[d > _WALL_MM + fat - _FAT_MM] = C["visceral_fat"]
    # paraspinal muscles along the back, psoas muscles in the abdomen
    for side in (-1.0, 1.0):
        sl2, _, q = _ellipsoid(cv, (side * 35.0, -80.0, 0.0), (28.0, 22.0, 400.0))
        cv.paint(C["muscle"], (q <= 1.0) & (cv.depth[sl2] > _SKIN_MM + 8.0), sl2)
        top, bottom = -75.0, -215.0
        _tube(cv, [(side * 34.0, -26.0, top), (side * 46.0, -22.0, bottom)], [9.0, 24.0], C["muscle"])


# ---------------------------------------------------------------------------------------------
# thorax: rib geometry helpers, lungs, vessels, airway, heart, aorta
# ---------------------------------------------------------------------------------------------
def _rib_depth(alpha):
    """Depth (mm below the skin) of the rib centre line at angle alpha from posterior (radians)."""
    return 27.0 + 20.0 * np.exp(-(alpha / 0.75) ** 2)


def _polar(x, y):
    """Angle from the posterior direction (0 back, pi front) for each side."""
    return np.arctan2(np.abs(x), -y)


def _dome(x, y, side):
    """Height of the diaphragm dome (mm) under the right (side=+1) or left (-1) lung."""
    top = 0.0 if side > 0 else -12.0
    return top - ((x - side * 62.0) ** 2 + (y + 5.0) ** 2) / 200.0


def _paint_thorax(cv: _Canvas, rng: np.random.Generator):
    # lungs: ellipsoids inside the rib cage, above the domes
    for side, name in ((1.0, "right"), (-1.0, "left")):
        sl, (x, y, z), q = _ellipsoid(cv, (side * 72.0, -8.0, -35.0), (68.0, 95.0, 160.0))
        d = cv.depth[sl]
        cavity = d > _rib_depth(_polar(x, y)) + 8.0
        mask = (q <= 1.0) & cavity & (z > _dome(x, y, side) + 3.0) & (side * x > 6.0)
        cv.paint(C[f"lung_{name}"], mask, sl, only=[C["visceral_fat"], C["muscle"]])
        _paint_vessel_tree(cv, rng, side, C[f"vessel_{name}"], C[f"lung_{name}"])

    # heart: a tilted ellipsoid, long axis from base (right, posterior, up) to apex (left, front, down)
    base, apex = np.array([12.0, 18.0, 48.0]), np.array([-68.0, 72.0, -12.0])
    axis = apex - base
    rot = _rotation(axis)
    centre = base + 0.5 * axis
    semi_out = np.array([0.5 * np.linalg.norm(axis), 48.0, 44.0])
    sl, (x, y, z), q = _ellipsoid(cv, centre, semi_out, rot)
    above = z > np.maximum(_dome(x, y, 1.0), _dome(x, y, -1.0)) + 2.0
    cv.paint(C["myocardium"], (q <= 1.0) & above, sl)
    q_in = _ellipsoid_q((x, y, z), centre, semi_out - 10.0, rot)
    # interventricular septum: a slab through the long axis
    n = rot[:, 2]
    slab = np.abs((x - centre[0]) * n[0] + (y - centre[1]) * n[1] + (z - centre[2]) * n[2]) < 4.0
    cv.paint(C["blood"], (q_in <= 1.0) & above & ~slab, sl)

    # aorta: ascending, arch, descending thoracic and abdominal parts
    pts = [(6, 28, 30), (6, 30, 72), (2, 22, 94), (-10, 6, 102), (-22, -8, 96), (-30, -18, 80),
           (-31, -20, 40), (-26, -12, -60), (-14, 2, -150), (-8, 4, -230)]
    radii = [15, 15, 14, 13, 12.5, 12, 12, 11, 10, 9.5]
    _tube(cv, pts, radii, C["aorta"], keep=[C["blood"]])

    # airway: trachea from the neck to the carina, then the two main bronchi (the left one longer)
    trachea = [(0.0, 12.0, 240.0), (0.0, 10.0, 120.0), (0.0, 8.0, 62.0)]
    _tube(cv, trachea, [9.0, 9.0, 8.5], C["airway_lumen"], wall=2.0, wall_cls=C["airway_wall"])
    # esophagus: behind the trachea, a little left, down through the diaphragm into the stomach
    pts = [(-4.0, -10.0, 240.0), (-6.0, -12.0, 100.0), (-8.0, -14.0, 30.0), (-16.0, -8.0, -12.0),
           (-34.0, 10.0, -28.0)]
    _tube(cv, pts, [7.5, 7.5, 8.0, 8.0, 8.0], C["esophagus"],
          only=[C["visceral_fat"], C["lung_left"], C["lung_right"], C["vessel_left"], C["vessel_right"],
                C["muscle"]])
    for p_end, r in (((34.0, 4.0, 36.0), 6.5), ((-44.0, 2.0, 30.0), 6.0)):
        _tube(cv, [(0.0, 8.0, 62.0), p_end], [7.5, r], C["airway_lumen"], wall=1.8,
              wall_cls=C["airway_wall"], keep=[C["airway_lumen"]])


def _paint_vessel_tree(cv, rng, side, vessel_cls, lung_cls):
    """Branching pulmonary vessels from the hilum, drawn only inside the lung."""
    hilum = np.array([side * 38.0, 2.0, 38.0])
    stems = [(side * 0.6, 0.2, 0.8), (side * 0.9, 0.2, 0.0), (side * 0.5, 0.1, -0.8),
             (side * 0.4, -0.8, -0.3), (side * 0.5, 0.8, -0.2)]
    segs = []

    def grow(p, direction, length, radius, depth):
        direction = direction / np.linalg.norm(direction)
        q = p + direction * length
        segs.append((p, q, radius, radius * 0.8))
        if depth == 0:
            return
        for _ in range(2):
            jitter = rng.normal(0.0, 0.45, 3)
            grow(q, direction + jitter, length * 0.72, radius * 0.68, depth - 1)

    for s in stems:
        grow(hilum, np.array(s, float), 34.0, 5.5, 3)
    for p0, p1, r0, r1 in segs:
        sl, _, sd = _capsule(cv, p0, p1, max(r0, 0.9), max(r1, 0.8))
        cv.paint(vessel_cls, sd <= 0, sl, only=[lung_cls])


# ---------------------------------------------------------------------------------------------
# abdomen: liver, spleen, stomach, kidneys
# ---------------------------------------------------------------------------------------------
def _in_cavity(cv: _Canvas, sl, x, y):
    """Inside the ribs (or, below them, inside the abdominal wall at the same depth)."""
    return cv.depth[sl] > _rib_depth(_polar(x, y)) + 6.5


def _paint_abdomen(cv: _Canvas):
    only = [C["visceral_fat"]]

    # stomach under the left dome, anterior; an air cap at its anterior (up, patient supine) side
    sl, (x, y, z), q = _ellipsoid(cv, (-52.0, 30.0, -52.0), (42.0, 34.0, 46.0))
    ok = _in_cavity(cv, sl, x, y) & (z < _dome(x, y, -1.0) - 4.0)
    cv.paint(C["stomach_wall"], (q <= 1.0) & ok, sl, only=only)
    q_in = _ellipsoid_q((x, y, z), (-52.0, 30.0, -52.0), (37.0, 29.0, 41.0))
    inside = (q_in <= 1.0) & ok
    cv.paint(C["stomach_fluid"], inside, sl)
    cv.paint(C["stomach_air"], inside & (y > 44.0), sl)

    # liver: a big right lobe under the right dome plus a left lobe reaching over the stomach
    only = [C["visceral_fat"], C["stomach_wall"], C["stomach_fluid"], C["stomach_air"]]
    for centre, semi in (((62.0, 8.0, -48.0), (92.0, 92.0, 72.0)), ((-12.0, 48.0, -30.0), (52.0, 40.0, 26.0))):
        sl, (x, y, z), q = _ellipsoid(cv, centre, semi)
        dome = np.minimum(_dome(x, y, 1.0), np.maximum(_dome(x, y, -1.0), _dome(x, y, 1.0) - 10.0))
        cv.paint(C["liver"], (q <= 1.0) & _in_cavity(cv, sl, x, y) & (z < dome - 4.0), sl, only=only)

    # spleen: posterior-lateral on the left, tilted along the ribs
    rot = _rotation((0.45, 1.0, 0.35))
    sl, (x, y, z), q = _ellipsoid(cv, (-96.0, -42.0, -45.0), (50.0, 28.0, 20.0), rot)
    cv.paint(C["spleen"], (q <= 1.0) & _in_cavity(cv, sl, x, y) & (z < _dome(x, y, -1.0) - 4.0), sl,
             only=[C["visceral_fat"]])

    # kidneys: tilted beans (upper poles medial), a medial notch at the hilum; the right one lower
    for side, zc, name in ((1.0, -118.0, "right"), (-1.0, -104.0, "left")):
        centre = np.array([side * 76.0, -42.0, zc])
        rot = _rotation((-side * 0.22, -0.12, 1.0))
        sl, (x, y, z), q = _ellipsoid(cv, centre, (54.0, 28.0, 21.0), rot)
        notch = (x - (centre[0] - side * 30.0)) ** 2 + (y - centre[1] - 6.0) ** 2 + (z - zc) ** 2 < 17.0 ** 2
        cv.paint(C[f"kidney_{name}"], (q <= 1.0) & ~notch, sl, only=[C["visceral_fat"], C["liver"], C["spleen"]])

    # gallbladder: a fluid-filled pear in the liver's fossa, fundus pointing down and forward
    rot = _rotation((0.25, 0.45, -1.0))
    sl, (x, y, z), q = _ellipsoid(cv, (46.0, 48.0, -92.0), (34.0, 15.0, 15.0), rot)
    cv.paint(C["gallbladder"], q <= 1.0, sl, only=[C["liver"], C["visceral_fat"]])

    # pancreas: head by the duodenum on the right, body in front of the aorta, tail at the spleen
    pts = [(34.0, 20.0, -108.0), (2.0, 20.0, -96.0), (-38.0, 10.0, -86.0), (-78.0, -14.0, -72.0)]
    _tube(cv, pts, [15.0, 11.0, 10.0, 8.0], C["pancreas"], only=[C["visceral_fat"]])

    # inferior vena cava: right of the aorta, through the back of the liver into the right atrium
    pts = [(24.0, -6.0, -230.0), (25.0, -4.0, -120.0), (22.0, 2.0, -40.0), (16.0, 10.0, 8.0)]
    _tube(cv, pts, [11.0, 12.0, 12.0, 12.0], C["ivc"], only=[C["visceral_fat"], C["liver"], C["muscle"]])


# ---------------------------------------------------------------------------------------------
# skeleton: spine, ribs, sternum (painted last: bone overrides soft tissue)
# ---------------------------------------------------------------------------------------------
_SPINE_Z = np.array([-230.0, -100.0, 0.0, 100.0, 160.0, 230.0])
_SPINE_Y = np.array([-28.0, -30.0, -40.0, -42.0, -30.0, -22.0])     # body centre (lordosis/kyphosis)
_SPINE_SX = np.array([26.0, 24.0, 20.0, 17.0, 13.0, 12.0])           # body semi-axis x
_SPINE_SY = np.array([19.0, 18.0, 16.0, 14.0, 10.0, 9.5])            # body semi-axis y
_VERT_PITCH, _DISC_MM = 27.0, 7.0


def _paint_skeleton(cv: _Canvas):
    _paint_spine(cv)
    _paint_ribs(cv)
    _paint_sternum(cv)


def _paint_spine(cv: _Canvas):
    sl, (x, y, z) = cv.box((-70.0, -125.0, -1e3), (70.0, 0.0, 1e3))
    zf = z.ravel()
    yc = np.interp(zf, _SPINE_Z, _SPINE_Y).astype(np.float32).reshape(z.shape)
    sx = np.interp(zf, _SPINE_Z, _SPINE_SX).astype(np.float32).reshape(z.shape)
    sy = np.interp(zf, _SPINE_Z, _SPINE_SY).astype(np.float32).reshape(z.shape)
    phase = np.mod(z + 11.0, _VERT_PITCH)
    disc = phase < _DISC_MM
    endplate = (phase < _DISC_MM + 1.5) | (phase > _VERT_PITCH - 1.5)
    s = np.sqrt((x / sx) ** 2 + ((y - yc) / sy) ** 2)
    body = s <= 1.0
    cortex_rim = s > 1.0 - 2.5 / sx
    cv.paint(C["disc"], body & disc, sl)
    cv.paint(C["spine_cortex"], body & ~disc & (cortex_rim | endplate), sl)
    cv.paint(C["spine_marrow"], body & ~disc & ~cortex_rim & ~endplate, sl)
    # canal, and the posterior arch around it (pedicles, laminae, spinous and transverse processes)
    cy = yc - sy - 9.0
    rc = np.sqrt(x * x + (y - cy) ** 2)
    bone_band = (phase > _DISC_MM + 2.0) & (phase < _VERT_PITCH - 3.0)
    arch = (rc > 8.0) & (rc < 14.0) & (y < cy + 8.0)
    spinous_len = np.where(z > 150.0, 16.0, 30.0)
    spinous = (np.abs(x) < 4.0) & (y < cy - 10.0) & (y > cy - spinous_len + 0.3 * (phase - _DISC_MM))
    # transverse processes point laterally and a little backwards
    transverse = ((np.abs(x) > 10.0) & (np.abs(x) < 32.0 - 10.0 * (z > 150.0))
                  & (np.abs(y - cy + 0.3 * (np.abs(x) - 10.0)) < 4.0))
    cv.paint(C["spine_cortex"], bone_band & (arch | spinous | transverse), sl)
    cv.paint(C["canal"], rc <= 8.0, sl)


def _paint_ribs(cv: _Canvas):
    """All ribs at once: rib i is a tube around the curve z = z_i - drop_i * f(alpha) at the rib depth.

    Only voxels in the thin shell around the rib depth are evaluated (as 1D arrays).  For each the
    nearest rib under the mean drop is found, then it and its two neighbours are tested with their
    own drop (upper ribs descend little from back to front, lower ribs much more).
    """
    z_lo = _RIB_TOP_MM - _RIB_PITCH_MM * (_N_RIBS - 1) - float(_rib_drop(_N_RIBS)) - 8.0
    sl, (x, y, z) = cv.box((-_TORSO_AX, -_TORSO_AY, z_lo), (_TORSO_AX, _TORSO_AY, _RIB_TOP_MM + 15.0))
    alpha2d = _polar(x, y)                                   # (nx, ny, 1)
    radial = cv.depth[sl] - _rib_depth(alpha2d)
    shell = np.nonzero(np.abs(radial) < 7.0)
    radial = radial[shell]
    alpha = alpha2d[shell[0], shell[1], 0]
    zz = z[0, 0, shell[2]]
    frac = np.clip((alpha - 0.3) / (np.pi - 0.3), 0.0, 1.0)
    guess = np.rint((_RIB_TOP_MM - zz - _rib_drop(5.5) * frac) / _RIB_PITCH_MM)
    view = cv.cls[sl]
    for offset in (-1, 0, 1):
        idx = guess + offset
        dz = zz + _rib_drop(idx) * frac - (_RIB_TOP_MM - _RIB_PITCH_MM * idx)
        radius = np.where(idx < 2, 4.0, 5.0)
        r2 = radial * radial + (0.9 * dz) ** 2
        # how far round each rib reaches: true ribs nearly to the sternum, false ones less, floating short
        reach = np.select([idx <= 6, idx <= 9], _RIB_REACH[:2], _RIB_REACH[2])
        valid = (idx >= 0) & (idx < _N_RIBS) & (alpha > 0.32) & (alpha < reach)
        for cls, rr in ((C["rib_cortex"], radius), (C["rib_marrow"], radius - 2.0)):
            hit = valid & (r2 <= rr * rr)
            view[shell[0][hit], shell[1][hit], shell[2][hit]] = cls
    # rib necks: short tubes from the posterior end of each rib to its vertebra's transverse process
    for i in range(_N_RIBS):
        zi = _RIB_TOP_MM - _RIB_PITCH_MM * i
        for side in (-1.0, 1.0):
            a = 0.34
            r = 4.0 if i < 2 else 5.0
            # point on the rib centre line at alpha = a: walk inwards from the skin along the ray
            p_end = _point_at_depth(side, a, zi, float(_rib_depth(a)))
            yc = float(np.interp(zi, _SPINE_Z, _SPINE_Y))
            p_vert = (side * 16.0, yc - 14.0, zi)
            sl2, _, sd = _capsule(cv, p_end, p_vert, r, r - 0.5)
            cv.paint(C["rib_cortex"], sd <= 0, sl2, keep=[C["spine_cortex"], C["spine_marrow"], C["canal"]])


def _rib_drop(idx):
    """How far (mm) rib ``idx`` descends from its posterior end to the front."""
    return 42.0 + 5.0 * idx


def _point_at_depth(side, alpha, z, depth):
    """The point at angle ``alpha`` (from posterior) on the given side whose body depth is ``depth``."""
    direction = np.array([side * np.sin(alpha), -np.cos(alpha)])
    radii = np.linspace(0.0, 200.0, 2001)
    pts = radii[:, None] * direction[None, :]
    d = _body_depth(pts[:, 0], pts[:, 1], np.full(len(radii), z))
    k = int(np.argmin(np.abs(d - depth) + (d < 0) * 1e3))
    return (float(pts[k, 0]), float(pts[k, 1]), float(z))


_STERNUM_Z = np.array([-42.0, -24.0, -10.0, 40.0, 88.0, 94.0, 108.0, 124.0, 130.0])
_STERNUM_HW = np.array([3.0, 7.0, 15.0, 14.0, 11.0, 19.0, 25.0, 20.0, 14.0])   # half width (mm)


def _sternum_half_width(z):
    return np.interp(z, _STERNUM_Z, _STERNUM_HW)


def _paint_sternum(cv: _Canvas):
    """Xiphoid, body and manubrium: a rounded bar in the anterior wall whose width varies with z;
    the costal cartilages of the seven true ribs join its edges."""
    _paint_costal_cartilages(cv)
    sl, (x, y, z) = cv.box((-30.0, 40.0, _STERNUM_Z[0]), (30.0, _TORSO_AY, _STERNUM_Z[-1]))
    d = cv.depth[sl]
    hw = _sternum_half_width(z.ravel()).astype(np.float32).reshape(z.shape)
    half_thick = np.where(z < -24.0, 3.0, 5.5)             # the xiphoid is thin
    q = (np.abs(x) / hw) ** 4 + ((d - 19.5) / half_thick) ** 2
    inner = (np.abs(x) / np.maximum(hw - 2.0, 0.5)) ** 4 + ((d - 19.5) / np.maximum(half_thick - 2.0, 0.5)) ** 2
    cv.paint(C["sternum_cortex"], q <= 1.0, sl)
    cv.paint(C["sternum_marrow"], inner <= 1.0, sl)


def _paint_costal_cartilages(cv: _Canvas):
    """Tubes from the front end of each true rib (1-7) curving up to the edge of the sternum."""
    a_end = _RIB_REACH[0]
    frac = (a_end - 0.3) / (np.pi - 0.3)
    for i in range(7):
        z_end = _RIB_TOP_MM - _RIB_PITCH_MM * i - float(_rib_drop(i)) * frac
        z_att = 116.0 - 19.0 * i
        for side in (-1.0, 1.0):
            p0 = _point_at_depth(side, a_end, z_end, float(_rib_depth(a_end)))
            x_att = side * max(float(_sternum_half_width(z_att)) - 2.0, 3.0)
            p2 = _point_on_ray(x_att, 1.0, z_att, 19.5)
            a_mid = 0.5 * (a_end + float(np.arctan2(abs(p2[0]), -p2[1])))
            p1 = _point_at_depth(side, a_mid, z_end + 0.3 * (z_att - z_end), float(_rib_depth(a_mid)))
            r = 3.5 if i < 2 else 4.5
            _tube(cv, [p0, p1, p2], [r, r, r - 0.5], C["cartilage"],
                  keep=[C["rib_cortex"], C["rib_marrow"]])


def _point_on_ray(x, y_dir, z, depth):
    """The point (x, y, z) whose body depth is ``depth``, searching y from 0 towards ``y_dir``."""
    ys = np.linspace(0.0, 200.0 * y_dir, 2001)
    d = _body_depth(np.full(len(ys), x), ys, np.full(len(ys), z))
    k = int(np.argmin(np.abs(d - depth) + (d < 0) * 1e3))
    return (float(x), float(ys[k]), float(z))
