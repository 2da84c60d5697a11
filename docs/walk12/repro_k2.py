"""Session-12 CT walk, defect 1: one Background dab on the left kidney's false positive doubled
the kidney (4 185 -> 8 319 voxels) and grew the accepted spleen (9 424 -> 14 325).

Replays, without the viewer, the grow the viewer ran: the files K1 (before the dab) and K2
(after it) are the viewer's *save labels* after each Accept; the liver (1) is settled (locked in
``labels``, its seeds ``model_only``), the spleen (2) and kidney_left (3) are re-grown.  Run in
the walk's folder (``/tmp/w9``)."""
import numpy as np
import tagcast
from tagcast.segmentation.grow import SeedGrower

vol = tagcast.load_volume('ct.nii.gz')
img = np.asarray(vol.data)
BG = 9          # the background seed's value for the grower (the seed layer stores it as -1)


def load(name):
    """(labels in file values, seed layer) of a .seg.nrrd the viewer saved."""
    lab = tagcast.load_labels(f'{name}.seg.nrrd', like=vol)
    return np.asarray(lab.original()).astype(np.int16), np.asarray(lab.metadata['seeds']).astype(np.int16)


def counts(method, seeds, labels, model_only):
    """Voxels of background, liver, spleen, kidney_left after the grow."""
    s = seeds.copy()
    s[seeds == -1] = BG
    out = SeedGrower(img, spacing=vol.spacing, method=method).grow(
        s, background=BG, labels=labels, model_only=model_only)
    return np.bincount(out.ravel().astype(int), minlength=4)[:4]


lab1, seeds1 = load('K1')
lab2, seeds2 = load('K2')
print('viewer K2 file:', np.bincount(lab2.ravel().astype(int))[:4])
print('the dab lay on labels (value: voxels):', dict(zip(*np.unique(lab1[seeds2 != seeds1], return_counts=True))))
for method in ('adaptive', 'adaptive-walk'):
    for seeds, tag in ((seeds1, 'K1 (before the dab)'), (seeds2, 'K2 (after it)')):
        print(method, tag, 'spleen + kidney re-grown, liver settled:', counts(method, seeds, lab1, (1,)))
print('adaptive-walk K2, kidney alone re-grown (liver, spleen settled):', counts('adaptive-walk', seeds2, lab1, (1, 2)))

# Which part of the settled state does it: the liver locked in labels, its seeds model_only.
seeds = seeds1.copy()
seeds[seeds1 == -1] = BG
liver_only = np.where(lab1 == 1, 1, 0).astype(np.int16)
no_liver_seeds = np.where(seeds == 1, 0, seeds).astype(seeds.dtype)
for tag, s, kw in (
        ('liver locked in labels, its seeds model_only (the viewer):', seeds, {'labels': liver_only, 'model_only': (1,)}),
        ('liver locked in labels, its seeds removed (2 seeded objects):', no_liver_seeds, {'labels': liver_only}),
        ('no labels, the liver seeds model_only (its voxels free):', seeds, {'model_only': (1,)}),
        ('no labels, every seed grown afresh:', seeds, {})):
    out = SeedGrower(img, spacing=vol.spacing).grow(s, background=BG, **kw)
    print('adaptive-walk K1,', tag, np.bincount(out.ravel().astype(int), minlength=4)[:4])
