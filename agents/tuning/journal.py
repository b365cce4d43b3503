"""The λ table's files (:mod:`vo_gym.agents.tuning.table`): the CSV journal, its reader, the settings.

- ``FILE.csv`` is an append-only journal of complete lines: :class:`Journal` holds an exclusive lock
  on it (a second run on the same file is refused), cuts a torn last line left by a crash inside a
  write, and appends each row (or a batch's rows) with one ``write`` and one ``fsync``; nothing is
  written before the first row (the header goes with it), so that a run that fails or is stopped
  before its first row leaves no file behind. :func:`read_rows` reads the complete rows back, each
  cell parsed by its column (a bad cell is a one-line ``ValueError`` naming the file and the line);
- ``FILE.meta.json`` holds the settings of the run that started the table (:func:`read_settings`,
  :func:`settings_difference`): it is what makes the table's files its own, so that a later run with
  the same settings resumes it, and a run with other settings is refused (naming the keys that
  differ) unless the table has no row yet.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.core.io import stem_files

__all__ = [
    "Journal",
    "csv_line",
    "read_rows",
    "table_files",
    "TABLE_SUFFIXES",
    "read_settings",
    "settings_difference",
]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


_BOOLEANS = {"true": True, "false": False}


def _parse(col: str, text: str) -> Any:
    """One CSV cell of column ``col`` (raises ``ValueError`` saying what was expected)."""
    if text == "":
        return None
    if col in ("step_le_radius", "reached", "collided"):
        if text not in _BOOLEANS:
            raise ValueError(f"column {col!r} must be true or false, got {text!r}")
        return _BOOLEANS[text]
    if col in ("method",):
        return text
    try:
        if col in ("seed", "steps", "evaluations"):
            return int(text)
        return float(text)
    except ValueError:
        kind = "a whole number" if col in ("seed", "steps", "evaluations") else "a number"
        raise ValueError(f"column {col!r} must be {kind}, got {text!r}") from None


def csv_line(columns: Sequence[str], row: dict[str, Any]) -> str:
    """One complete CSV line of ``row``'s ``columns`` (``None`` empty, booleans ``true``/``false``,
    floats as ``repr``: read back exactly)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def read_rows(path: str | Path, columns: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The complete rows of a table CSV (a torn last line is ignored)."""
    text = Path(path).read_text(encoding="utf-8")
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return []
    header = lines[0]
    if columns is not None and header != list(columns):
        raise ValueError(
            f"{str(path)!r} has the columns {header}, expected {list(columns)}: it was made by another "
            "version or with other --params; use another --out"
        )
    rows = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line:
            continue
        if len(line) != len(header):
            raise ValueError(
                f"{str(path)!r}, line {lineno}: {len(line)} fields, expected {len(header)} (the header's): "
                "the file is corrupt; delete the line or use another --out"
            )
        try:
            rows.append({c: _parse(c, v) for c, v in zip(header, line)})
        except ValueError as exc:
            raise ValueError(
                f"{str(path)!r}, line {lineno}: {exc}: the file is corrupt; fix the line or use another --out"
            ) from None
    return rows


class Journal:
    """The CSV as an append-only journal of complete lines (see the module docstring)."""

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = path
        self.columns = columns
        self.fd = -1
        self.created = False  # the file did not exist before :meth:`lock`
        self.fresh = False  # the next write starts the file anew (header first)
        self.written = 0  # rows appended by this run
        self.started = False  # this run has begun to write rows (the first may be in the file already)
        self.before_first_row: Any = None  # called once, just before the first row is written

    def lock(self) -> None:
        """Create (if needed) and lock the file (refused while another run holds it)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.fd = os.open(self.path, os.O_RDWR | os.O_APPEND)
        except FileNotFoundError:
            self.fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_EXCL, 0o644)
            self.created = True
        try:
            import fcntl  # POSIX only: elsewhere the file is not locked

            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._release()
            raise ValueError(f"{str(self.path)!r} is being written by another vo-gym table run") from None
        except ImportError:  # pragma: no cover - not POSIX
            pass

    def complete_rows(self) -> int:
        """How many complete lines after the header the file holds (after :meth:`lock`)."""
        data = self.path.read_bytes()
        return max(0, data.count(b"\n") - 1)

    def open(self, *, fresh: bool = False) -> list[dict[str, Any]]:
        """The rows there (after :meth:`lock`), a torn last line cut; ``fresh``: none, and the first
        write replaces whatever the file holds."""
        data = self.path.read_bytes()
        if fresh or not data:
            self.fresh = True
            return []
        if not data.endswith(b"\n"):
            os.ftruncate(self.fd, data.rfind(b"\n") + 1)
        return read_rows(self.path, self.columns)

    def _write(self, text: str) -> None:
        os.write(self.fd, text.encode("utf-8"))
        os.fsync(self.fd)

    def append(self, row: dict[str, Any]) -> None:
        self.append_many([row])

    def append_many(self, rows: Sequence[dict[str, Any]]) -> None:
        """Several complete lines in one ``write`` and one ``fsync`` (a batch's rows, computed together)."""
        if not rows:
            return
        text = "".join(csv_line(self.columns, r) for r in rows)
        if not self.started and self.before_first_row is not None:
            self.before_first_row()
        # from here on the file holds (or may hold, if an interrupt lands inside the write) rows of this run
        self.started = True
        if self.fresh:
            os.ftruncate(self.fd, 0)
            text = csv_line(self.columns, dict(zip(self.columns, self.columns))) + text
            self.fresh = False
        self._write(text)
        self.written += len(rows)

    def discard_if_unused(self) -> bool:
        """Remove the file if this run created it and began to write no row into it; return whether it did."""
        if self.created and not self.started and self.fd >= 0:
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass
            self.created = False
            return True
        return False

    def _release(self) -> None:
        os.close(self.fd)
        self.fd = -1
        if self.created:  # made by this run for the lock alone: it is not ours to keep
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass
            self.created = False

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


#: The files of a table ``FILE``: ``FILE.csv``, ``FILE.json``, ``FILE.png``, ``FILE.meta.json``.
TABLE_SUFFIXES = (".csv", ".json", ".png", ".meta.json")


def table_files(out: str | Path) -> tuple[Path, Path, Path, Path]:
    """``FILE.csv, FILE.json, FILE.png, FILE.meta.json`` of the table ``out``: the stem taken literally
    (``lam_0.1`` gives ``lam_0.1.csv``), one of these suffixes at its end dropped first."""
    csv_path, json_path, png_path, meta_path = stem_files(out, TABLE_SUFFIXES)
    return csv_path, json_path, png_path, meta_path


def read_settings(meta_path: Path) -> dict[str, Any] | None:
    """The settings saved in ``meta_path`` (``None`` if there is no such file)."""
    if not meta_path.exists():
        return None
    try:
        old = json.loads(meta_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ValueError(f"{str(meta_path)!r} is not a table's settings file ({exc})") from None
    if not isinstance(old, dict):
        raise ValueError(f"{str(meta_path)!r} is not a table's settings file (expected a JSON object)")
    return old


def settings_difference(old: dict[str, Any], settings: dict[str, Any]) -> list[str]:
    """The keys in which the saved settings ``old`` and ``settings`` differ (sorted; empty: the same)."""
    new = json.loads(json.dumps(settings))
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
