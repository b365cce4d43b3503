"""Subcommands of ``vo-gym``: one module each, exposing ``register(subparsers)``."""
