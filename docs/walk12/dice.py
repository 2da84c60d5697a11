"""Dice of each object in a saved .seg.nrrd (the viewer's file) against the shipped truth, by name,
plus each object's largest error component (for placing the next correction)."""
import sys, numpy as np, nibabel as nib, tagcast
from scipy import ndimage as ndi
TRUTH = {'liver': 5, 'spleen': 1, 'kidney_left': 3}
vol = tagcast.load_volume('/tmp/w9/ct.nii.gz')
lab = tagcast.load_labels(sys.argv[1], like=vol)
arr = np.asarray(lab.original())
seg = np.asarray(nib.load('/work/shared/data/totalseg/example_seg.nii.gz').dataobj)
names = {s['value']: s['name'] for s in lab.metadata['segments'] if s.get('layer', 0) == 0}
out = []
for v, n in names.items():
    if n not in TRUTH:
        continue
    a, t = arr == v, seg == TRUTH[n]
    d = 2 * (a & t).sum() / (a.sum() + t.sum())
    out.append(d)
    print(f'{n} (value {v}): voxels {a.sum()} truth {t.sum()} Dice {d:.4f}', end='  ')
    if len(sys.argv) > 2:
        comps = []
        for kind, err in (('FP', a & ~t), ('FN', t & ~a)):
            cc, nc = ndi.label(err, np.ones((3, 3, 3)))
            sizes = np.bincount(cc.ravel())[1:]
            comps += [(int(sz), kind, cc == c + 1) for c, sz in enumerate(sizes)]
        for sz, kind, big in sorted(comps, key=lambda c: -c[0])[:int(sys.argv[2])]:
            k = int(big.sum((0, 1)).argmax())
            dt = ndi.distance_transform_edt(big[:, :, k])
            i, j = np.unravel_index(dt.argmax(), dt.shape)
            print(f'\n   {kind} {sz} vox: slice k={k} deepest ({i},{j}) truth there {seg[i,j,k]}', end='')
    print()
if out:
    print('mean Dice', round(float(np.mean(out)), 4))
