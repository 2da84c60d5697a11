"""Saving a scene from a view that holds a coarser level of its OME-Zarr image: refused in one
line that says why and what to do — with the GPU budget level 0 needs, which then works.  The
line used to end 'or save the labels (.seg.nrrd) instead': labels saved from that view are on
the coarse grid, and 'tagcast view IMAGE --labels' refused them ('labels grid does not match').
And a killed save's leftover, removed on opening, is said in the status line."""

from __future__ import annotations

import re

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer.actions import scene as scene_actions  # noqa: E402
from tagcast.viewer.actions.scene_file import save_scene, show_scene  # noqa: E402

from tests.cli.test_scene_leftovers import _killed_states  # noqa: E402
from tests.cli.test_scene_pair import saved  # noqa: E402,F401 (fixture)

SHAPE = (128, 128, 96)


@pytest.fixture(autouse=True)
def _own_config(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))    # no user's recent files


@pytest.fixture(scope="module")
def zarr_image(tmp_path_factory):
    from tagcast.io.zarr_io import write_ome_zarr
    from tagcast.model.labels import labels_from_array
    from tagcast.model.volume import Volume

    x, y, z = np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij")
    lab = np.zeros(SHAPE, np.uint8)
    lab[30:90, 30:90, 20:70] = 3
    path = tmp_path_factory.mktemp("coarse") / "img.ome.zarr"
    write_ome_zarr(path, Volume((x + y + z).astype(np.int16), (1.0, 1.0, 1.0), np.eye(4),
                                path="ct.nii"),
                   labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1)), chunks=32, n_levels=3)
    return path


def _viewer(path, budget_mb):
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(path, budget_mb=budget_mb))
    return st


def test_a_coarse_view_says_the_budget_that_saves_the_scene(zarr_image, tmp_path):
    st = _viewer(zarr_image, 0.5)
    assert st.volume.data.shape == (32, 32, 24)                        # level 2
    with pytest.raises(TagcastError) as err:
        save_scene(st, tmp_path / "s")
    line = str(err.value)
    assert "\n" not in line and line.startswith(f"{zarr_image}: this view holds level 2 "
                                                "(32×32×24) of the 128×128×96 image")
    assert "save the labels" not in line and not list(tmp_path.iterdir())     # nothing written
    budget = float(re.search(r"--gpu-budget (\d+) or more", line).group(1))
    st = _viewer(zarr_image, budget)                                   # what the line says to do
    assert st.volume.data.shape == SHAPE
    written = save_scene(st, tmp_path / "s")
    from tagcast.scene_file import open_scene_file

    opened, _ = open_scene_file(written)
    assert opened.labels is not None and int((opened.labels.original() == 3).sum()) == 60 * 60 * 50


def test_opening_a_scene_says_it_removed_a_killed_saves_leftover(saved, monkeypatch, tmp_path_factory):
    from tagcast.scene_file import open_scene_file

    folder, vol = saved
    snap = _killed_states(folder, vol, monkeypatch, tmp_path_factory)["s.tagcast.json"]
    st = ViewerState()
    show_scene(st, *open_scene_file(snap / "s.tagcast.json"))
    assert "removed .s.pending.seg.nrrd" in st.status and "interrupted" in st.status, st.status
