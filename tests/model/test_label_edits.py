"""Label edits as pure functions on arrays: brush footprints in mm, masking rules, intensity
range, islands, merge/relabel — each checked on the voxels and on the box it reports."""

import itertools

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.model import label_edits as le


def _ball(shape, centre, r):
    g = np.ogrid[tuple(slice(0, n) for n in shape)]
    return sum((a - c) ** 2 for a, c in zip(g, centre)) <= r * r


# ---- brush --------------------------------------------------------------------------------------
def test_sphere_radius_is_in_millimetres_through_the_spacing():
    b = le.brush_mask((40, 40, 40), (20, 20, 20), radius_mm=6.0, spacing=(1.0, 2.0, 3.0))
    ext = [s.stop - s.start for s in b.box]
    assert ext == [13, 7, 5]                      # ±6, ±3, ±2 voxels
    full = np.zeros((40, 40, 40), bool)
    full[b.box] = b.mask
    i, j, k = np.nonzero(full)
    d = np.sqrt(((i - 20) * 1.0) ** 2 + ((j - 20) * 2.0) ** 2 + ((k - 20) * 3.0) ** 2)
    assert d.max() <= 6.0
    # every voxel within 6 mm is inside
    g = np.indices((40, 40, 40))
    dd = np.sqrt(((g[0] - 20) * 1.0) ** 2 + ((g[1] - 20) * 2.0) ** 2 + ((g[2] - 20) * 3.0) ** 2)
    assert full.sum() == int((dd <= 6.0).sum())


def test_disc_is_one_voxel_thick_in_the_slice_plane():
    b = le.brush_mask((30, 30, 30), (10, 12, 14), radius_mm=4.0, spacing=(1, 1, 1), plane_axis=2)
    assert b.box[2] == slice(14, 15)
    assert b.mask.shape[2] == 1 and b.mask[:, :, 0].sum() == int(_ball((9, 9), (4, 4), 4).sum())


def test_brush_is_clipped_at_the_border_and_never_empty():
    b = le.brush_mask((10, 10, 10), (0, 0, 9), radius_mm=3.0, spacing=(1, 1, 1))
    assert b.box == (slice(0, 4), slice(0, 4), slice(6, 10))
    tiny = le.brush_mask((10, 10, 10), (5, 5, 5), radius_mm=0.1, spacing=(3, 3, 3))
    assert tiny.mask.sum() == 1


@pytest.mark.parametrize("bad", [{"radius_mm": -1}, {"radius_mm": float("nan")},
                                 {"centre": (10, 0, 0)}, {"spacing": (1, 0, 1)}])
def test_bad_brushes_are_one_line_errors(bad):
    kw = {"shape": (10, 10, 10), "centre": (5, 5, 5), "radius_mm": 2.0, "spacing": (1, 1, 1)}
    kw.update(bad)
    with pytest.raises(TagcastError) as err:
        le.brush_mask(kw.pop("shape"), kw.pop("centre"), **kw)
    assert "\n" not in str(err.value)


def _scene():
    lab = np.zeros((20, 20, 20), np.uint8)
    lab[:10] = 1                                 # object 1 fills the left half
    lab[12:16, 5:15, 5:15] = 2
    img = np.zeros(lab.shape, np.float32)
    img[:, :10] = 100.0                          # bright in the front half
    return lab, img


def test_paint_everywhere_overwrites_and_reports_the_changed_box():
    lab, _ = _scene()
    b = le.brush_mask(lab.shape, (10, 10, 10), radius_mm=3, spacing=(1, 1, 1))
    before = lab.copy()
    ch = le.paint(lab, b, 5)
    assert (lab[b.box][b.mask] == 5).all()
    diff = before != lab
    assert le.bbox(diff) == ch.box and ch.voxels == int(diff.sum())
    assert (ch.before == before[ch.box]).all() and (ch.after == lab[ch.box]).all()


