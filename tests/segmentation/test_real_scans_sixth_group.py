"""The sixth held-out group of the correction benchmark (benchmarks/real_scans.HELD_OUT_6, loaded
by benchmarks/atlas_scans.py from Debian's mricron-data: AAL's deep grey nuclei and cerebellar
lobules on the Colin27 T1, the NeuroMaps atlas's deep left-hemisphere labels on the INIA19
macaque T1): each case loads on its own template's grid with the labels its package ships;
``--cases held-out-6`` selects it, the default all includes it since its one judging run (until
then it ran by name only), and
``--cases tuning-5`` is every case seen before it (tuning-4's 23 and the fifth group's 4, 27),
the set candidates are chosen on.

The package is fetched by ``apt-get download`` into the cache; where that is not possible here
(no apt-get, no network, the version not in the package lists) the preparation tests skip with
the loader's reason — never a failure.  No grow method runs on any case here."""

import io
import lzma
import sys
import tarfile
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage as ndi

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from benchmarks import atlas_scans  # noqa: E402
from benchmarks import grow_cases as gc  # noqa: E402
from benchmarks import interactive_bench as ib  # noqa: E402
from benchmarks import real_scans  # noqa: E402
from tests.segmentation.test_real_scans_second_group import _load_or_skip, loads_asked  # noqa: E402,E501
from tests.segmentation.test_real_scans_third_group import (  # noqa: E402
    check_as_shipped, check_download_failure_skips)

SPEC = "mricron-data=1.2.20211006+dfsg-4"
CEREBELLUM = {91: 2610, 92: 2655, 93: 1882, 94: 2077, 95: 133, 96: 196, 97: 1141, 98: 818,
              99: 1668, 100: 1755, 101: 583, 102: 535, 103: 1886, 104: 2288, 105: 865,
              106: 799, 107: 138, 108: 157, 110: 223, 111: 664, 112: 366, 113: 192, 114: 241,
              115: 173, 116: 102}
MACAQUE = {2: 2718, 3: 515, 55: 4257, 82: 735, 97: 612, 98: 949, 148: 203, 151: 839, 153: 444,
           193: 3128, 237: 1243, 497: 478}
# name → (shape after preparation, spacing, {label: voxels}, package spec in provenance)
EXPECTED = {
    "Colin27 deep grey": ((80, 71, 47), (1.0, 1.0, 1.0),
                          {71: 7682, 72: 7941, 73: 7942, 74: 8510, 75: 2285, 76: 2188,
                           77: 8700, 78: 8399}, SPEC),
    "Colin27 cerebellum": ((65, 39, 39), (2.0, 2.0, 2.0), CEREBELLUM, SPEC),   # averaged 2×
    "INIA19 macaque": ((36, 80, 50), (1.0, 1.0, 1.0), MACAQUE, SPEC),          # averaged 2×
}


@pytest.mark.parametrize("name", real_scans.HELD_OUT_6)
def test_sixth_group_case_has_the_labels_its_package_ships(name):
    case = _load_or_skip(name)
    check_as_shipped(case, *EXPECTED[name])
    assert case.image.size <= 400_000              # the random walker runs on every one
    assert len(EXPECTED[name][2]) >= 8             # several objects per scan
    assert "BSD-3-Clause" in case.provenance and "apt-get download" in case.provenance
    if case.occupied is not None:                  # left-out labels keep the dots away
        assert (case.occupied >= (case.truth > 0)).all()
    # the protocol's first seeds reach every object and leave background dots
    seeds = gc.draw_seeds(case.truth, occupied=case.occupied)
    assert set(np.unique(seeds)) == set(EXPECTED[name][2]) | {0, gc.BACKGROUND}
    assert np.count_nonzero(seeds == gc.BACKGROUND) > 200


