"""TotalSegmentator preset: paired structures (left/right) and touching organs get colours one
tells apart (issue 23: stomach, colon, duodenum, small bowel and pancreas were one beige, and a
click on what looked like the stomach selected the colon)."""

import numpy as np
import pytest

from tagcast.model.lut_presets import TOTALSEG_TASKS, totalseg_colour, totalseg_lut, totalseg_names

#: at least this far apart (/255) in one channel of RGB
MIN_CHANNEL_GAP = 40


def _pairs():
    names = totalseg_names()
    by_name = {n: v for v, n in names.items()}
    for name, v in by_name.items():
        if "left" in name.split("_"):
            other = "_".join("right" if p == "left" else p for p in name.split("_"))
            if other in by_name:
                yield name, v, by_name[other]


def test_every_left_right_pair_differs_visibly_and_keeps_its_opacity():
    lut = totalseg_lut()
    pairs = list(_pairs())
    assert len(pairs) >= 20                          # kidneys, adrenals, lungs, ribs, femurs, ...
    for name, left, right in pairs:
        a, b = np.array(lut.entry(left).rgba), np.array(lut.entry(right).rgba)
        # at least 40/255 apart in RGB (the kidneys were 12/255 apart before)
        assert np.linalg.norm(a[:3] - b[:3]) * 255 >= 40, name
        assert a[3] == b[3], name                   # same family, same opacity


def test_kidneys_stay_kidney_coloured():
    lut = totalseg_lut([2, 3])
    for v in (2, 3):
        r, g, b, _ = lut.entry(v).rgba
        assert r > g > b                            # still an orange-brown


# Organs that touch in anatomy, beyond those measured on the shared label maps (below): the gut
# (stomach, duodenum, small bowel, colon, pancreas and what lies against them), the great vessels
# and their branches, the pelvic and shoulder bones and muscles, the spine, the lungs' lobes.
# "a b" pairs of TotalSegmentator class names (CT "total" or MR "total_mr").
ANATOMICAL_NEIGHBOURS = """
stomach duodenum; stomach pancreas; stomach colon; stomach small_bowel; stomach spleen; stomach
esophagus; stomach liver; duodenum pancreas; duodenum colon; duodenum small_bowel; duodenum
kidney_right; duodenum inferior_vena_cava; duodenum gallbladder; duodenum liver; small_bowel colon;
small_bowel pancreas; small_bowel urinary_bladder; colon urinary_bladder; pancreas colon; pancreas
spleen; pancreas kidney_left; colon spleen; colon kidney_left; colon kidney_right; colon liver;
colon gallbladder; liver kidney_right; liver gallbladder; liver heart; liver inferior_vena_cava;
liver adrenal_gland_right; liver portal_vein_and_splenic_vein; spleen kidney_left;
adrenal_gland_left kidney_left; adrenal_gland_right kidney_right; kidney_cyst_left kidney_left;
kidney_cyst_right kidney_right; esophagus trachea; esophagus aorta; trachea thyroid_gland;
thyroid_gland common_carotid_artery_left; thyroid_gland common_carotid_artery_right; heart aorta;
heart pulmonary_vein; heart atrial_appendage_left; heart superior_vena_cava; heart
inferior_vena_cava; heart esophagus; aorta inferior_vena_cava; aorta brachiocephalic_trunk; aorta
subclavian_artery_left; aorta common_carotid_artery_left; brachiocephalic_trunk
subclavian_artery_right; brachiocephalic_trunk common_carotid_artery_right;
brachiocephalic_vein_left superior_vena_cava; brachiocephalic_vein_right superior_vena_cava; aorta
iliac_artery_left; aorta iliac_artery_right; inferior_vena_cava iliac_vena_left; inferior_vena_cava
iliac_vena_right; iliac_artery_left iliac_vena_left; iliac_artery_right iliac_vena_right;
portal_vein_and_splenic_vein pancreas; portal_vein_and_splenic_vein spleen; urinary_bladder
prostate; prostate colon; sacrum vertebrae_S1; sacrum hip_left; sacrum hip_right; hip_left
femur_left; hip_right femur_right; hip_left gluteus_minimus_left; hip_right gluteus_minimus_right;
gluteus_maximus_left gluteus_medius_left; gluteus_medius_left gluteus_minimus_left;
gluteus_maximus_right gluteus_medius_right; gluteus_medius_right gluteus_minimus_right;
iliopsoas_left hip_left; iliopsoas_right hip_right; iliopsoas_left femur_left; iliopsoas_right
femur_right; iliopsoas_left kidney_left; iliopsoas_right kidney_right; autochthon_left sacrum;
autochthon_right sacrum; autochthon_left rib_left_12; autochthon_right rib_right_12; sternum
costal_cartilages; sternum clavicula_left; sternum clavicula_right; clavicula_left scapula_left;
clavicula_right scapula_right; scapula_left humerus_left; scapula_right humerus_right; brain skull;
skull vertebrae_C1; spinal_cord vertebrae; vertebrae intervertebral_discs; intervertebral_discs
spinal_cord; vertebrae sacrum; vertebrae autochthon_left; vertebrae autochthon_right; vertebrae
iliopsoas_left; vertebrae iliopsoas_right; vertebrae aorta; intervertebral_discs aorta;
vertebrae_L5 iliac_vena_left; lung_left heart; lung_right heart; lung_right liver; lung_left
spleen; lung_left stomach; lung_left aorta; lung_left esophagus; lung_right esophagus;
lung_upper_lobe_left lung_lower_lobe_left; lung_upper_lobe_right lung_middle_lobe_right;
lung_middle_lobe_right lung_lower_lobe_right; lung_upper_lobe_right lung_lower_lobe_right;
lung_upper_lobe_left heart; lung_lower_lobe_left heart; lung_middle_lobe_right heart;
lung_lower_lobe_right heart; lung_upper_lobe_right superior_vena_cava; lung_lower_lobe_left aorta;
lung_lower_lobe_right liver; lung_lower_lobe_left spleen; lung_upper_lobe_left aorta;
lung_upper_lobe_right trachea; lung_upper_lobe_left trachea
"""


