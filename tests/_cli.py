"""The check of a user's mistake at the command line, shared by the tests of the CLI's errors."""

from __future__ import annotations

from vo_gym.app.cli import main


def fails(capsys, argv: list[str], match: str) -> str:
    """Run ``vo-gym ARGV``: a non-zero exit and exactly one line on stderr, ``vo-gym COMMAND: error: ...``
    containing ``match``, never a traceback. Returns what was printed on stdout."""
    rc = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc != 0, (argv, out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"vo-gym {argv[0]}: error: "), lines[0]
    assert match in lines[0], (match, lines[0])
    return out