def test_paint_only_where_empty_keeps_objects():
    lab, _ = _scene()
    b = le.brush_mask(lab.shape, (10, 10, 10), radius_mm=4, spacing=(1, 1, 1))
    le.paint(lab, b, 5, rule="empty")
    assert (lab[:10] == 1).all() and (lab == 5).sum() > 0
    assert not ((lab == 5) & (_scene()[0] != 0)).any()


def test_paint_only_over_a_chosen_object():
    lab, _ = _scene()
    b = le.brush_mask(lab.shape, (10, 10, 10), radius_mm=4, spacing=(1, 1, 1))
    le.paint(lab, b, 5, rule="over", over=1)
    was = _scene()[0]
    assert ((lab == 5) <= (was == 1)).all() and (lab == 5).any()
    assert (lab[was == 0] == 0).all()


def test_intensity_range_limits_the_brush():
    lab, img = _scene()
    lab[:] = 0
    b = le.brush_mask(lab.shape, (10, 10, 10), radius_mm=5, spacing=(1, 1, 1))
    le.paint(lab, b, 3, image=img, intensity_range=(50, 150))
    painted = lab == 3
    assert painted.any() and (img[painted] == 100).all()
    with pytest.raises(TagcastError, match="low end"):
        le.paint(lab, b, 3, image=img, intensity_range=(150, 50))


def test_erase_is_painting_zero_and_can_spare_other_objects():
    lab, _ = _scene()
    b = le.brush_mask(lab.shape, (11, 10, 10), radius_mm=3, spacing=(1, 1, 1))
    le.paint(lab, b, 0, erase_only=2)
    assert (lab[:10] == 1).all()                   # object 1 under the brush stays
    assert ((lab == 2).sum()) < (_scene()[0] == 2).sum()


def test_a_dab_that_changes_nothing_returns_none():
    lab = np.zeros((8, 8, 8), np.uint8)
    b = le.brush_mask(lab.shape, (4, 4, 4), radius_mm=2, spacing=(1, 1, 1))
    assert le.paint(lab, b, 0) is None


def test_stroke_points_are_continuous():
    pts = le.stroke_points((0, 0, 0), (7, 3, 0))
    assert pts[0] == (0, 0, 0) and pts[-1] == (7, 3, 0) and len(pts) == 8
    assert all(max(abs(a - b) for a, b in zip(p, q)) == 1 for p, q in itertools.pairwise(pts))


# ---- islands ------------------------------------------------------------------------------------
def _pieces(ndim=3):
    shape = (30,) * ndim
    lab = np.zeros(shape, np.uint16)
    lab[_ball(shape, (8,) * ndim, 5)] = 4           # big piece
    lab[_ball(shape, (22,) * ndim, 3)] = 4          # middle piece
    corner = (27,) + (2,) * (ndim - 1)
    lab[corner] = 4                                 # one voxel
    lab[(28,) + (3,) * (ndim - 1)] = 4              # touches it by a corner only
    return lab


@pytest.mark.parametrize("ndim", [2, 3])
def test_islands_sizes_largest_first_and_connectivity(ndim):
    lab = _pieces(ndim)
    _, _, s6 = le.islands(lab, 4, connectivity=6)
    _, _, s26 = le.islands(lab, 4, connectivity=26)
    assert list(s6[2:]) == [1, 1] and len(s6) == 4       # corner neighbours are separate
    assert list(s26[2:]) == [2] and len(s26) == 3         # …and one piece with 26-connectivity
    assert s6[0] > s6[1] > 1


def test_keep_largest_removes_the_other_pieces():
    lab = _pieces()
    big = le.islands(lab, 4)[2][0]
    ch = le.keep_largest_island(lab, 4)
    assert (lab == 4).sum() == big and ch is not None
    assert le.keep_largest_island(lab, 4) is None         # one piece left: nothing to do


def test_remove_small_drops_pieces_under_n():
    lab = _pieces()
    sizes = le.islands(lab, 4)[2]
    le.remove_small_islands(lab, 4, 10)
    assert (lab == 4).sum() == sizes[0] + sizes[1]


