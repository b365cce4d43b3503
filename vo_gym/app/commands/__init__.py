"""Subcommands of ``vo-gym``: one module each, exposing ``register(subparsers)``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable


def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    run: Callable[[argparse.Namespace], int],
    *,
    help: str,
    description: str,
) -> argparse.ArgumentParser:
    """Add ``vo-gym NAME`` to ``sub``: ``help`` is its line in ``vo-gym -h``, ``description`` heads its own
    ``-h``, and the parsed arguments go to ``run`` (which returns the exit code). Returns its parser."""
    p = sub.add_parser(name, help=help, description=description)
    p.set_defaults(func=run)
    return p


def add_trust_pickle_argument(p: argparse.ArgumentParser, what: str) -> None:
    """``--trust-pickle`` (``vo-gym train`` and ``evaluate``): allow ``what``, which unpickles SB3 files."""
    p.add_argument(
        "--trust-pickle",
        action="store_true",
        help=f"{what}, which unpickles the files and so runs any code they hold (only for runs of your own)",
    )


def add_json_argument(
    p: argparse.ArgumentParser | argparse._ArgumentGroup, what: str = "one JSON object"
) -> None:
    """``--json``: print ``what`` (the result as one JSON object) instead of the text."""
    p.add_argument("--json", action="store_true", help=f"print {what}")


def add_overwrite_argument(p: argparse.ArgumentParser, what: str = "the files it writes") -> None:
    """``--overwrite``: a command never replaces a file it did not write unless told to
    (:func:`vo_gym.core.io.check_new_files`); ``what`` names the files in the help."""
    p.add_argument(
        "--overwrite",
        action="store_true",
        help=f"replace {what} if they exist (by default an existing file is refused)",
    )


def add_progress_argument(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--progress`` / ``--no-progress``: a progress bar on stderr, by default when stderr is a terminal
    (see :func:`progress_from_args`)."""
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar on stderr (default: when stderr is a terminal)",
    )


def progress_from_args(args: argparse.Namespace) -> bool:
    """The one rule of every command: a progress bar when asked (``--progress``), none when told
    (``--no-progress``), and by default one exactly when stderr is a terminal (never in a pipe, a log
    file or CI)."""
    flag = getattr(args, "progress", None)
    if flag is None:
        return bool(getattr(sys.stderr, "isatty", lambda: False)())
    return bool(flag)


def same_named(args: argparse.Namespace, *names: str) -> dict[str, object]:
    """The options ``names`` of ``args`` as keyword arguments of a library call that takes them under the
    same names (``--scenario-seed`` as ``scenario_seed=``)."""
    return {name: getattr(args, name) for name in names}
