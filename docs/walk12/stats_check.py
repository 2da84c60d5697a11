"""The viewer's Stats CSV against numpy on the saved labels and the CT, and against `tagcast stats --csv`."""
import csv, subprocess, numpy as np, tagcast
from skimage import measure
vol = tagcast.load_volume('/tmp/w9/ct.nii.gz')
img = np.asarray(vol.data).astype(np.float64)
lab = np.asarray(tagcast.load_labels('/tmp/w9/ST.seg.nrrd', like=vol).original())
rows = list(csv.DictReader(open('/tmp/w9/stats.csv')))
worst = {}
for r in rows:
    m = lab == int(r['value'])
    x = img[m]
    verts, faces, *_ = measure.marching_cubes(np.pad(m, 1).astype(np.float32), 0.5, spacing=vol.spacing)
    ref = {'voxels': m.sum(), 'volume_ml': m.sum() * 27 / 1000, 'mean': x.mean(), 'sd': x.std(), 'min': x.min(), 'max': x.max(),
           'surface_mm2': measure.mesh_surface_area(verts, faces)}
    for k, v in ref.items():
        worst[k] = max(worst.get(k, 0), abs(float(r[k]) - v) / max(abs(v), 1e-9))
print('largest relative difference, viewer CSV vs numpy/skimage:', {k: f'{v:.1e}' for k, v in worst.items()})
subprocess.run(['tagcast', 'stats', '/tmp/w9/ST.seg.nrrd', '--image', '/tmp/w9/ct.nii.gz', '--csv', '/tmp/w9/stats_cli.csv', '--force'], check=True, capture_output=True)
print('viewer CSV == tagcast stats --csv byte for byte:', open('/tmp/w9/stats.csv', 'rb').read() == open('/tmp/w9/stats_cli.csv', 'rb').read())
