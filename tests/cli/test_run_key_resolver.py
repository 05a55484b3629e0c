"""Commands that talk to a run find its key one way (lss_cli.common.resolve_run_key) and say which file
they used; a refusal is one line with one prefix (issue 22 item 7)."""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import pytest

from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.errors import InputError


def _args(key=None):
    return argparse.Namespace(key=key)


def test_key_option_names_a_file(tmp_path, monkeypatch):
    from lss_cli.common import resolve_run_key

    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    path = RunKey.generate().write(tmp_path / "run.key")
    found = resolve_run_key(_args(str(path)))
    assert found.path == path.resolve() and found.source == "--key" and found.key is not None


def test_key_option_may_name_the_run_directory(tmp_path, monkeypatch):
    from lss_cli.common import resolve_run_key

    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    path = RunKey.generate().write(tmp_path / "run.key")
    found = resolve_run_key(_args(str(tmp_path)))
    assert found.path == path.resolve() and found.source == "--key"


def test_a_run_directory_without_a_key_is_refused_naming_it(tmp_path):
    from lss_cli.common import resolve_run_key

    with pytest.raises(InputError, match=r"run\.key"):
        resolve_run_key(_args(str(tmp_path)))


def test_the_environment_names_the_key_when_no_option_does(tmp_path, monkeypatch):
    from lss_cli.common import resolve_run_key

    path = RunKey.generate().write(tmp_path / "run.key")
    monkeypatch.setenv(KEY_FILE_ENV, str(path))
    found = resolve_run_key(_args())
    assert found.path == path.resolve() and found.source == f"${KEY_FILE_ENV}"


def test_no_key_anywhere_is_said_with_where_to_find_it(monkeypatch):
    from lss_cli.common import resolve_run_key

    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    found = resolve_run_key(_args())
    assert found.key is None and found.path is None
    assert "DIR/run.key" in found.describe() and KEY_FILE_ENV in found.describe()


def _switch(monkeypatch, message, ok=False, key=None):
    """lss controller switch with the call answered by ``message`` (no graph)."""
    from lss_cli import controller, main

    monkeypatch.setattr(controller, "cli_node", lambda args, name: (None, SimpleNamespace(destroy_node=lambda: None)))
    monkeypatch.setattr(
        controller,
        "signed_call",
        lambda *a, **k: (True, SimpleNamespace(ok=ok, message=message, effective_step=7)),
    )
    monkeypatch.setattr(controller, "_shutdown", lambda ctx: None)
    argv = ["controller", "switch", "3", "lqr"] + (["--key", key] if key else [])
    return main.main(argv)


def test_a_refused_switch_says_refused_once_and_where_the_key_is(monkeypatch, capsys):
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    code = _switch(monkeypatch, "refused: the request is not signed with the run's key")
    out = capsys.readouterr()
    text = out.out + out.err
    assert code == 1
    assert "refused: refused" not in text
    assert text.count("refused:") == 1
    assert "DIR/run.key" in text and KEY_FILE_ENV in text  # where the key is


def test_a_switch_says_which_key_it_signed_with(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    path = RunKey.generate().write(tmp_path / "run.key")
    code = _switch(monkeypatch, "controller 3: lqr from step 7", ok=True, key=str(tmp_path))
    out = capsys.readouterr()
    assert code == 0
    assert str(path.resolve()) in out.err and "--key" in out.err
    assert out.out.strip() == "ok: controller 3: lqr from step 7 (effective step 7)"
