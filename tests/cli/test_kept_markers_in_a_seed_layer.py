"""A viewer segmentation whose seed layer marks voxels added to an object since its Accept
(``.seg.nrrd`` segments "… added", ``TagcastSeedsFor:kept-for-V``; the viewer's
:mod:`tagcast.viewer.editor.cuts`): ``tagcast grow`` keeps them that object — no seeds, no object
grows into them — and keeps the marks in the seed layer it writes; ``tagcast relabel`` moves
them with their object."""

import numpy as np
from tagcast.cli.main import main
from tagcast.io.seed_codes import kept_marker

from tests.cli.test_grow_seeds_from_a_viewer_segmentation import viewer_segmentation


def _with_an_addition(tmp_path, to=1):
    """The viewer segmentation of the grow tests, with a block of B's square (x 19..21) marked
    as added to object ``to`` — a correction the grow from the seeds alone would not give."""
    from tagcast.io import load_labels, write_labels

    image, vol, seg = viewer_segmentation(tmp_path)
    lv = load_labels(seg, like=vol)
    seeds = np.asarray(lv.metadata["seeds"]).copy()
    added = np.zeros(seeds.shape, bool)
    added[19:22, 14:22, :] = True
    added &= seeds == 0
    seeds[added] = kept_marker(to)
    out = tmp_path / "added.seg.nrrd"
    write_labels(lv, out, like=vol, seeds=seeds)
    return image, vol, out, added


def test_grow_keeps_the_added_voxels_their_object_and_the_marks(tmp_path):
    from tagcast.io import load_labels

    image, vol, seg, added = _with_an_addition(tmp_path)
    out = tmp_path / "grown.seg.nrrd"
    assert main(["grow", str(image), "--seeds", str(seg), "-o", str(out)]) == 0
    grown = load_labels(out, like=vol)
    lab = grown.original()
    assert (lab[added] == 1).all()                        # out of the grow, then object 1
    assert (lab[14:19, 14:22, :] == 2).mean() > 0.9       # the rest of B grew as before
    assert (np.asarray(grown.metadata["seeds"])[added] == kept_marker(1)).all()


def test_relabel_moves_the_marks_with_their_object(tmp_path):
    from tagcast.io import load_labels

    image, vol, seg, added = _with_an_addition(tmp_path)
    out = tmp_path / "relabelled.seg.nrrd"
    assert main(["relabel", str(seg), "--map", "1:5", "-o", str(out)]) == 0
    seeds = np.asarray(load_labels(out, like=vol).metadata["seeds"])
    assert (seeds[added] == kept_marker(5)).all()
