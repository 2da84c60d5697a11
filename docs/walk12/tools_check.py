"""Each Edit-tab tool of the session-12 CT walk against its tagcast.* call, voxel for voxel.

The viewer saved ``NAME.seg.nrrd`` (*save labels*) before a tool (``B``), after it (``A``), after
Ctrl+Z (``U``) and after Ctrl+Y (``R``); the API call on ``B`` must give ``A``, ``U`` must equal
``B`` and ``R`` must equal ``A``.  Run in the walk's folder (``/tmp/w9``)."""
import numpy as np
import nibabel as nib
import tagcast

vol = tagcast.load_volume('/tmp/w9/ct.nii.gz')
img = np.asarray(vol.data)
seg = np.asarray(nib.load('/work/shared/data/totalseg/example_seg.nii.gz').dataobj)


def L(n):
    return np.asarray(tagcast.load_labels(f'/tmp/w9/{n}.seg.nrrd', like=vol).original()).astype(np.int64)


def dice(a, t):
    return 2 * (a & t).sum() / (a.sum() + t.sum())


sp = vol.spacing
CHECKS = [  # name, before, after (undo, redo files: after name with _U/_R), API call
    ('Fill between, kidney_right (4)', 'F0', 'F1', 'F0u', 'F1r', lambda x: tagcast.fill_between_slices(x, 4)),
    ('Threshold 200..3000 HU -> bone (5)', 'T0', 'T_A', 'T_U', 'T_R', lambda x: tagcast.threshold(img, 200, 3000, labels=x, value=5)),
    ('Smooth median 6 mm, liver (1)', 'SM0', 'SM_A', 'SM_U', 'SM_R', lambda x: tagcast.smooth(x, 1, 'median', 6.0, spacing=sp)),
    ('Margin +3 mm, kidney_left (3)', 'MG0', 'MG_A', 'MG_U', 'MG_R', lambda x: tagcast.margin(x, 3, 3.0, spacing=sp)),
    ('Margin -3 mm, kidney_left (3)', 'MG_R', 'MS_A', 'MS_U', 'MS_R', lambda x: tagcast.margin(x, 3, -3.0, spacing=sp)),
    ('Hollow 3 mm, kidney_right (4)', 'HO0', 'HO_A', 'HO_U', 'HO_R', lambda x: tagcast.hollow(x, 4, 3.0, spacing=sp)),
    ('Logical copy, kidney_right <- kidney_left', 'LG0', 'LG_copy_A', 'LG_copy_U', 'LG_copy_R', lambda x: tagcast.logical('copy', x, 4, 3)),
    ('Logical add, kidney_right + kidney_left', 'LG0', 'LG_add_A', 'LG_add_U', 'LG_add_R', lambda x: tagcast.logical('add', x, 4, 3)),
    ('Logical invert, kidney_right', 'LG1', 'LH_invert_A', 'LH_invert_U', 'LH_invert_R', lambda x: tagcast.logical('invert', x, 4)),
]
for name, b, a, u, r, api in CHECKS:
    B, A = L(b), L(a)
    print(f'{name}: {(A != B).sum()} voxels changed; differs from the API call in {(A != np.asarray(api(B))).sum()}; '
          f'undo differs from before in {(L(u) != B).sum()}, redo from after in {(L(r) != A).sum()}')
B, A = L('F0'), L('F1')
print(f'   kidney_right Dice against the truth: painted slices 1,5,9,13,17 {dice(B == 4, seg == 2):.3f}, after Fill between {dice(A == 4, seg == 2):.3f}')
for tag, b, a in (('Scissors, this slice only', 'T_R', 'SC_A'), ('Scissors in the 3D view', 'SC_R', 'SC3_A')):
    B, A = L(b), L(a)
    ch = np.argwhere(A != B)
    print(f'{tag}: {len(ch)} voxels cut, axial slices {ch[:, 2].min()}-{ch[:, 2].max()}, all now 0: {bool((A[A != B] == 0).all())}, '
          f'from objects {dict(zip(*np.unique(B[A != B], return_counts=True)))}; undo differs in {(L(a.replace("_A", "_U")) != B).sum()}, redo in {(L(a.replace("_A", "_R")) != A).sum()}')
