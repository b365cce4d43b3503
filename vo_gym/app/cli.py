"""The ``vo-gym`` command line. Each subcommand lives in its own module of :mod:`vo_gym.app.commands`
and exposes ``register(subparsers)``, which adds its parser and sets ``func`` to the handler."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from vo_gym import __version__
from vo_gym.core.extras import MissingExtraError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vo-gym",
        description="Artificial potential fields with a virtual obstacle: tune, play, reproduce the paper.",
    )
    parser.add_argument("--version", action="version", version=f"vo-gym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from vo_gym.app import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except MissingExtraError as exc:
        print(f"vo-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"vo-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vo-gym {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
