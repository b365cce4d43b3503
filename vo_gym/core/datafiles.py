"""Reading data files (JSON, TOML, YAML) in bounded memory and time, with one-line errors.

Every file vo-gym reads as data goes through here: scenario files (``.json``, ``.toml``), a ROS map's
``.yaml``, the run configurations of ``vo-gym train`` and their ``--set`` values, a policy file's
metadata. What a hostile or broken file can do to a parser is refused up front, as a one-line
``ValueError`` naming the file:

- a file larger than :data:`MAX_FILE_BYTES` is not read (it is read in one piece, so its size is its
  memory);
- a document nested deeper than :data:`MAX_DEPTH` lists and tables (the parsers recurse, and so do the
  checks that read the result: ``[[[[...]]]]`` ends in a ``RecursionError``), a YAML document that refers
  to itself (``&a [*a]``), and one of more than :data:`MAX_VALUES` values once YAML's aliases are
  expanded (a few lines of aliases can stand for a billion values) are refused;
- an integer beyond Python's digit limit (``sys.get_int_max_str_digits()``), invalid UTF-8 and every
  syntax error are the parser's one-line message, with the file's name.

Numbers too large for a float (``1`` followed by 400 zeros) are read as Python integers; the checks of
the values (:func:`vo_gym.core.config.check_real`) refuse them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "read_bytes",
    "parse",
    "check_structure",
    "load",
    "FORMATS",
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_VALUES",
]

#: The formats :func:`parse` reads.
FORMATS = ("json", "toml", "yaml")
#: The largest data file read (bytes): 16 MiB, a scenario of the most obstacles
#: (:data:`vo_gym.core.generators.MAX_OBSTACLES`) takes under 200 kB.
MAX_FILE_BYTES: int = 16 * 2**20
#: The deepest nesting of lists and tables in a document.
MAX_DEPTH: int = 64
#: The most values (scalars, lists and tables, with YAML's aliases expanded) of a document.
MAX_VALUES: int = 1_000_000


def read_bytes(path: str | Path, what: str = "file", max_bytes: int | None = None) -> bytes:
    """The bytes of ``path``, refused (one line) beyond ``max_bytes`` (default :data:`MAX_FILE_BYTES`)
    before more than that is read. ``what`` names the file in messages (``"scenario file"``)."""
    cap = MAX_FILE_BYTES if max_bytes is None else int(max_bytes)
    p = Path(path)
    try:
        with p.open("rb") as fh:
            data = fh.read(cap + 1)
    except IsADirectoryError:
        raise ValueError(f"{what} {str(p)!r} is a directory, expected a file") from None
    except FileNotFoundError:
        raise ValueError(f"{what} {str(p)!r} does not exist") from None
    except OSError as exc:
        raise ValueError(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    if len(data) > cap:
        raise ValueError(
            f"{what} {str(p)!r} is larger than {cap} bytes (vo_gym.core.datafiles.MAX_FILE_BYTES); to read "
            "it, raise vo_gym.core.datafiles.MAX_FILE_BYTES"
        )
    return data


def _first_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def parse(text: str | bytes, fmt: str, where: str = "document") -> Any:
    """``text`` parsed as ``fmt`` (``json``, ``toml``: a table, or ``yaml``: PyYAML's ``safe_load``, which
    builds plain data only), then checked by :func:`check_structure`. Any failure is a one-line
    ``ValueError`` that starts with ``where`` (``"scenario file 'a.json'"``)."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    try:
        s = text.decode("utf-8") if isinstance(text, (bytes, bytearray)) else str(text)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where} is not UTF-8 text: {_first_line(exc)}") from None
    if fmt == "yaml":
        import yaml

        errors: tuple[type[BaseException], ...] = (yaml.YAMLError,)
    elif fmt == "toml":
        errors = (tomllib.TOMLDecodeError,)
    else:
        errors = (json.JSONDecodeError,)
    try:
        if fmt == "json":
            data = json.loads(s)
        elif fmt == "toml":
            data = tomllib.loads(s)
        else:
            data = yaml.safe_load(s)
    except errors as exc:
        raise ValueError(f"{where} is malformed {fmt.upper()}: {_yaml_problem(exc)}") from None
    except RecursionError:
        raise ValueError(
            f"{where} is malformed: it is nested too deeply to be read (vo-gym reads at most {MAX_DEPTH} "
            "levels of lists and tables)"
        ) from None
    except (ValueError, OverflowError, TypeError) as exc:  # e.g. an integer beyond Python's digit limit
        raise ValueError(f"{where} is malformed {fmt.upper()}: {_first_line(exc)}") from None
    check_structure(data, where)
    return data


