"""The whole reproduction: the table, the alternative readings and the figures, written into one directory.

:func:`reproduce` computes everything and writes each file atomically; ``vo-gym reproduce`` calls it.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from vo_gym.app.reproduce import figures as F
from vo_gym.app.reproduce.figures import DEFAULT_DPI, GnronLine
from vo_gym.app.reproduce.readings import (
    READINGS_RESOLUTION,
    ReadingRow,
    alternative_optima,
    readings_csv,
    readings_markdown,
)
from vo_gym.app.reproduce.table import (
    DEFAULT_RESOLUTION,
    TableRow,
    reproduce_table,
    table_csv,
    table_markdown,
)
from vo_gym.core.config import check_real
from vo_gym.core.io import check_new_files, check_out, remove_stale_temporaries, write_atomic

__all__ = ["Reproduction", "reproduce"]


@dataclass
class Reproduction:
    """What :func:`reproduce` computed and wrote.

    Attributes:
        out: the output directory; files: every file written.
        table: the rows of the table; readings: the alternative readings' optima (evidence only).
        gnron: the data of Figure A1.
    """

    out: Path
    table: list[TableRow]
    readings: list[ReadingRow]
    gnron: GnronLine | None
    files: list[Path] = field(default_factory=list)


#: Every file :func:`reproduce` may write into its output directory.
OUTPUT_FILES: tuple[str, ...] = (
    "table.md",
    "table.csv",
    "readings.md",
    "readings.csv",
    *(f"a{k}.png" for k in range(1, 8)),
)


def _prepare_out(out: str | Path) -> Path:
    p = check_out(out)
    if p.exists() and not p.is_dir():
        raise ValueError(
            f"--out must be a directory (existing or new), got {str(p)!r}, which is an existing file"
        )
    try:
        p.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as exc:
        raise ValueError(f"--out must be a directory, got {str(p)!r}: a part of that path is a file") from exc
    except PermissionError as exc:
        raise ValueError(f"--out {str(p)!r}: cannot create the directory (permission denied)") from exc
    if not os.access(p, os.W_OK):
        raise ValueError(f"--out {str(p)!r}: the directory is not writable")
    return p


def reproduce(
    out: str | Path,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    readings_resolution: float = READINGS_RESOLUTION,
    dpi: int = DEFAULT_DPI,
    figures: bool = True,
    readings: bool = True,
    log: Callable[[str], None] | None = None,
    overwrite: bool = False,
) -> Reproduction:
    """Compute the reproduction and write it into ``out``.

    Writes ``table.md``, ``table.csv``, (with ``readings``) ``readings.md`` and ``readings.csv``, and
    (with ``figures``) ``a1.png`` ... ``a7.png``; each file atomically.

    Args:
        out: the output directory (created if missing; an existing file is refused).
        resolution: Algorithm 2's grid resolution for the table and Figures A6, A7 (> 0, <= 1).
        readings_resolution: the grid resolution of the alternative readings.
        dpi: dots per inch of the figures (between 30 and 600).
        figures, readings: whether to draw the figures and compute the alternative readings.
        log: called with one line per file written.
        overwrite: replace these files if they exist in ``out`` (by default an existing one is refused,
            before anything is computed).
    """
    res = check_real("resolution", resolution, positive=True)
    if res > 0.5:
        raise ValueError(f"resolution must be in (0, 0.5], got {resolution!r}")
    rres = check_real("readings_resolution", readings_resolution, positive=True)
    if rres > 0.5:
        raise ValueError(f"readings_resolution must be in (0, 0.5], got {readings_resolution!r}")
    d = check_real("dpi", dpi, positive=True, integer=True)
    if not 30 <= d <= 600:
        raise ValueError(f"dpi must be between 30 and 600, got {dpi!r}")
    dpi = int(d)
    names = ["table.md", "table.csv"]
    names += ["readings.md", "readings.csv"] if readings else []
    names += [f"a{k}.png" for k in range(1, 8)] if figures else []
    check_new_files([Path(out) / n for n in names], overwrite=overwrite)
    outdir = _prepare_out(out)
    remove_stale_temporaries(outdir, OUTPUT_FILES)  # left by a run killed part way
    say = log or (lambda _line: None)
    table = reproduce_table(res)
    rep = Reproduction(out=outdir, table=table, readings=[], gnron=None)

    def put(name: str, content: str) -> None:
        rep.files.append(write_atomic(outdir / name, content))
        say(f"wrote {outdir / name}")

    put("table.md", table_markdown(table))
    put("table.csv", table_csv(table))
    if readings:
        rep.readings = alternative_optima(rres)
        put("readings.md", readings_markdown(rep.readings))
        put("readings.csv", readings_csv(rep.readings))
    if figures:
        rep.gnron = F.gnron_line()
        makers: dict[str, Callable[[Path], Path]] = {
            "a1": lambda p: F.figure_a1(rep.gnron, p, dpi),
            "a2": lambda p: F.figure_a2(p, dpi),
            "a3": lambda p: F.figure_a3(table, p, dpi),
            "a4": lambda p: F.figure_a4(p, dpi),
            "a5": lambda p: F.figure_a5(p, dpi),
            "a6": lambda p: F.figure_a6(table, p, dpi),
            "a7": lambda p: F.figure_a7(table, p, dpi),
        }
        for key, make in makers.items():
            rep.files.append(make(outdir / f"{key}.png"))
            say(f"wrote {outdir / f'{key}.png'}")
    return rep
