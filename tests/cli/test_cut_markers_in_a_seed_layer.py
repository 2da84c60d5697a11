"""A viewer segmentation whose seed layer marks voxels cut from an object since its Accept
(``.seg.nrrd`` segments "… cuts", ``TagcastSeedsFor:cut-from-V``; the viewer's
:mod:`tagcast.viewer.editor.cuts`) through the label commands: ``tagcast grow`` leaves those
voxels out and keeps the marks in the seed layer it writes, ``tagcast info`` lists them apart
from the seeds, ``tagcast relabel`` moves them with their object."""

import numpy as np
from tagcast.cli.main import main
from tagcast.io.seg_nrrd import cut_marker

from tests.cli.test_grow_seeds_from_a_viewer_segmentation import viewer_segmentation


def _with_a_cut(tmp_path, of=2):
    """The viewer segmentation of the grow tests (seeds for A=1 and B=2, one object 1 accepted
    over both), with the right part of square B (x 19..21) marked as cut from object ``of``."""
    from tagcast.io import load_labels, write_labels

    image, vol, seg = viewer_segmentation(tmp_path)
    lv = load_labels(seg, like=vol)
    seeds = np.asarray(lv.metadata["seeds"]).copy()
    cut = np.zeros(seeds.shape, bool)
    cut[19:22, 14:22, :] = True
    seeds[cut] = cut_marker(of)
    out = tmp_path / "cut.seg.nrrd"
    write_labels(lv, out, like=vol, seeds=seeds)
    return image, vol, out, cut


def test_grow_leaves_the_cut_out_and_keeps_the_marks(tmp_path, capsys):
    from tagcast.io import load_labels

    image, vol, seg, cut = _with_a_cut(tmp_path)
    out = tmp_path / "grown.seg.nrrd"
    assert main(["grow", str(image), "--seeds", str(seg), "-o", str(out)]) == 0
    grown = load_labels(out, like=vol)
    lab = grown.original()
    assert (lab[cut] == 0).all()                          # no object grew into the cut
    assert (lab[14:19, 14:22, :] == 2).mean() > 0.9       # B's uncut part grew
    assert not (lab < 0).any()                            # no marker grown as an object
    assert (np.asarray(grown.metadata["seeds"])[cut] == cut_marker(2)).all()


def test_info_lists_the_cut_voxels_apart_from_the_seeds(tmp_path, capsys):
    _, _, seg, cut = _with_a_cut(tmp_path)
    assert main(["info", str(seg)]) == 0
    text = capsys.readouterr().out
    assert "3 seed voxels" in text                         # A, B and one background seed
    assert f"cut from 2: {int(cut.sum())} voxels" in text


def test_relabel_moves_the_marks_with_their_object(tmp_path, capsys):
    from tagcast.io import load_labels

    image, vol, seg, cut = _with_a_cut(tmp_path, of=1)
    out = tmp_path / "moved.seg.nrrd"
    assert main(["relabel", str(seg), "--map", "1:5", "-o", str(out)]) == 0
    seeds = np.asarray(load_labels(out, like=vol).metadata["seeds"])
    assert (seeds[cut] == cut_marker(5)).all()


def test_islands_drops_the_marks_of_an_object_it_removes(tmp_path, capsys):
    from tagcast.io import load_labels

    image, vol, seg, cut = _with_a_cut(tmp_path, of=1)
    out = tmp_path / "islands.seg.nrrd"
    assert main(["islands", str(seg), "--min-voxels", "100000", "-o", str(out)]) == 0   # 1 goes
    lv = load_labels(out, like=vol)
    assert not (lv.original() == 1).any()
    assert not (np.asarray(lv.metadata["seeds"]) < -1).any()