def _anatomical_pairs():
    text = ANATOMICAL_NEIGHBOURS.replace("\n", " ")
    pairs = {tuple(p.split()) for p in text.split(";") if p.strip()}
    spine = [f"vertebrae_{c}{i}" for c, n in (("C", 7), ("T", 12), ("L", 5))
             for i in range(1, n + 1)]
    spine.append("vertebrae_S1")
    pairs.update(zip(spine, spine[1:]))                  # each vertebra and the next
    for side in ("left", "right"):
        for k in range(1, 13):                           # rib k meets vertebra T k, rib k+1, ...
            rib = f"rib_{side}_{k}"
            pairs.update({(rib, f"vertebrae_T{k}"), (rib, "costal_cartilages"),
                          (rib, f"lung_lower_lobe_{side}")})
            if k < 12:
                pairs.add((rib, f"rib_{side}_{k + 1}"))
    return sorted(pairs)


def _all_names() -> set[str]:
    return {n for task in TOTALSEG_TASKS for n in totalseg_names(task).values()}


def _gap(a: str, b: str) -> float:
    """Largest channel difference (/255) between two classes' preset colours."""
    ca, cb = np.array(totalseg_colour(a)[:3]), np.array(totalseg_colour(b)[:3])
    return float(np.abs(ca - cb).max() * 255)


def test_every_anatomical_neighbour_pair_is_told_apart():
    pairs = _anatomical_pairs()
    names = _all_names()
    assert len(pairs) > 200
    assert not [p for p in pairs if not set(p) <= names]   # no typo: each name is a class
    close = [(a, b, round(_gap(a, b), 1)) for a, b in pairs if _gap(a, b) < MIN_CHANNEL_GAP]
    assert close == []


def test_the_gut_is_five_colours():
    gut = ["stomach", "duodenum", "small_bowel", "colon", "pancreas"]
    for i, a in enumerate(gut):
        for b in gut[i + 1:]:
            assert _gap(a, b) >= MIN_CHANNEL_GAP, (a, b)


def _touching(labels: np.ndarray) -> set[tuple[int, int]]:
    """Value pairs that share a voxel face."""
    pairs = set()
    for axis in range(labels.ndim):
        a = np.moveaxis(labels, axis, 0)
        p, q = a[:-1].ravel(), a[1:].ravel()
        keep = (p != q) & (p > 0) & (q > 0)
        pairs.update(zip(np.minimum(p, q)[keep].tolist(), np.maximum(p, q)[keep].tolist()))
    return pairs


@pytest.mark.parametrize("file,task", [("example_seg.nii.gz", "total"),
                                       ("example_seg_mr.nii.gz", "total_mr")])
def test_organs_that_touch_in_the_shared_label_maps_are_told_apart(totalseg_dir, file, task):
    import nibabel as nib

    labels = np.asarray(nib.load(str(totalseg_dir / file)).dataobj).astype(np.int64)
    names = totalseg_names(task)
    lut = totalseg_lut(np.unique(labels), task=task)
    touching = _touching(labels)
    assert len(touching) >= 14                            # 59 on the CT map, 14 on the MR one
    close = []
    for a, b in sorted(touching):
        ca, cb = np.array(lut.entry(a).rgba[:3]), np.array(lut.entry(b).rgba[:3])
        if np.abs(ca - cb).max() * 255 < MIN_CHANNEL_GAP:
            close.append((names[a], names[b]))
    assert close == []
