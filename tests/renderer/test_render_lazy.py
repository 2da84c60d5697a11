"""Memory-mapped, Fortran-ordered volumes render exactly like in-memory C-ordered copies."""

import nibabel as nib
import numpy as np

from tagcast.io import load_labels, load_volume
from tagcast.model.volume import Volume, file_mapping
from tagcast.model.labels import labels_from_array
from tagcast.model.render_settings import RenderSettings
from tagcast.renderer.bricks import BrickOccupancy, intensity_ranges
from tagcast.renderer.normals import membership_normal_slabs, membership_normals
from tagcast.renderer.renderer import render_image

from tests.renderer.test_render_modes import camera_for, flat_lut, spheres


def _save(path, data):
    img = nib.Nifti1Image(data, np.eye(4))
    img.set_sform(np.eye(4), code=1)
    nib.save(img, str(path))
    return path


def test_mapped_nifti_renders_like_in_memory(gl_ctx, tmp_path):
    vol, labels = spheres(36)
    vpath = _save(tmp_path / "v.nii", vol.data.astype(np.float32))
    lpath = _save(tmp_path / "l.nii", labels.original().astype(np.uint8))
    mvol = load_volume(vpath)
    mlab = load_labels(lpath, like=mvol)
    assert file_mapping(mvol.data) is not None and mvol.data.flags.f_contiguous
    ref_vol = Volume(np.ascontiguousarray(mvol.data), mvol.spacing, mvol.affine)
    ref_lab = labels_from_array(np.ascontiguousarray(labels.original()), affine=mvol.affine,
                                spacing=mvol.spacing)
    lut = flat_lut(ref_lab, alpha=0.6)
    cam = camera_for(ref_vol, azimuth=25, elevation=15)
    for settings in (RenderSettings(mode="membership", shading=True),
                     RenderSettings(mode="baseline", shading=False)):
        a = render_image(ref_vol, ref_lab, lut, cam, settings, (64, 64), ctx=gl_ctx)
        b = render_image(mvol, mlab, lut, cam, settings, (64, 64), ctx=gl_ctx)
        assert a[..., :3].any()
        assert np.array_equal(a, b)


def test_fortran_order_kernels_equal_c_order():
    rng = np.random.default_rng(5)
    ids = np.zeros((40, 33, 29), np.uint8)
    ids[5:25, 3:20, 4:27] = 1
    ids[18:21] = 2
    ids[rng.random(ids.shape) < 0.002] = 3
    f_ids = np.asfortranarray(ids)
    a, b = BrickOccupancy(ids, 8, n_ids=4), BrickOccupancy(f_ids, 8, n_ids=4)
    assert np.array_equal(a.bricks, b.bricks) and np.array_equal(a.ids, b.ids)
    data = rng.normal(size=ids.shape).astype(np.float32)
    assert np.array_equal(intensity_ranges(data, -3, 3, 8), intensity_ranges(np.asfortranarray(data), -3, 3, 8))
    ref = membership_normals(ids).transpose(2, 1, 0, 3)
    for arr, occ in ((ids, a), (f_ids, b)):
        for uniform in (None, occ.uniform_bricks()):
            got = _assemble(membership_normal_slabs(arr, uniform=uniform, brick=8, slab_voxels=3000),
                            ids.shape)
            assert np.array_equal(got, ref)
    assert a.uniform_bricks().any() and not a.uniform_bricks().all()


def _assemble(slabs, shape):
    """The (Z, Y, X, 2) normal texels that the slabs of membership_normal_slabs write."""
    nx, ny, nz = shape
    out = np.full((nz, ny, nx, 2), 7, np.uint8)       # 7: no slab wrote here
    for (x0, y0, z0), blk in slabs:
        d, h, w = blk.shape[:3]
        out[z0:z0 + d, y0:y0 + h, x0:x0 + w] = blk
    return out
