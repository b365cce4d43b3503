"""The check of a user's mistake at the command line, shared by the tests of the CLI's errors."""

from __future__ import annotations

from vo_gym.app.cli import main


def _failing(capsys, argv: list[str], match: str, code: int | None) -> tuple[str, str]:
    """Run ``vo-gym ARGV``: a non-zero exit (``code`` if given) and exactly one line on stderr,
    ``vo-gym COMMAND: error: ...`` containing ``match``, never a traceback. Returns stdout and that line."""
    rc = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc != 0 and (code is None or rc == code), (argv, rc, out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"vo-gym {argv[0]}: error: "), lines[0]
    assert match in lines[0], (match, lines[0])
    return out, lines[0]


def fails(capsys, argv: list[str], match: str, code: int | None = None) -> str:
    """:func:`_failing`; returns what was printed on stdout."""
    return _failing(capsys, argv, match, code)[0]


def error_line(capsys, argv: list[str], match: str, code: int | None = None) -> str:
    """:func:`_failing`; returns the error line."""
    return _failing(capsys, argv, match, code)[1]
