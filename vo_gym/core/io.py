"""Writing result files atomically: a temporary file in the same folder, flushed, then a rename.

A reader (or a run interrupted part way) sees either the old file or the new one, never half of it.
Every result file of the project (tables, figures, configurations, histories) goes through here.
"""

from __future__ import annotations

import glob
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO

__all__ = ["check_out", "check_writable", "write_atomic", "write_text_atomic", "remove_stale_temporaries"]


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def write_atomic(path: str | Path, content: Callable[[BinaryIO], None] | bytes | str) -> Path:
    """Write ``path`` atomically; ``content`` is text (UTF-8), bytes, or a function writing to a binary file.

    The parent folder is created if needed. A failure leaves the old file (if any) untouched and
    no temporary file behind.
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"path {str(p)!r} is a directory, expected a file name")
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the usual mode
        with os.fdopen(fd, "wb") as fh:
            if isinstance(content, str):
                fh.write(content.encode("utf-8"))
            elif isinstance(content, bytes):
                fh.write(content)
            else:
                content(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and exc.filename is None:  # a full disk: name the file being written
            exc.filename = str(p)
        raise
    return p


def check_out(out: str | Path, name: str = "--out") -> Path:
    """``out`` (an output path) as a ``Path``; an empty name is refused (``Path("")`` is the current
    directory, where ``--out ""`` would write), in one line naming ``name``."""
    if not isinstance(out, (str, os.PathLike)) or not str(os.fspath(out)).strip():
        raise ValueError(f"{name} must name a file or directory, got {out!r}")
    return Path(out)


def check_writable(path: str | Path, name: str = "--out") -> Path:
    """``path`` (a file to write, its folders created if missing) checked before the work that makes it:
    not a directory, and its nearest existing folder a writable directory. One ``ValueError`` line."""
    p = check_out(path, name)
    if p.is_dir():
        raise ValueError(f"{name} {str(p)!r} is a directory, expected a file name")
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{name} {str(p)!r}: {str(parent)!r} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {str(p)!r}: the directory {str(parent)!r} is not writable")
    return p


def write_text_atomic(path: str | Path, text: str) -> Path:
    """:func:`write_atomic` for text."""
    return write_atomic(path, text)


def remove_stale_temporaries(directory: str | Path, names: Iterable[str]) -> list[Path]:
    """Delete the temporary files that :func:`write_atomic` left in ``directory`` for ``names``.

    A write cut short by SIGKILL (or a crash of the interpreter) cannot clean up after itself; a
    command that writes known files calls this at its start, so that ``.a6.png.k2j4x9.tmp`` and the
    like do not pile up. Only files named ``.{name}.*.tmp`` for the given names are touched.
    Returns the paths removed.
    """
    d = Path(directory)
    removed: list[Path] = []
    if not d.is_dir():
        return removed
    for name in names:
        for tmp in d.glob(f".{glob.escape(name)}.*.tmp"):
            try:
                tmp.unlink()
            except FileNotFoundError:
                continue
            removed.append(tmp)
    return removed
