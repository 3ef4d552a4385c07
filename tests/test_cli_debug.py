"""The command line's error policy around a bug: one line by default, the traceback with
``--debug`` or ``QUARTERCAR_DEBUG=1``; and a parser that loads no heavy library."""

import subprocess
import sys

import pytest

from quartercar_mj.app import cli
from quartercar_mj.app.commands import check

BUG = "a bug planted by the test"


@pytest.fixture
def buggy_check(monkeypatch):
    """``quartercar check`` raising an unexpected exception (what a bug in a handler does)."""

    def handle(args):
        raise RuntimeError(BUG)

    monkeypatch.setattr(check, "handle", handle)
    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)


def test_internal_error_is_one_line_without_debug(buggy_check, capsys):
    assert cli.main(["check", "anything"]) == cli.EXIT_ENVIRONMENT
    err = capsys.readouterr().err
    assert err == f"quartercar: error: {cli.INTERNAL_ERROR} RuntimeError: {BUG}\n"


@pytest.mark.parametrize("value", ["0", ""])
def test_debug_variable_off_values_keep_one_line(buggy_check, capsys, monkeypatch, value):
    monkeypatch.setenv(cli.DEBUG_ENV, value)
    assert cli.main(["check", "anything"]) == cli.EXIT_ENVIRONMENT
    assert "Traceback" not in capsys.readouterr().err


def _assert_traceback(err: str) -> None:
    lines = err.splitlines()
    assert lines[0] == "Traceback (most recent call last):"
    assert f"RuntimeError: {BUG}" in lines
    assert any("test_cli_debug.py" in line for line in lines)  # where it was raised
    # The one-line summary still ends the output, for scripts that read the last line.
    assert lines[-1] == f"quartercar: error: {cli.INTERNAL_ERROR} RuntimeError: {BUG}"


def test_debug_flag_prints_the_traceback(buggy_check, capsys):
    assert cli.main(["--debug", "check", "anything"]) == cli.EXIT_ENVIRONMENT
    _assert_traceback(capsys.readouterr().err)


def test_debug_variable_prints_the_traceback(buggy_check, capsys, monkeypatch):
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    assert cli.main(["check", "anything"]) == cli.EXIT_ENVIRONMENT
    _assert_traceback(capsys.readouterr().err)


@pytest.mark.parametrize("debug", [["--debug"], []])
def test_bad_input_stays_one_line_with_debug(tmp_path, capsys, monkeypatch, debug):
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    assert cli.main([*debug, "check", str(tmp_path / "missing")]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("quartercar: error: ") and err.count("\n") == 1, err


def test_parser_loads_no_heavy_library():
    """Building every command's parser (``quartercar CMD --help``) imports none of the
    libraries the commands run on: each module loads them inside its handler."""
    code = (
        "import sys; from quartercar_mj.app.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('numpy', 'mujoco', 'matplotlib', 'rerun', 'scipy', 'quartercar_mj.sim') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
