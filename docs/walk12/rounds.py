"""Dice per correction round of the session-12 CT walk, from the files the viewer saved after each
Accept (``L0``-``L14`` liver, ``S0``-``S8`` spleen, ``K0``-``K6`` kidney_left, ``U1b`` after 10
Ctrl+Z back to ``K1``).  Run in the walk's folder (``/tmp/w9``)."""
import numpy as np
import nibabel as nib
import tagcast

vol = tagcast.load_volume('/tmp/w9/ct.nii.gz')
seg = np.asarray(nib.load('/work/shared/data/totalseg/example_seg.nii.gz').dataobj)
OBJ = {'liver': (1, 5), 'spleen': (2, 1), 'kidney_left': (3, 3)}
for organ, prefix, n in (('liver', 'L', 15), ('spleen', 'S', 9), ('kidney_left', 'K', 7)):
    v, t = OBJ[organ]
    row = []
    for r in range(n):
        name = 'r0' if (prefix, r) == ('L', 0) else f'{prefix}{r}'
        a = np.asarray(tagcast.load_labels(f'/tmp/w9/{name}.seg.nrrd', like=vol).original()) == v
        row.append(f'{2 * (a & (seg == t)).sum() / (a.sum() + (seg == t).sum()):.3f} ({a.sum()})')
    print(f'{organ} (truth {(seg == t).sum()} voxels), round 0..{n - 1}: ' + ', '.join(row))
