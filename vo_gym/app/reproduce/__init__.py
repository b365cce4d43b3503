"""Reproduction of the paper: Figures A1 to A7 and its reported optima, side by side with ours.

Everything drawn or tabulated here is computed from the library (:mod:`vo_gym.core.forces`,
:mod:`vo_gym.core.planner`, :mod:`vo_gym.core.fitness`, :func:`vo_gym.core.algorithm2.algorithm2`);
nothing is typed in from the paper except the numbers it reports, which are labelled as the paper's
(:mod:`vo_gym.core.paper`).

- :mod:`~vo_gym.app.reproduce.table`: the paper's three robots, the paper's lam and ours.
- :mod:`~vo_gym.app.reproduce.readings`: lam* under other readings of the paper, **for the
  reproduction's evidence only** (docs/model.md's reading is the project's; these exist to show why).
- :mod:`~vo_gym.app.reproduce.figures`: the data of Figure A1 and the figures A1 to A7.
- :mod:`~vo_gym.app.reproduce.report`: :func:`reproduce`, everything above written into one directory.
"""

from vo_gym.app.reproduce.figures import (
    DEFAULT_DPI,
    FIGURE_SIZES,
    FIGURES,
    GnronLine,
    figure_a1,
    figure_a2,
    figure_a3,
    figure_a4,
    figure_a5,
    figure_a6,
    figure_a7,
    gnron_line,
    spurious_minima,
)
from vo_gym.app.reproduce.readings import (
    READING_OF,
    READINGS,
    READINGS_RESOLUTION,
    ReadingRow,
    alternative_optima,
    reading_rollout,
    readings_csv,
    readings_markdown,
)
from vo_gym.app.reproduce.report import Reproduction, reproduce
from vo_gym.app.reproduce.table import (
    DEFAULT_RESOLUTION,
    MarginEntry,
    TableRow,
    margin_entry,
    reproduce_table,
    table_csv,
    table_markdown,
)
from vo_gym.core.io import write_atomic
from vo_gym.core.paper import (
    A1_LAMBDAS,
    A2_LAMBDAS,
    A2_ROBOT,
    A4_LAMBDA,
    A4_ROBOT,
    A5_LAMBDA,
    A5_ROBOT,
    PAPER_ROBOTS,
    PaperRobot,
)

__all__ = [
    "PaperRobot",
    "PAPER_ROBOTS",
    "DEFAULT_RESOLUTION",
    "READINGS_RESOLUTION",
    "DEFAULT_DPI",
    "FIGURE_SIZES",
    "A1_LAMBDAS",
    "A2_LAMBDAS",
    "A2_ROBOT",
    "A4_ROBOT",
    "A4_LAMBDA",
    "A5_ROBOT",
    "A5_LAMBDA",
    "GnronLine",
    "gnron_line",
    "spurious_minima",
    "MarginEntry",
    "margin_entry",
    "TableRow",
    "reproduce_table",
    "table_markdown",
    "table_csv",
    "READINGS",
    "READING_OF",
    "ReadingRow",
    "reading_rollout",
    "alternative_optima",
    "readings_markdown",
    "readings_csv",
    "write_atomic",
    "FIGURES",
    "figure_a1",
    "figure_a2",
    "figure_a3",
    "figure_a4",
    "figure_a5",
    "figure_a6",
    "figure_a7",
    "Reproduction",
    "reproduce",
]