def test_aal_structures_are_named_and_sit_on_the_colin27_brain():
    deep, cereb = _load_or_skip("Colin27 deep grey"), _load_or_skip("Colin27 cerebellum")
    for part in ("71 Caudate_L", "74 Putamen_R", "76 Pallidum_R", "78 Thalamus_R",
                 "Colin27", "Tzourio-Mazoyer"):
        assert part in deep.provenance
    assert "91 Cerebelum_Crus1_L" in cereb.provenance and "116 Vermis_10" in cereb.provenance
    # Vermis_1_2 is 50 voxels at 2 mm: left out, its voxels kept off the dots
    assert "109 Vermis_1_2: < 100 voxels" in cereb.provenance
    assert np.count_nonzero(cereb.occupied & (cereb.truth == 0)) == 53
    # aligned: on a T1 the caudate (grey matter) is darker than the white matter around it
    caudate = np.median(deep.image[np.isin(deep.truth, (71, 72))])
    assert caudate < np.median(deep.image[deep.truth == 0]) - 8
    assert (cereb.image[cereb.truth > 0] > 0).all()


def test_macaque_labels_are_the_deep_left_ones_and_lie_on_the_brain():
    case = _load_or_skip("INIA19 macaque")
    assert "(2, 3, 55, 82, 97, 98, 148, 151, 153, 193, 237, 497)" in case.provenance
    # the template is brain only: the objects lie on it, and the atlas is the brain's outline
    assert (case.image[case.truth > 0] > 0).all()
    assert (case.image[case.occupied] > 0).mean() > 0.99      # 184 of 57 939 on the edge
    assert (case.image[~case.occupied] == 0).mean() > 0.85    # outside: the extracted zeros
    # at the native 0.5 mm each object's right-hemisphere copy is its value + 1000, mirrored
    _, lab, _ = atlas_scans._pair("inia19-t1-brain.nii.gz", "inia19-NeuroMaps.nii.gz")
    ids = sorted(MACAQUE)
    left = ndi.center_of_mass(np.ones(lab.shape), lab, ids)
    right = ndi.center_of_mass(np.ones(lab.shape), lab, [i + 1000 for i in ids])
    for a, b in zip(left, right):
        assert a[0] < lab.shape[0] / 2 < b[0]
        assert a[0] + b[0] == pytest.approx(lab.shape[0] - 1, abs=1.5)
        assert a[1:] == pytest.approx(b[1:], abs=1.0)


def test_block_majority_is_the_downsample_rule():
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 4, (9, 8, 7)).astype(np.int32) * 5
    image = rng.random((9, 8, 7)).astype(np.float32)
    img, lab = real_scans.downsample(image, labels, (2, 2, 2))
    assert np.array_equal(atlas_scans.block_majority(labels, (2, 2, 2)), lab)
    assert np.allclose(atlas_scans.block_mean(image, (2, 2, 2)), img)
    tie = np.zeros((2, 2, 2), np.int32)
    tie[0] = 7                                    # four 7s, four 0s: 0 wins, as downsample's
    assert atlas_scans.block_majority(tie, (2, 2, 2)).item() == 0


