"""An unknown option after a command is reported against that command: `tagcast segment IN -o
OUT -k 5` said "(see 'tagcast --help')", whose page lists the commands but no options; now it
points at 'tagcast segment --help' and names the option it resembles (--k)."""

import pytest
from tagcast.cli.main import main


def test_an_unknown_option_names_the_commands_help_and_the_near_option(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["segment", str(tmp_path / "in.nii.gz"), "-o", str(tmp_path / "out.nii.gz"), "-k", "5"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: unrecognized arguments: -k 5")
    assert "see 'tagcast segment --help'" in err[0] and "--k" in err[0].split("-k 5", 1)[1], err
    assert not (tmp_path / "out.nii.gz").exists()


def test_an_unknown_option_before_the_command_is_one_line_too(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--bogus", "info"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: unrecognized arguments: --bogus")
