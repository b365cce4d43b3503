"""Reproduction of the paper: Figures A1 to A7 and its reported optima, side by side with ours.

Everything drawn or tabulated here is computed from the library (:mod:`vo_gym.core.forces`,
:mod:`vo_gym.core.planner`, :mod:`vo_gym.core.fitness`, :func:`vo_gym.core.algorithm2.algorithm2`);
nothing is typed in from the paper except the numbers it reports, which are labelled as the paper's
(:mod:`vo_gym.core.paper`, re-exported here).

- :mod:`~vo_gym.app.reproduce.table`: the paper's three robots, the paper's lam and ours.
- :mod:`~vo_gym.app.reproduce.readings`: lam* under other readings of the paper, **for the
  reproduction's evidence only** (docs/model.md's reading is the project's; these exist to show why).
- :mod:`~vo_gym.app.reproduce.figures`: the data of Figure A1 and the figures A1 to A7.
- :mod:`~vo_gym.app.reproduce.report`: :func:`reproduce`, everything above written into one directory.

The public names of the four modules are all importable from here.
"""

from vo_gym.app.reproduce import figures, readings, report, table
from vo_gym.app.reproduce.figures import *  # noqa: F403
from vo_gym.app.reproduce.readings import *  # noqa: F403
from vo_gym.app.reproduce.report import *  # noqa: F403
from vo_gym.app.reproduce.table import *  # noqa: F403
from vo_gym.core import paper
from vo_gym.core.io import write_atomic
from vo_gym.core.paper import *  # noqa: F403

__all__ = [
    *paper.__all__,
    *table.__all__,
    *readings.__all__,
    *figures.__all__,
    *report.__all__,
    "write_atomic",
]