def _deb(path, files):
    """A minimal Debian package at ``path`` whose data.tar.xz holds ``files`` (name → bytes)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tf:
        for name, data in files.items():
            info = tarfile.TarInfo(f"./{name}")
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
    members = [("debian-binary", b"2.0\n"), ("control.tar.xz", lzma.compress(b"")),
               ("data.tar.xz", lzma.compress(buf.getvalue()))]
    out = b"!<arch>\n"
    for name, data in members:
        out += f"{name:<16}{0:<12}{0:<6}{0:<6}{100644:<8}{len(data):<10}`\n".encode() + data
        out += b"\n" * (len(data) % 2)
    path.write_bytes(out)


def test_template_files_come_out_of_the_cached_package(tmp_path, monkeypatch):
    monkeypatch.setattr(real_scans, "CACHE", tmp_path)
    monkeypatch.setattr(atlas_scans, "MRICRON_DATA", "mricron-data=9.9-1")
    _deb(tmp_path / "mricron-data_9.9-1_all.deb",
         {f"{atlas_scans.TEMPLATES}/aal.nii.txt": b"1 Precentral_L 2001\n2 Precentral_R 2002\n"})
    assert atlas_scans.aal_names() == {1: "Precentral_L", 2: "Precentral_R"}
    assert (tmp_path / "mricron-data_9.9-1_all" / "aal.nii.txt").exists()   # taken out once
    with pytest.raises(real_scans.Unavailable, match="holds no ./usr/share/mricron/templates/x"):
        atlas_scans.template_file("x")
    (tmp_path / "other_1_all.deb").write_bytes(b"not an ar archive")
    with pytest.raises(real_scans.Unavailable, match="not a Debian package"):
        atlas_scans.deb_data_tar(tmp_path / "other_1_all.deb")


def test_sixth_group_download_failure_is_a_clear_skip(tmp_path, monkeypatch):
    check_download_failure_skips(monkeypatch, tmp_path, ("MRICRON_DATA",), ib.sixth_held_out_cases,
                                 real_scans.HELD_OUT_6, module=atlas_scans,
                                 client="apt-get download")


def test_held_out_6_is_its_group_and_in_the_default_all_since_its_judging_run(monkeypatch):
    asked = loads_asked(monkeypatch)
    assert ib.case_names(["held-out-6"]) == list(real_scans.HELD_OUT_6)
    assert "held-out-6" in ib.GROUPS
    ib.sixth_held_out_cases(names=ib.case_names(["tuning-5"]))
    ib.sixth_held_out_cases(True, names=list(real_scans.HELD_OUT_6))   # --quick: no real scan
    assert asked == []
    ib.sixth_held_out_cases(names=ib.case_names(["held-out-6"]))
    assert asked == list(real_scans.HELD_OUT_6)
    ib.sixth_held_out_cases(names=ib.case_names(None))           # the default all
    assert asked == 2 * list(real_scans.HELD_OUT_6)
    assert not set(real_scans.HELD_OUT_6) & set(ib.case_names(["tuning-5"]))


def test_tuning_5_is_every_case_seen_before_the_sixth_group():
    seen = ib.case_names(["tuning-5"])
    assert seen == ib.case_names(["tuning-4"]) + list(real_scans.HELD_OUT_5)
    assert len(seen) == len(set(seen)) == 27
    assert "tuning-5" in ib.GROUPS


def test_tuning_5_loads_every_earlier_real_case(monkeypatch):
    asked = loads_asked(monkeypatch)
    names = ib.case_names(["tuning-5"])
    tuning, held, _ = ib.cases(True, names)     # the synthetic ones, built small
    assert len(tuning) == 4 and len(held) == 2
    ib.cases(False, names)
    for group in (ib.second_held_out_cases, ib.third_held_out_cases, ib.fourth_held_out_cases,
                  ib.fifth_held_out_cases, ib.sixth_held_out_cases):
        group(names=names)
    assert asked == list(ib.TUNING_REAL + ib.HELD_OUT_REAL + real_scans.HELD_OUT_2
                         + real_scans.HELD_OUT_3 + real_scans.HELD_OUT_4
                         + real_scans.HELD_OUT_5)


def test_the_cases_help_names_tuning_5_and_held_out_6(capsys):
    with pytest.raises(SystemExit):
        ib.main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "tuning-5 (tuning-4 + held-out-5)" in out and "held-out-6 (the sixth" in out


def test_the_fastgrowcut_peer_grows_seed_values_above_255():
    """The INIA19 macaque's atlas values reach 497; itk-growcut is wrapped for 8-bit seed images
    only, so the peer grows codes 1..K there and gives the values back (it raised before)."""
    pytest.importorskip("itk")
    img = np.zeros((12, 10, 8), np.float32)
    img[6:] = 100.0
    seeds = np.zeros(img.shape, np.int32)
    seeds[2, 5, 4], seeds[9, 5, 4] = 497, 3
    grown = ib._fastgrowcut(img, (1.0, 1.0, 1.0))(seeds)
    assert set(np.unique(grown)) == {3, 497}
    assert (grown[:6] == 497).all() and (grown[6:] == 3).all()
    small = np.where(seeds == 497, 7, seeds)                  # as before below 256
    assert np.array_equal(ib._fastgrowcut(img, (1.0, 1.0, 1.0))(small),
                          np.where(grown == 497, 7, grown))
    seeds[0, 0, 0] = gc.BACKGROUND                            # background dots grow nothing
    assert 0 in ib._fastgrowcut(img, (1.0, 1.0, 1.0))(seeds)