def _yaml_problem(exc: BaseException) -> str:
    """A parser's error in one line: YAML's problem and where it is, or the message."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return _first_line(exc)


def check_structure(
    data: Any, where: str = "document", *, max_depth: int | None = None, max_values: int | None = None
) -> None:
    """Refuse (one line) a document nested deeper than ``max_depth`` (default :data:`MAX_DEPTH`), one that
    contains itself, or one of more than ``max_values`` values (default :data:`MAX_VALUES`) counted with
    shared parts (YAML's aliases) once per use. Walks the document without recursion, each list or table
    once."""
    depth_cap = MAX_DEPTH if max_depth is None else int(max_depth)
    size_cap = MAX_VALUES if max_values is None else int(max_values)
    if not isinstance(data, (list, tuple, dict)):
        return
    memo: dict[int, tuple[int, int]] = {}  # id -> (depth, values) of a finished container
    open_: set[int] = set()  # the containers being walked (an ancestor met again is a cycle)
    stack: list[tuple[Any, bool]] = [(data, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        kids = list(node.values()) if isinstance(node, dict) else node
        if done:
            open_.discard(key)
            depth, size = 1, 1 + (len(node) if isinstance(node, dict) else 0)  # (a table's keys count)
            for c in kids:
                if isinstance(c, (list, tuple, dict)):
                    d, n = memo[id(c)]
                    depth = max(depth, d + 1)
                    size += n
                else:
                    size += 1
            if depth > depth_cap:
                raise ValueError(
                    f"{where} is nested more than {depth_cap} levels deep (vo_gym.core.datafiles.MAX_DEPTH)"
                )
            if size > size_cap:
                raise ValueError(
                    f"{where} holds more than {size_cap} values, the cap of vo_gym.core.datafiles.MAX_VALUES "
                    "(numbers, strings, lists and tables; a YAML alias counts as its copy); to go beyond, "
                    "raise it"
                )
            memo[key] = (depth, size)
            continue
        if key in memo:
            continue
        if key in open_:
            raise ValueError(f"{where} refers to itself (a YAML alias inside its own anchor)")
        if len(open_) >= depth_cap:
            raise ValueError(
                f"{where} is nested more than {depth_cap} levels deep (vo_gym.core.datafiles.MAX_DEPTH)"
            )
        open_.add(key)
        stack.append((node, True))
        for c in kids:
            if isinstance(c, (list, tuple, dict)) and id(c) not in memo:
                stack.append((c, False))


def load(path: str | Path, fmt: str | None = None, what: str = "file", max_bytes: int | None = None) -> Any:
    """:func:`read_bytes` then :func:`parse` of a file; ``fmt`` defaults to its suffix (``.json``,
    ``.toml``, ``.yaml``/``.yml``)."""
    p = Path(path)
    if fmt is None:
        fmt = {".json": "json", ".toml": "toml", ".yaml": "yaml", ".yml": "yaml"}.get(p.suffix.lower())
        if fmt is None:
            raise ValueError(f"{what} {str(p)!r}: expected a .json, .toml or .yaml file, got {p.suffix!r}")
    return parse(read_bytes(p, what, max_bytes), fmt, f"{what} {str(p)!r}")
