"""What the reader noticed about a scan reaches the viewer's user (WALK5, session 8).

A DICOM series with a missing slice is resampled onto an even step and one slice is a linear
interpolation (``metadata['warnings']``); ``tagcast info`` / ``grow`` / ``segment`` say so, but
``tagcast view`` of the same folder said nothing: no line on stderr, an empty status line.  The
same for opening it from the File tab."""

from __future__ import annotations

from tagcast.cli.commands import view as view_cmd
from tagcast.cli.main import main
from tagcast.model.state import ViewerState
from tests.io.test_io_samples import coronal_geometry, write_dicom_series

INTERPOLATED = "1 slice of 8 is a linear interpolation"


def _missing_slice_series(tmp_path):
    folder = tmp_path / "series"
    write_dicom_series(folder, coronal_geometry(n_slices=8), slices=[0, 1, 2, 4, 5, 6, 7])
    return folder


def test_tagcast_view_says_the_interpolated_slice_on_stderr_and_in_the_status_line(
        tmp_path, capsys, monkeypatch):
    seen = {}

    class _Host:                       # no window: the state as the viewer would start with it
        simulate_drag = None

        def run(self, *args):
            return 0

    def window(state, size, scripted):
        seen["state"] = state
        return _Host()

    monkeypatch.setattr(view_cmd, "_window", window)
    assert main(["view", str(_missing_slice_series(tmp_path)), "--frames", "1"]) == 0
    err = capsys.readouterr().err
    assert "tagcast: warning:" in err and INTERPOLATED in err
    assert INTERPOLATED in seen["state"].status


def test_opening_the_series_from_the_file_tab_says_it_in_the_status_line(tmp_path, monkeypatch):
    from tagcast.viewer import loading

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))   # the recent-files list
    st = ViewerState()
    job = loading.start_load(st, "volume", str(_missing_slice_series(tmp_path)))
    assert job.wait(60) and job.result is not None
    assert loading.apply_loaded(st, job)
    assert INTERPOLATED in st.status
