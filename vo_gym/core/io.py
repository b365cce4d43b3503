"""Writing result files: atomically, and never over a file the run did not write.

Atomically: a temporary file in the same folder, flushed, then a rename. A reader (or a run
interrupted part way) sees either the old file or the new one, never half of it, and no temporary
file is left on any exit path that Python unwinds (an exception, Ctrl-C, the command line's SIGTERM).
Every result file of the project (tables, figures, configurations, histories, SB3 checkpoints) goes
through :func:`write_atomic` (content in memory or written to a file object) or :func:`save_atomic`
(a library that saves to a path of its own, such as SB3's ``model.save``).

Never over another file: a command checks the files it is about to write with :func:`check_new_files`
before it computes anything, and is refused when one of them exists, unless it was told to replace
them (``--overwrite``) or the file is its own (a run it resumes: the command says how it knows, e.g.
the table's ``FILE.meta.json``). Output names are taken literally (:func:`stem_files`): ``lam_0.1``
is the stem of ``lam_0.1.csv``, not of ``lam_0.csv``.

An input file that a user names (a map, a world) is checked by :func:`check_input_file` before it is
read: a folder or a missing file is refused in one line.
"""

from __future__ import annotations

import glob
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

__all__ = [
    "check_out",
    "check_writable",
    "write_atomic",
    "write_text_atomic",
    "save_atomic",
    "remove_stale_temporaries",
    "check_new_files",
    "ExistingFileError",
    "stem_files",
    "check_input_file",
]


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


@contextmanager
def _replacing(path: Path, suffix: str = "") -> Iterator[tuple[int, str]]:
    """A temporary file ``.{name}.XXXX.tmp{suffix}`` beside ``path`` (the folder created if needed), as
    ``(fd, name)``: it becomes ``path`` by a rename when the block ends, and is removed when the block
    raises or is interrupted."""
    if path.is_dir():
        raise ValueError(f"path {str(path)!r} is a directory, expected a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent)
    try:
        yield fd, tmp
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and exc.filename is None:  # a full disk: name the file being written
            exc.filename = str(path)
        raise


def write_atomic(path: str | Path, content: Callable[[BinaryIO], None] | bytes | str) -> Path:
    """Write ``path`` atomically; ``content`` is text (UTF-8), bytes, or a function writing to a binary file.

    The parent folder is created if needed. A failure leaves the old file (if any) untouched and
    no temporary file behind.
    """
    p = Path(path)
    with _replacing(p) as (fd, tmp):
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


def save_atomic(path: str | Path, save: Callable[[str], None], *, suffix: str = "") -> Path:
    """Write ``path`` atomically with a function that saves to a path of its own (``save(tmp)``).

    The temporary file ``.{name}.XXXX.tmp{suffix}`` is in the same folder (``suffix``: what the
    library insists on, e.g. ``.zip`` for SB3's ``model.save``, which would append it otherwise); it
    becomes ``path`` by a rename once ``save`` returns, and is removed when ``save`` raises or is
    interrupted (Ctrl-C, the command line's SIGTERM).
    """
    p = Path(path)
    with _replacing(p, suffix) as (fd, tmp):
        os.close(fd)
        save(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # as an ordinary file (mkstemp, and some writers, make it private)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
    return p


class ExistingFileError(ValueError):
    """A command would replace a file that it did not write (see :func:`check_new_files`).

    A ``ValueError``, so that the command line prints it as one line: the user's choice of names, not
    a failure of the machine."""


def check_new_files(
    paths: Iterable[str | Path],
    *,
    overwrite: bool = False,
    option: str = "--overwrite",
    folders: bool = False,
) -> None:
    """Refuse, before anything is computed or written, to replace any of ``paths`` (files a command is
    about to write; with ``folders``, some may be folders it writes into).

    Raises :class:`ExistingFileError` naming the first one that exists (and how many others do),
    unless ``overwrite`` (the user said so, with ``option``). A directory where a file is to be
    written is refused even then (unless ``folders``).
    """
    existing = []
    for path in paths:
        p = Path(path)
        if p.is_dir() and not folders:
            raise ValueError(f"{str(p)!r} is a directory, expected a file name (choose another output name)")
        if os.path.lexists(p):
            existing.append(p)
    if existing and not overwrite:
        others = f" (and {len(existing) - 1} more of the files it writes)" if len(existing) > 1 else ""
        raise ExistingFileError(
            f"{str(existing[0])!r} exists{others} and this run did not write it: choose another output "
            f"name, or pass {option} to replace it"
        )


def stem_files(out: str | Path, suffixes: Sequence[str]) -> list[Path]:
    """The files ``out + suffix`` of an output stem, for each of ``suffixes`` in order.

    The stem is taken literally (``lam_0.1`` gives ``lam_0.1.csv``): only one of ``suffixes`` at its end
    (the command's own, in any case; the longest that matches) is dropped first, so that
    ``--out lam.csv`` and ``--out lam`` name the same files.
    """
    p = Path(out)
    name = p.name
    for suffix in sorted(suffixes, key=len, reverse=True):
        if name.lower().endswith(suffix.lower()):
            name = name[: -len(suffix)]
            break
    if not name or name in (".", ".."):
        raise ValueError(f"output name {str(out)!r} has no stem: expected a file name such as 'lam'")
    return [p.with_name(name + suffix) for suffix in suffixes]


def remove_stale_temporaries(directory: str | Path, names: Iterable[str]) -> list[Path]:
    """Delete the temporary files that :func:`write_atomic` left in ``directory`` for ``names``.

    A write cut short by SIGKILL (or a crash of the interpreter) cannot clean up after itself; a
    command that writes known files calls this at its start, so that ``.a6.png.k2j4x9.tmp`` and the
    like do not pile up. Only files named ``.{name}.*.tmp`` (or ``.{name}.*.tmp.SUFFIX``, from
    :func:`save_atomic`) for the given names are touched.
    Returns the paths removed.
    """
    d = Path(directory)
    removed: list[Path] = []
    if not d.is_dir():
        return removed
    for name in names:
        stale = [*d.glob(f".{glob.escape(name)}.*.tmp"), *d.glob(f".{glob.escape(name)}.*.tmp.*")]
        for tmp in stale:
            try:
                tmp.unlink()
            except FileNotFoundError:
                continue
            removed.append(tmp)
    return removed


def check_input_file(path: Path, where: str, expected: str) -> None:
    """Refuse in one line a ``path`` that is a directory (``expected``: what it should be) or that does not
    exist; ``where`` names the file in the message (``f"map file {str(path)!r}"``)."""
    if path.is_dir():
        raise ValueError(f"{where} is a directory: expected {expected}")
    if not path.is_file():
        raise ValueError(f"{where} does not exist")
