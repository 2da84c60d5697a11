"""Tests never write the user's recent-files list (WALK9, session 12).

The CT walk's File tab listed ``zoomcache0/img.ome.zarr``, ``statsbricks0/img.ome.zarr`` and
``p.tagcast.json`` under *recent files*: pytest runs had written their temporary files into the
user's own ``~/.config/tagcast/recent.json`` (it held ``/tmp/pytest-of-root/...`` paths), because
only some viewer tests set ``XDG_CONFIG_HOME``.  The conftest now gives every test its own.
"""
import os
from pathlib import Path

from tagcast.model.state import RecentFiles, config_dir


def _users_recent() -> Path:
    """The recent-files list of the user running the tests (their home, not the test's)."""
    return Path(os.path.expanduser("~")) / ".config" / "tagcast" / "recent.json"


def _bytes(path: Path):
    return path.read_bytes() if path.exists() else None


def test_the_config_folder_of_a_test_is_its_own(tmp_path):
    assert config_dir().is_relative_to(tmp_path)


def test_a_file_opened_in_a_test_is_not_added_to_the_users_recent_files(tmp_path):
    before = _bytes(_users_recent())
    image = tmp_path / "walk12-image.nii.gz"
    image.write_bytes(b"")
    listed = RecentFiles().add(str(image))          # what the viewer does when a file opens
    assert listed[0] == str(image)
    assert _bytes(_users_recent()) == before
    assert RecentFiles().load()[0] == str(image)     # kept, in the test's own folder