def test_split_gives_new_values_largest_first_and_drops_small():
    lab = _pieces()
    sizes = le.islands(lab, 4, connectivity=6)[2]
    _, made = le.split_islands(lab, 4, [9, 10, 11], min_voxels=2, connectivity=6)
    assert (lab == 4).sum() == sizes[0]
    assert made == [(9, int(sizes[1]))]
    assert (lab == 9).sum() == sizes[1] and not (lab == 10).any()
    assert (lab != 0).sum() == sizes[0] + sizes[1]
    with pytest.raises(TagcastError, match="not enough new label values"):
        le.split_islands(_pieces(), 4, [], min_voxels=0)


def test_keep_or_remove_the_island_under_a_voxel():
    lab = _pieces()
    sizes = le.islands(lab, 4)[2]
    le.remove_island_at(lab, (22, 22, 22))
    assert (lab == 4).sum() == sizes[0] + 2
    lab = _pieces()
    le.keep_island_at(lab, (22, 22, 22))
    assert (lab == 4).sum() == sizes[1] and lab[22, 22, 22] == 4
    assert le.keep_island_at(lab, (0, 0, 29)) is None     # background: nothing


def test_island_functions_only_touch_that_object():
    lab = _pieces()
    lab[0:3, 20:30, 20:30] = 7
    lab[5, 25, 25] = 7
    le.remove_small_islands(lab, 4, 1000)
    assert (lab == 7).sum() == 3 * 10 * 10 + 1 and not (lab == 4).any()


def test_bad_connectivity_and_sizes_are_clean_errors():
    lab = _pieces()
    with pytest.raises(TagcastError, match="connectivity"):
        le.islands(lab, 4, connectivity=18)
    with pytest.raises(TagcastError, match="minimum island size"):
        le.remove_small_islands(lab, 4, -1)


# ---- merge / relabel ----------------------------------------------------------------------------
def test_relabel_merges_and_deletes_in_one_pass():
    lab, _ = _scene()
    lab[0, 0, 0] = 3
    ch = le.relabel(lab, {3: 1, 2: 0})
    assert set(np.unique(lab)) == {0, 1}
    assert ch.box == (slice(0, 16), slice(0, 15), slice(0, 15))


def test_relabel_swaps_values_without_chaining():
    lab = np.array([[1, 2], [2, 1]], np.uint8)
    le.relabel(lab, {1: 2, 2: 1})
    assert lab.tolist() == [[2, 1], [1, 2]]


def test_merge_and_value_range_checks():
    lab, _ = _scene()
    le.merge(lab, [1, 2], 1)
    assert set(np.unique(lab)) == {0, 1}
    with pytest.raises(TagcastError, match="does not fit"):
        le.relabel(lab, {1: 300})


@pytest.mark.parametrize("text,msg", [("", "empty"), ("3", "OLD:NEW"), ("a:1", "OLD:NEW"),
                                      ("1:2,1:3", "twice"), ("1:2:3", "OLD:NEW")])
def test_parse_map_errors(text, msg):
    with pytest.raises(TagcastError, match=msg):
        le.parse_map(text)


def test_parse_map():
    assert le.parse_map("3:1, 4:0,-2:5") == {3: 1, 4: 0, -2: 5}


def test_the_docstring_examples_run():
    import doctest

    result = doctest.testmod(le, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 4 and result.failed == 0


def test_islands_default_to_26_neighbours_as_grow_from_seeds_floods():
    """A grown organ's voxels that touch it by an edge or a corner are part of it (the grow is
    26-connected): by default they are not pieces of their own."""
    lab = _pieces()
    assert len(le.islands(lab, 4)[2]) == 3                  # the corner pair is one piece
    assert len(le.islands(lab, 4, connectivity=6)[2]) == 4
    assert le.DEFAULT_CONNECTIVITY == 26
