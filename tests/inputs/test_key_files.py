"""A run key file is read only if it is one, private, and written without following a link."""

import os
import stat

import pytest

from lss_core.auth import RunKey
from lss_core.errors import InputError


def test_a_written_key_reads_back(tmp_path):
    key = RunKey.generate()
    path = key.write(tmp_path / "run.key")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert RunKey.from_file(path).mac_of(b"x") == key.mac_of(b"x")


def test_a_key_readable_by_others_is_refused(tmp_path):
    path = RunKey.generate().write(tmp_path / "run.key")
    path.chmod(0o644)
    with pytest.raises(InputError, match="chmod 600"):
        RunKey.from_file(path)


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "directory"])
def test_a_key_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path, special):
    if special == "fifo":
        path = tmp_path / "key.fifo"
        os.mkfifo(path)  # opening it would block until a writer comes
    elif special == "directory":
        path = tmp_path
    else:
        path = special
    with pytest.raises(InputError, match="not a regular file"):
        RunKey.from_file(path)


def test_a_key_in_a_missing_directory_is_refused_naming_it(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        RunKey.from_file(tmp_path / "nowhere" / "run.key")
    with pytest.raises(InputError, match="cannot be written"):
        RunKey.generate().write(tmp_path / "nowhere" / "run.key")


def test_a_symlinked_key_path_is_not_followed_when_writing(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    link = tmp_path / "run.key"
    link.symlink_to(target)
    with pytest.raises(InputError, match="symbolic link"):
        RunKey.generate().write(link)
    assert target.read_text() == "keep me\n"


def test_lss_control_names_a_bad_key_file(tmp_path, capsys):
    from lss_cli.main import main

    path = RunKey.generate().write(tmp_path / "run.key")
    path.chmod(0o640)
    assert main(["control", "pause", "--key", str(path)]) == 2
    assert "chmod 600" in capsys.readouterr().err
