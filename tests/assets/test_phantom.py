"""The embedded demo: procedural torso phantom (assets/phantom.py) and load_demo / presets (assets/demo.py)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.errors import TagcastError
from tagcast.assets import demo
from tagcast.assets import phantom
from tagcast.assets.demo import load_demo
from tagcast.model.lut_presets import demo_lut, figure17_lut, totalseg_lut, totalseg_names
from tagcast.assets.phantom import LABEL_NAMES, make_torso_phantom

N = 128
BY_NAME = {n: v for v, n in LABEL_NAMES.items()}


@pytest.fixture(scope="module")
def torso():
    hu, labels, spacing, names = make_torso_phantom(N)
    return hu, labels, spacing, names


def _mask(labels, *names):
    return np.isin(labels, [BY_NAME[n] for n in names])


def _centroid_mm(mask, spacing):
    """Centroid in RAS mm with the field of view centred on the origin (as load_demo's affine)."""
    idx = np.argwhere(mask).mean(axis=0)
    return (idx - (np.array(mask.shape) - 1) / 2) * np.array(spacing)


def test_shapes_types_and_spacing(torso):
    hu, labels, spacing, names = torso
    assert hu.shape == labels.shape == (N, N, N)
    assert hu.dtype == np.float32 and labels.dtype == np.uint8
    assert np.all(np.isfinite(hu))
    assert spacing == pytest.approx(tuple(f / N for f in phantom.FOV_MM))
    assert set(names) == set(np.unique(labels).tolist()) - {0}


def test_deterministic_per_seed_and_labels_are_noise_free():
    a = make_torso_phantom(64, seed=3)
    b = make_torso_phantom(64, seed=3)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    c = make_torso_phantom(64, seed=4)
    assert not np.array_equal(a[0], c[0])
    # the seed moves only the lung vessels (drawn inside the lungs) and the noise: every other
    # label is identical, so labels are the geometry's ground truth, not thresholded noisy HU
    lungs = np.isin(a[1], [BY_NAME["left lung"], BY_NAME["right lung"]])
    assert np.array_equal(a[1][~lungs], c[1][~lungs])


REQUIRED = ["skin", "subcutaneous fat", "muscle", "ribs", "sternum", "spine", "spinal canal",
            "left lung", "right lung", "airway", "myocardium", "heart blood pool", "aorta", "liver",
            "spleen", "stomach", "left kidney", "right kidney", "costal cartilage", "inferior vena cava",
            "esophagus", "gallbladder", "pancreas"]


def test_every_organ_is_present_with_a_plausible_volume(torso):
    hu, labels, spacing, names = torso
    voxel_ml = float(np.prod(spacing)) / 1000.0
    volume_ml = {n: float(np.count_nonzero(labels == BY_NAME[n])) * voxel_ml for n in REQUIRED}
    plausible = {  # adult organ volumes in mL, wide brackets
        "left lung": (800, 4000), "right lung": (800, 4000), "liver": (900, 3000),
        "spleen": (60, 500), "left kidney": (60, 350), "right kidney": (60, 350),
        "heart blood pool": (150, 900), "myocardium": (100, 600), "aorta": (40, 400),
        "airway": (10, 120), "stomach": (100, 700), "spine": (100, 900), "ribs": (80, 800),
        "sternum": (15, 150), "spinal canal": (15, 150), "costal cartilage": (5, 100),
        "inferior vena cava": (20, 200), "esophagus": (10, 100), "gallbladder": (10, 100), "pancreas": (10, 150),
    }
    for name in REQUIRED:
        assert volume_ml[name] > 0, f"{name} missing"
        if name in plausible:
            lo, hi = plausible[name]
            assert lo <= volume_ml[name] <= hi, f"{name}: {volume_ml[name]:.0f} mL"
    assert set(REQUIRED) <= set(names.values())


def test_hounsfield_units_per_tissue(torso):
    hu, labels, spacing, _ = torso
    mean = {n: float(hu[labels == BY_NAME[n]].mean()) for n in REQUIRED}
    # soft tissue: inside the label (one voxel in from its boundary), away from partial volume
    for n in ("liver", "left kidney", "right kidney", "heart blood pool", "aorta", "muscle",
              "inferior vena cava", "pancreas", "gallbladder"):
        mean[n] = float(hu[ndi.binary_erosion(labels == BY_NAME[n])].mean())
    assert mean["left lung"] < -700 and mean["right lung"] < -700
    for bone in ("ribs", "spine", "sternum"):
        assert mean[bone] > 300, bone
    assert 40 <= mean["liver"] <= 80
    assert 20 <= mean["left kidney"] <= 60 and 20 <= mean["right kidney"] <= 60
    assert 20 <= mean["heart blood pool"] <= 70 and 20 <= mean["aorta"] <= 70
    assert 30 <= mean["muscle"] <= 80
    assert -130 <= mean["subcutaneous fat"] <= -60
    assert mean["airway"] < -400
    assert 60 <= mean["costal cartilage"] <= 250
    assert 20 <= mean["inferior vena cava"] <= 60 and 20 <= mean["pancreas"] <= 60
    assert -10 <= mean["gallbladder"] <= 25                 # bile, darker than the liver around it
    outside = labels == 0
    corner = hu[:8, :8, :8]
    assert abs(float(corner.mean()) + 1000) < 10          # air outside the body
    assert outside.any()


def test_noise_level_and_partial_volume_blur(torso):
    hu, labels, spacing, _ = torso
    core = ndi.binary_erosion(labels == BY_NAME["liver"], iterations=3)
    assert 15.0 <= float(hu[core].std()) <= 25.0           # sigma ~20 HU noise
    # a piecewise-constant image + noise has almost no values between lung and soft tissue;
    # the partial-volume blur puts intermediate values on every lung boundary voxel layer
    lung = _mask(labels, "left lung", "right lung")
    rim = lung & ~ndi.binary_erosion(lung)
    between = (hu[rim] > -650) & (hu[rim] < -250)
    assert between.mean() > 0.2


def test_anatomical_sides_ras(torso):
    _, labels, spacing, _ = torso
    c = {n: _centroid_mm(labels == BY_NAME[n], spacing) for n in REQUIRED}
    heart = _centroid_mm(_mask(labels, "myocardium", "heart blood pool"), spacing)
    x, y, z = 0, 1, 2
    assert heart[x] < -5                                   # heart on the patient's left
    assert c["liver"][x] > 20                              # liver on the right
    assert c["spleen"][x] < -40 and c["stomach"][x] < -20 and c["aorta"][x] < -5
    assert c["left lung"][x] < -30 < 30 < c["right lung"][x]
    assert c["left kidney"][x] < -30 < 30 < c["right kidney"][x]
    assert c["inferior vena cava"][x] > 10 and c["gallbladder"][x] > 20                 # right side
    assert c["esophagus"][y] < c["airway"][y]                                            # behind the trachea
    assert c["spine"][y] < -20 and c["spinal canal"][y] < c["spine"][y] + 5   # posterior
    assert c["sternum"][y] > 50                                               # anterior
    assert c["airway"][z] > c["heart blood pool"][z] > c["liver"][z] > c["left kidney"][z]
    assert c["left lung"][z] > c["liver"][z]
    # lung apices are the highest organ voxels (below the neck), the airway reaches higher still
    top = lambda m: np.argwhere(m)[:, 2].max()             # noqa: E731
    assert top(_mask(labels, "airway")) > top(_mask(labels, "left lung", "right lung")) > top(_mask(labels, "liver"))


def test_ribs_form_a_cage_of_separate_curved_tubes(torso):
    _, labels, spacing, _ = torso
    ribs = labels == BY_NAME["ribs"]
    n_left = ndi.label(ribs[: N // 2 - 4])[1]
    n_right = ndi.label(ribs[N // 2 + 4:])[1]
    assert 8 <= n_left <= 16 and 8 <= n_right <= 16        # 12 per side (upper ones may touch)
    # an axial slice through the chest cuts several ribs around the circumference
    k = int(round((30.0 + phantom.FOV_MM[2] / 2) / spacing[2]))
    assert ndi.label(ribs[:, :, k])[1] >= 6


def test_generation_is_deterministic():
    """Two calls give the same phantom (its generation time is in benchmarks, not here)."""
    a, b = make_torso_phantom(48), make_torso_phantom(48)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]


def test_bad_size():
    with pytest.raises(ValueError):
        make_torso_phantom(4)
    for size in (8, 4096, 64.5, "64", True):
        with pytest.raises(TagcastError, match="demo size"):
            load_demo(size, cache=False)


# ---- load_demo ------------------------------------------------------------------------------
@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.delenv("TAGCAST_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    return tmp_path / "tagcast"


def test_load_demo_contract(cache):
    vol, labels, lut = load_demo(48)
    assert vol.data.shape == (48, 48, 48) and vol.data.dtype == np.float32
    assert vol.source_orientation == "RAS" and vol.path is None
    assert vol.metadata["demo"] is True and vol.metadata["modality"] == "CT" and vol.metadata["units"] == "HU"
    assert vol.metadata["label_names"][14] == "liver"
    # affine: spacing on the diagonal, the volume centred on the origin
    assert np.allclose(np.diag(vol.affine)[:3], vol.spacing)
    centre = vol.affine @ np.array([23.5, 23.5, 23.5, 1.0])
    assert np.allclose(centre[:3], 0.0)
    assert np.allclose(labels.affine, vol.affine) and labels.spacing == vol.spacing
    # labels through labels_from_array: compact ids map back to the phantom's values
    assert labels.values[0] == 0 and set(labels.values[1:].tolist()) == set(vol.metadata["label_names"])
    assert np.array_equal(labels.original(), make_torso_phantom(48)[1])
    for v in labels.values[1:]:
        assert lut.entry(int(v)).name == LABEL_NAMES[int(v)]


def test_cache_makes_the_second_load_skip_generation(cache, monkeypatch):
    vol1, _, _ = load_demo(40)
    files = os.listdir(cache)
    assert files == [f"demo-{demo.cache_key()}-40-seed0.npz"]   # no temp file left
    assert demo.cache_key().startswith(phantom.GENERATOR_VERSION)

    def boom(*a, **k):
        raise AssertionError("generated again although cached")

    monkeypatch.setattr(phantom, "make_torso_phantom", boom)
    vol2, labels2, _ = load_demo(40)
    assert np.array_equal(vol1.data, vol2.data)
    with pytest.raises(AssertionError):
        load_demo(40, cache=False)


def test_corrupt_or_stale_cache_is_regenerated(cache):
    cache.mkdir(parents=True)
    path = demo.cache_path(40)
    path.write_bytes(b"PK\x03\x04 truncated junk")
    vol, _, _ = load_demo(40)
    assert vol.data.shape == (40, 40, 40)
    assert demo._read_cache(path, 40) is not None            # rewritten with good content
    # a cache from another generator version is not used
    np.savez(path, hu=np.zeros((40,) * 3, np.float32), labels=np.zeros((40,) * 3, np.uint8),
             spacing=np.ones(3), version=np.array("old"), names=np.array("{}"))
    vol, _, _ = load_demo(40)
    assert vol.data.std() > 100


def test_unwritable_cache_falls_back_to_generating(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder should be")
    monkeypatch.setenv("TAGCAST_CACHE_DIR", str(blocker / "tagcast"))
    vol, labels, lut = load_demo(32)
    assert vol.data.shape == (32, 32, 32)
    assert sorted(os.listdir(tmp_path)) == ["not-a-folder"]


# ---- LUT presets ----------------------------------------------------------------------------
def test_demo_lut_names_every_phantom_label_with_sensible_alphas():
    lut = demo_lut()
    assert {v: e.name for v, e in lut.entries.items()} == LABEL_NAMES
    alpha = {e.name: e.rgba[3] for e in lut.entries.values()}
    assert alpha["skin"] <= 0.1 and alpha["subcutaneous fat"] <= 0.1           # faint
    assert min(alpha["ribs"], alpha["spine"], alpha["sternum"]) >= 0.8          # opaque bone
    assert all(0.2 <= alpha[n] <= 0.7 for n in ("liver", "spleen", "left kidney", "myocardium"))


def test_figure17_lut_is_the_papers_table():
    lut = figure17_lut()
    table = {1: (140, 198, 255, 0.2), 2: (204, 0, 0, 0.2), 3: (255, 128, 64, 0.35),
             4: (128, 0, 255, 0.4), 5: (255, 255, 51, 0.7)}
    assert sorted(lut.entries) == [1, 2, 3, 4, 5]
    for v, (r, g, b, a) in table.items():
        assert lut.entry(v).rgba == pytest.approx((r / 255, g / 255, b / 255, a))


def test_totalseg_names_and_lut():
    names = totalseg_names()
    assert sorted(names) == list(range(1, 118))
    assert (names[1], names[2], names[3], names[5], names[6]) == ("spleen", "kidney_right", "kidney_left",
                                                                  "liver", "stomach")
    assert (names[51], names[52], names[79], names[92], names[116], names[117]) == (
        "heart", "aorta", "spinal_cord", "rib_left_1", "sternum", "costal_cartilages")
    lut = totalseg_lut([0, 1, 5, 52, 63, 92, 500])
    assert sorted(lut.entries) == [1, 5, 52, 63, 92, 500]
    assert lut.entry(500).name == "label 500"
    r, g, b, a = lut.entry(52).rgba        # aorta red
    assert r > 0.8 and g < 0.3 and b < 0.3
    r, g, b, a = lut.entry(63).rgba        # inferior vena cava blue
    assert b > 0.7 and r < 0.4
    r, g, b, a = lut.entry(92).rgba        # rib ivory (light, warm, low saturation), nearly opaque
    assert min(r, g, b) > 0.6 and r >= g >= b and r - b < 0.3 and a >= 0.8
    assert len(totalseg_lut().entries) == 117


def test_totalseg_lut_names_every_label_of_the_real_example(totalseg_dir):
    import nibabel as nib
    seg = np.asarray(nib.load(str(totalseg_dir / "example_seg.nii.gz")).dataobj)
    values = np.unique(seg)
    lut = totalseg_lut(values)
    assert len(lut.entries) == len(values) - (1 if 0 in values else 0)
    assert not [e for e in lut.entries.values() if e.name.startswith("label ")]
